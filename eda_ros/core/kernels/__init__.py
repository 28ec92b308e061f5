"""Compiled (Numba) kernels of the 1 kHz hot path, one module per domain; the leaf of the core.

Each function is the only implementation of its formula; the Python classes (``RobotModel``,
``CartesianImpedance``, ``ImpedanceLaw``, ``VirtualTrajectory``, ``ExternalWrenchEstimator``) validate
inputs and call these. Arrays are float64 of any layout (Pinocchio returns column-major matrices).
Compiled once per machine (``cache=True``: the machine code is stored next to each module, or in Numba's
user cache dir when that is not writable; :mod:`.cache` drops it when any module changed).

Modules, bottom up: :mod:`.codes` (every status, flag and mode), :mod:`.linalg`, :mod:`.so3`,
:mod:`.rigid_body` (the model pass), :mod:`.model` (M^-1, Lambda), :mod:`.impedance`, :mod:`.law`,
:mod:`.trajectory` (x0), :mod:`.breaks` (break conditions), :mod:`.observer` (external wrench),
:mod:`.step` (one controller step).

Structured arguments: constants are one structured record each (``law.law_params_dtype``,
``rigid_body.rigid_body_record``: named fields, one argument); what changes per call is a plain tuple in
the order of a NamedTuple that names its fields (``model.ModelBuffers``, ``law.ImpedanceArgs``,
``law.LawMemory``) or a tuple type (``trajectory.TrajectoryRows``). Numba types a plain tuple on its
fast path (about 0.25 us per array in it) and a NamedTuple on its slow one (about 6 us a call, and a
specialization of its own).

This package's public entry for code outside the core: the names below.
"""

from pathlib import Path

from . import cache, step
from .codes import (
    NON_FINITE,
    TORQUE_LIMITED,
    BreakType,
    EstimateStatus,
    ImpedanceMode,
    LawFlag,
    Pattern,
    StepStatus,
)
from .law import clamped_copy, limit_torque

# before any kernel of the package runs and loads its cached code (one cache dir for all its modules)
_cache_dir = step.trajectory_law_step.stats.cache_path
if _cache_dir:
    cache.drop_if_stale(Path(__file__).parent, Path(_cache_dir))

__all__ = [
    "NON_FINITE",
    "TORQUE_LIMITED",
    "BreakType",
    "EstimateStatus",
    "ImpedanceMode",
    "LawFlag",
    "Pattern",
    "StepStatus",
    "clamped_copy",
    "limit_torque",
]
