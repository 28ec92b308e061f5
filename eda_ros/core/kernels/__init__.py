"""Compiled (Numba) kernels of the 1 kHz hot path, one module per domain; the leaf of the core.

Each function is the only implementation of its formula; the Python classes (``RobotModel``,
``CartesianImpedance``, ``ImpedanceLaw``, ``VirtualTrajectory``, ``ExternalWrenchEstimator``) validate
inputs and call these. Arrays are float64 of any layout (Pinocchio returns column-major matrices).
Compiled once per machine (``cache=True``: the machine code is stored next to each module, or in Numba's
user cache dir when that is not writable).

Modules, bottom up: :mod:`.codes` (every status, flag and mode), :mod:`.linalg`, :mod:`.so3`,
:mod:`.rigid_body` (the model pass), :mod:`.model` (M^-1, Lambda), :mod:`.impedance`, :mod:`.law`,
:mod:`.trajectory` (x0), :mod:`.observer` (external wrench), :mod:`.step` (one controller step).

Structured arguments are NamedTuples (``RigidBody``, ``ModelBuffers``, ``ImpedanceArgs``, ``LawParams``,
``LawMemory``, ``TrajectoryRows``, ``TrajectoryPoint``) that name the fields in the order the kernels
unpack them; callers pass them as plain tuples (``tuple(x)``, built once where the values are constant):
Numba types a plain tuple of arrays and scalars on its fast path, a NamedTuple on its slow one (about
6 us a call) and as a specialization of its own.

This package's public entry for code outside the core: the names below.
"""

from .codes import NON_FINITE, TORQUE_LIMITED, EstimateStatus, ImpedanceMode, LawFlag, Pattern, StepStatus
from .law import clamped_copy, limit_torque

__all__ = [
    "NON_FINITE",
    "TORQUE_LIMITED",
    "EstimateStatus",
    "ImpedanceMode",
    "LawFlag",
    "Pattern",
    "StepStatus",
    "clamped_copy",
    "limit_torque",
]
