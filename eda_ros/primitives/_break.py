"""Break conditions of a motion (Sunrise's ``breakWhen``): a threshold on the estimated external wrench."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.kernels.codes import BreakType
from eda_ros.core.validation import finite_array, non_negative, one_of, positive

BREAK_TYPES = tuple(b.name.removeprefix("BREAK_").lower() for b in sorted(BreakType))  # indexed by code
BREAK_FRAMES = ("world", "tool")
MAX_BREAK_CONDITIONS = 8  # per motion
AXIS_MIN_NORM = 1e-9  # an axis shorter than this counts as zero


@dataclass(frozen=True)
class BreakCondition:
    """A condition that stops the motion carrying it once it has held for ``min_duration`` [s].

    The value is taken from the estimated external wrench F_ext at the TCP (world axes, what the
    environment applies to the robot): ``force``, |F| or |F . axis| [N]; ``torque``, |T| or |T . axis|
    [Nm]; ``joint_torque``, |tau_ext[joint]| [Nm] with tau_ext = J^T F_ext. ``axis`` None is the magnitude;
    a (3,) direction in ``frame`` (``world``, or ``tool``: the measured TCP frame) is normalised. The
    condition holds while the value is >= ``threshold`` [N or Nm] > 0.
    """

    type: str
    threshold: float
    axis: NDArray[np.float64] | None = None
    frame: str = "world"
    min_duration: float = 0.0
    joint: int = 0

    def __post_init__(self) -> None:
        name = "break_condition"
        one_of(f"{name}.type", self.type, BREAK_TYPES)
        object.__setattr__(self, "threshold", positive(f"{name}.threshold", self.threshold))
        object.__setattr__(self, "min_duration", non_negative(f"{name}.min_duration", self.min_duration))
        one_of(f"{name}.frame", self.frame, BREAK_FRAMES)
        if isinstance(self.joint, bool) or not isinstance(self.joint, (int, np.integer)) or self.joint < 0:
            raise ValueError(f"{name}.joint: a joint index >= 0, got {self.joint!r}")
        object.__setattr__(self, "joint", int(self.joint))
        if self.axis is not None:
            if self.type == "joint_torque":
                raise ValueError(f"{name}.axis: a joint_torque condition has no axis")
            a = finite_array(f"{name}.axis", self.axis, (3,))
            norm = float(np.linalg.norm(a))
            if norm < AXIS_MIN_NORM:
                raise ValueError(f"{name}.axis: zero length, give a direction or None for the magnitude")
            a = a / norm
            a.setflags(write=False)
            object.__setattr__(self, "axis", a)

    @property
    def kernel_constants(self) -> list[float]:
        """The constant columns of ``kernels.breaks`` rows (BRK_TYPE .. BRK_JOINT)."""
        axis = [0.0, 0.0, 0.0] if self.axis is None else self.axis.tolist()
        return [
            float(BREAK_TYPES.index(self.type)), 1.0 if self.frame == "tool" else 0.0,
            0.0 if self.axis is None else 1.0, *axis, self.threshold, self.min_duration, float(self.joint),
        ]  # fmt: skip

    def describe(self) -> str:
        """A short text of the condition, e.g. ``|F| >= 10 N`` or ``|F . (0, 0, 1) tool| >= 55 N``."""
        unit = "N" if self.type == "force" else "Nm"
        if self.type == "joint_torque":
            what = f"|tau_ext[{self.joint}]|"
        else:
            sym = "F" if self.type == "force" else "T"
            if self.axis is None:
                what = f"|{sym}|"
            else:
                x, y, z = (f"{v:.3g}" for v in self.axis)
                what = f"|{sym} . ({x}, {y}, {z}) {self.frame}|"
        hold = f" for {self.min_duration:g} s" if self.min_duration > 0.0 else ""
        return f"{what} >= {self.threshold:g} {unit}{hold}"


def break_conditions(name: str, conditions: Iterable[BreakCondition]) -> tuple[BreakCondition, ...]:
    """``conditions`` as a tuple, at most MAX_BREAK_CONDITIONS BreakCondition (ValueError naming ``name``)."""
    out = tuple(conditions)
    if len(out) > MAX_BREAK_CONDITIONS:
        raise ValueError(f"{name}: at most {MAX_BREAK_CONDITIONS} conditions, got {len(out)}")
    for i, c in enumerate(out):
        if not isinstance(c, BreakCondition):
            raise ValueError(f"{name}[{i}]: expected a BreakCondition, got {type(c).__name__}")
    return out

