"""EDA primitives: submovements, oscillations and the virtual trajectory they compose (numpy only)."""

from eda_ros.core.impedance import CartesianImpedance as Impedance

from ._basis import BASES, Basis, get_basis, min_jerk
from ._break import BREAK_FRAMES, BREAK_TYPES, MAX_BREAK_CONDITIONS, BreakCondition
from ._oscillation import PATTERNS, Oscillation, force_amplitude_to_displacement
from ._submovement import FRAMES, Submovement
from ._trajectory import TrajectoryPoint, VirtualTrajectory

__all__ = [
    "BASES",
    "BREAK_FRAMES",
    "BREAK_TYPES",
    "FRAMES",
    "MAX_BREAK_CONDITIONS",
    "PATTERNS",
    "Basis",
    "BreakCondition",
    "Impedance",
    "Oscillation",
    "Submovement",
    "TrajectoryPoint",
    "VirtualTrajectory",
    "force_amplitude_to_displacement",
    "get_basis",
    "min_jerk",
]
