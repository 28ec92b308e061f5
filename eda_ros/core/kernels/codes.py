"""Every status code, flag bit and mode of the kernels, in one place: module-level ints for the kernels
(Numba reads globals as compile-time constants) and the Python enums built from the same names."""

from __future__ import annotations

from enum import IntEnum, IntFlag

# Flag bits of the law's torque (law_torque, limit_torque, clamped_copy).
FORCE_LIMITED = 1
JOINT_LIMIT_ACTIVE = 2
TORQUE_RATE_LIMITED = 4
TORQUE_LIMITED = 8
NON_FINITE = 16

# Status of model_terms, and of trajectory_law_step (which adds the last two).
MODEL_OK = 0
MASS_MATRIX_NOT_PD = 1  # M is not positive definite: M^-1 and Lambda not set
TASK_INERTIA_NOT_PD = 2  # J M^-1 J^T + reg I is not: Lambda not set
X0_NOT_FINITE = 3  # the composed x0 is not finite: the law is not run
STATE_NOT_FINITE = 4  # q or dq is not finite: nothing is run

# Status of estimate_wrench.
ESTIMATE_OK = 0
TORQUE_NOT_FINITE = 1  # nothing changed
PSEUDO_INVERSE_SINGULAR = 2  # observer advanced, wrench unchanged

# Impedance forms of law_step.
IMPEDANCE_TOOL_DIAGONAL = 0  # one diagonal spring-damper in x0 axes
IMPEDANCE_WORLD_DIAGONAL = 1  # the same in world axes
IMPEDANCE_MATRICES = 2  # world-axes matrices K, D given

# Oscillation patterns of oscillation_offset (Oscillation.pattern names them in lower case).
PATTERN_SINE = 0
PATTERN_LISSAJOUS = 1
PATTERN_SPIRAL = 2

# Break-condition types of evaluate_breaks (BreakCondition.type names them in lower case).
BREAK_FORCE = 0
BREAK_TORQUE = 1
BREAK_JOINT_TORQUE = 2


class LawFlag(IntFlag):
    """The flag bits of the law's torque."""

    FORCE_LIMITED = FORCE_LIMITED
    JOINT_LIMIT_ACTIVE = JOINT_LIMIT_ACTIVE
    TORQUE_RATE_LIMITED = TORQUE_RATE_LIMITED
    TORQUE_LIMITED = TORQUE_LIMITED
    NON_FINITE = NON_FINITE


class StepStatus(IntEnum):
    """What ``model_terms`` (the first three) and ``trajectory_law_step`` return."""

    MODEL_OK = MODEL_OK
    MASS_MATRIX_NOT_PD = MASS_MATRIX_NOT_PD
    TASK_INERTIA_NOT_PD = TASK_INERTIA_NOT_PD
    X0_NOT_FINITE = X0_NOT_FINITE
    STATE_NOT_FINITE = STATE_NOT_FINITE


class EstimateStatus(IntEnum):
    """What ``estimate_wrench`` returns."""

    ESTIMATE_OK = ESTIMATE_OK
    TORQUE_NOT_FINITE = TORQUE_NOT_FINITE
    PSEUDO_INVERSE_SINGULAR = PSEUDO_INVERSE_SINGULAR


class ImpedanceMode(IntEnum):
    """The impedance forms of ``law_step``."""

    IMPEDANCE_TOOL_DIAGONAL = IMPEDANCE_TOOL_DIAGONAL
    IMPEDANCE_WORLD_DIAGONAL = IMPEDANCE_WORLD_DIAGONAL
    IMPEDANCE_MATRICES = IMPEDANCE_MATRICES


class Pattern(IntEnum):
    """The oscillation patterns of ``oscillation_offset``."""

    PATTERN_SINE = PATTERN_SINE
    PATTERN_LISSAJOUS = PATTERN_LISSAJOUS
    PATTERN_SPIRAL = PATTERN_SPIRAL


class BreakType(IntEnum):
    """The break-condition types of ``evaluate_breaks``."""

    BREAK_FORCE = BREAK_FORCE
    BREAK_TORQUE = BREAK_TORQUE
    BREAK_JOINT_TORQUE = BREAK_JOINT_TORQUE
