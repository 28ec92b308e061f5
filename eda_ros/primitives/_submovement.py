"""Submovements: finite-support, unimodal-speed displacements of the virtual trajectory x0."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from eda_ros.core import so3
from eda_ros.core.validation import finite_array, non_negative, one_of, positive

from ._basis import BASES, get_basis
from ._break import BreakCondition, break_conditions

FRAMES = ("world", "tool")


@dataclass
class Submovement:
    """x0 displacement D * s((t - t0)/T) and rotation exp(s * omega), s the basis profile.

    Args:
        start_time: t0 [s], in the clock of the trajectory that evaluates it.
        duration: T [s] > 0.
        displacement: D, shape (3,) [m], in ``frame``.
        rotation: omega, rotation vector shape (3,) [rad], in ``frame``.
        basis: name in ``BASES`` (``min_jerk`` by default).
        frame: ``world`` or ``tool`` (axes of x0 when the submovement is added to a trajectory).
        id: user id, for cancelling.
        cancel_time: [s] when it was stopped (:meth:`cancel`), None while it runs.
        break_conditions: at most ``MAX_BREAK_CONDITIONS`` conditions that stop it (the controller
            evaluates them at every step from its start on).
    """

    start_time: float
    duration: float
    displacement: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    basis: str = "min_jerk"
    frame: str = "world"
    id: int = 0
    cancel_time: float | None = None
    break_conditions: tuple[BreakCondition, ...] = ()

    def __post_init__(self) -> None:
        self.start_time = non_negative("submovement.start_time", self.start_time)
        self.duration = positive("submovement.duration", self.duration)
        self.displacement = finite_array("submovement.displacement", self.displacement, (3,))
        self.rotation = finite_array("submovement.rotation", self.rotation, (3,))
        if float(np.linalg.norm(self.rotation)) >= np.pi:
            raise ValueError(
                f"submovement.rotation: angle must be < pi rad, got {np.linalg.norm(self.rotation):.6g}"
            )
        self.basis = one_of("submovement.basis", self.basis, BASES)
        self.frame = one_of("submovement.frame", self.frame, FRAMES)
        self._basis = get_basis(self.basis)
        self.break_conditions = break_conditions("submovement.break_conditions", self.break_conditions)
        # D and omega as the row tail of compose_trajectory's rows; change them with dataclasses.replace
        self.kernel_constants = [*self.displacement.tolist(), *self.rotation.tolist()]

    @classmethod
    def to_target(
        cls,
        start_time: float,
        duration: float,
        p_from: ArrayLike,
        R_from: ArrayLike,
        p_target: ArrayLike,
        R_target: ArrayLike,
        basis: str = "min_jerk",
        id: int = 0,
        break_conditions: tuple[BreakCondition, ...] = (),
    ) -> Submovement:
        """The world-frame submovement that takes x0 from (p_from, R_from) to (p_target, R_target)."""
        p_t = finite_array("submovement.target.position", p_target, (3,))
        R_t = finite_array("submovement.target.orientation", R_target, (3, 3))
        p_f = np.asarray(p_from, dtype=np.float64)
        R_f = np.asarray(R_from, dtype=np.float64)
        return cls(start_time, duration, p_t - p_f, so3.log3(R_t @ R_f.T), basis, "world", id,
                   break_conditions=break_conditions)

    @property
    def end_time(self) -> float:
        """t0 + T [s]."""
        return self.start_time + self.duration

    def in_world(self, R_x0: NDArray[np.float64]) -> Submovement:
        """This submovement with D and omega expressed in world axes, given x0's orientation ``R_x0``."""
        if self.frame == "world":
            return self
        return Submovement(
            self.start_time,
            self.duration,
            R_x0 @ self.displacement,
            R_x0 @ self.rotation,
            self.basis,
            "world",
            self.id,
            self.cancel_time,
            self.break_conditions,
        )

    def cancel(self, t: float) -> None:
        """Freeze the profile at its value at time ``t`` [s] (x0 stops there, as Sunrise stops a motion);
        cancelled before its start, it never moves x0 and is finished from ``t`` on."""
        if self.cancel_time is None or t < self.cancel_time:
            self.cancel_time = t

    def profile(self, t: float) -> tuple[float, float, float]:
        """(s, ds/dt [1/s], d2s/dt2 [1/s^2]) at time ``t`` [s]."""
        if self.cancel_time is not None and t >= self.cancel_time:
            return self._basis.profile((self.cancel_time - self.start_time) / self.duration)[0], 0.0, 0.0
        s, ds, dds = self._basis.profile((t - self.start_time) / self.duration)
        return s, ds / self.duration, dds / (self.duration * self.duration)

    def finished(self, t: float) -> bool:
        """True once x0 no longer changes because of this submovement."""
        return t >= self.end_time or (self.cancel_time is not None and t >= self.cancel_time)

    def evaluate(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Offset of x0 at ``t``: (pose, twist, accel), each (6,) = [linear, rotation vector]."""
        s, ds, dds = self.profile(t)
        d, w = self.displacement, self.rotation
        return (
            np.concatenate([s * d, s * w]),
            np.concatenate([ds * d, ds * w]),
            np.concatenate([dds * d, dds * w]),
        )

    def peak_speed(self) -> float:
        """Peak linear speed [m/s] (the v in v * sigma-hat)."""
        return float(np.linalg.norm(self.displacement)) * self._basis.peak_speed / self.duration

    def peak_angular_speed(self) -> float:
        """Peak angular speed [rad/s]."""
        return float(np.linalg.norm(self.rotation)) * self._basis.peak_speed / self.duration
