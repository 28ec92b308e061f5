"""Oscillations: periodic x0 components per DOF with a smooth rise/hold/fall envelope."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.kernels.codes import Pattern
from eda_ros.core.kernels.trajectory import oscillation_offset
from eda_ros.core.validation import (
    array_in_range,
    finite_array,
    in_range,
    non_negative,
    one_of,
)

from ._basis import min_jerk
from ._break import BreakCondition, break_conditions
from ._submovement import FRAMES

PATTERNS = tuple(p.name.removeprefix("PATTERN_").lower() for p in sorted(Pattern))  # indexed by code
MAX_FREQUENCY_HZ = 50.0
MAX_AMPLITUDE = np.array([0.05, 0.05, 0.05, 0.5, 0.5, 0.5])  # [m, m, m, rad, rad, rad]


@dataclass
class Oscillation:
    """Periodic offset o(t) of x0, shape (6,) = [x, y, z, rx, ry, rz] [m, rad], times an envelope.

    Patterns: ``sine`` (every DOF: A_i sin(2 pi f t + phi_i)); ``lissajous`` (axes a, b of ``axes``:
    A_a sin(2 pi f t + phi_a), A_b sin(2 pi r f t + phi_b), r = ``ratio``); ``spiral`` (axes a, b:
    radius grows as (1 + g t), A_a (1 + g t) cos(2 pi f t + phi_a), A_b (1 + g t) sin(2 pi f t + phi_a)).

    Envelope: rises over ``rise_time`` with the minimum-jerk profile, holds, falls over ``fall_time``.
    The total length is ``duration`` if > 0, else ``rise + hold + fall`` if ``hold_time`` > 0, else
    until :meth:`cancel` is called (then it falls over ``fall_time``). ``break_conditions``: at most
    ``MAX_BREAK_CONDITIONS`` conditions that cancel it (the controller evaluates them from its start on).
    """

    start_time: float
    amplitude: NDArray[np.float64]
    frequency: float
    phase: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    pattern: str = "sine"
    axes: tuple[int, int] = (0, 1)
    ratio: float = 1.0
    growth: float = 0.0
    rise_time: float = 0.0
    hold_time: float = 0.0
    fall_time: float = 0.0
    duration: float = 0.0
    frame: str = "tool"
    id: int = 0
    break_conditions: tuple[BreakCondition, ...] = ()

    def __post_init__(self) -> None:
        self.start_time = non_negative("oscillation.start_time", self.start_time)
        amp = finite_array("oscillation.amplitude", self.amplitude, (6,))
        for i in range(6):
            in_range(f"oscillation.amplitude[{i}]", abs(amp[i]), 0.0, float(MAX_AMPLITUDE[i]))
        self.amplitude = amp
        self.frequency = in_range("oscillation.frequency", self.frequency, 0.0, MAX_FREQUENCY_HZ)
        if self.frequency == 0.0:
            raise ValueError("oscillation.frequency: must be > 0, got 0.0")
        self.phase = array_in_range("oscillation.phase", self.phase, (6,), -4 * math.pi, 4 * math.pi)
        self.pattern = one_of("oscillation.pattern", self.pattern, PATTERNS)
        a, b = (int(self.axes[0]), int(self.axes[1])) if len(self.axes) == 2 else (-1, -1)
        if not (0 <= a < 6 and 0 <= b < 6 and a != b):
            raise ValueError(f"oscillation.axes: two different DOF indices in 0..5, got {tuple(self.axes)!r}")
        self.axes = (a, b)
        self.ratio = in_range("oscillation.ratio", self.ratio, 1e-3, 100.0)
        self.growth = in_range("oscillation.growth", self.growth, 0.0, 100.0)
        self.rise_time = non_negative("oscillation.rise_time", self.rise_time)
        self.hold_time = non_negative("oscillation.hold_time", self.hold_time)
        self.fall_time = non_negative("oscillation.fall_time", self.fall_time)
        self.duration = non_negative("oscillation.duration", self.duration)
        if self.duration > 0.0 and self.rise_time + self.fall_time > self.duration + 1e-12:
            raise ValueError(
                f"oscillation.duration: {self.duration} s is shorter than rise_time + fall_time "
                f"({self.rise_time + self.fall_time} s)"
            )
        self.frame = one_of("oscillation.frame", self.frame, FRAMES)
        self.break_conditions = break_conditions("oscillation.break_conditions", self.break_conditions)
        if self.duration > 0.0:
            self._length: float | None = self.duration
        elif self.hold_time > 0.0:
            self._length = self.rise_time + self.hold_time + self.fall_time
        else:
            self._length = None
        self._cancel: tuple[float, float, float] | None = None
        a, b = self.axes
        self.kernel_constants = [
            float(PATTERNS.index(self.pattern)), 2.0 * math.pi * self.frequency, self.ratio, self.growth,
            float(a), float(b), 1.0 if self.frame == "tool" else 0.0, *self.amplitude.tolist(),
            *self.phase.tolist(),
        ]  # fmt: skip

    @property
    def end_time(self) -> float:
        """Time [s] after which the offset is zero for good (inf while it runs until cancelled)."""
        if self._cancel is not None:
            return self._cancel[0] + self._cancel[2]
        return math.inf if self._length is None else self.start_time + self._length

    @property
    def cancel_time(self) -> float | None:
        """When the fall of :meth:`cancel` began [s]; None while the oscillation runs."""
        return None if self._cancel is None else self._cancel[0]

    def cancel(self, t: float) -> None:
        """Start the fall at ``t`` [s] from the envelope value there (no jump in x0). Without a
        ``fall_time`` the fall lasts the rise time or one period, whichever is longer: a cancel is never a
        step."""
        if self._cancel is None and t < self.end_time:
            fall = self.fall_time if self.fall_time > 0.0 else max(self.rise_time, 1.0 / self.frequency)
            self._cancel = (max(t, self.start_time), self.envelope(t)[0], fall)

    def finished(self, t: float) -> bool:
        """True once the oscillation contributes nothing more."""
        return t >= self.end_time

    def envelope(self, t: float) -> tuple[float, float, float]:
        """(E, dE/dt, d2E/dt2) of the envelope at ``t`` [s]."""
        tau = t - self.start_time
        if tau <= 0.0 or t >= self.end_time:
            return 0.0, 0.0, 0.0
        if self._cancel is not None and t >= self._cancel[0]:
            return _fall(t - self._cancel[0], self._cancel[2], self._cancel[1])
        if self._length is not None and self.fall_time > 0.0 and tau > self._length - self.fall_time:
            return _fall(tau - (self._length - self.fall_time), self.fall_time, 1.0)
        if self.rise_time > 0.0 and tau < self.rise_time:
            s, ds, dds = min_jerk(tau / self.rise_time)
            return s, ds / self.rise_time, dds / self.rise_time**2
        return 1.0, 0.0, 0.0

    def evaluate(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Offset of x0 at ``t``: (pose, twist, accel), each shape (6,), in ``frame`` axes."""
        o, do, ddo = np.zeros(6), np.zeros(6), np.zeros(6)
        row = self.kernel_row(t)
        if row is not None:
            oscillation_offset(np.array(row), o, do, ddo)
        return o, do, ddo

    def kernel_row(self, t: float) -> list[float] | None:
        """The row of ``kernels.trajectory.oscillation_offset`` at ``t`` [s] (None while the envelope is 0).

        The constant part is built at construction, like the length: change a field with
        ``dataclasses.replace``, not by assignment.
        """
        e, de, dde = self.envelope(t)
        if e == 0.0 and de == 0.0 and dde == 0.0:
            return None
        return [e, de, dde, t - self.start_time, *self.kernel_constants]


def _fall(dt: float, fall_time: float, start_value: float) -> tuple[float, float, float]:
    if fall_time <= 0.0:
        return 0.0, 0.0, 0.0
    s, ds, dds = min_jerk(dt / fall_time)
    return start_value * (1.0 - s), -start_value * ds / fall_time, -start_value * dds / fall_time**2


def force_amplitude_to_displacement(
    amplitude: NDArray[np.float64], stiffness: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Convert a force-type amplitude [N, Nm] to displacement [m, rad] through stiffness [N/m, Nm/rad].

    This is how Sunrise's sine overlay interprets its amplitude; a DOF with zero stiffness and a non-zero
    force amplitude cannot be converted and raises ValueError.
    """
    amp = finite_array("oscillation.amplitude", amplitude, (6,))
    k = finite_array("impedance.stiffness", stiffness, (6,))
    bad = np.flatnonzero((amp != 0.0) & (k <= 0.0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"oscillation.amplitude[{i}]: force-type amplitude needs stiffness > 0 on that DOF")
    out = np.zeros(6)
    nz = amp != 0.0
    out[nz] = amp[nz] / k[nz]
    return out
