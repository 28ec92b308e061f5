"""External wrench at the TCP estimated from joint torques, the way the robot itself does it.

The external joint torque comes from a generalized-momentum observer (De Luca et al.),
``r = K_O (M q_dot - integral(tau_msr - g + C^T q_dot + r) dt)``, which needs no joint acceleration;
``r`` converges to tau_ext with time constant 1/K_O, where M q_ddot + C q_dot + g = tau_msr + tau_ext.
A robot that reports external torques itself (KUKA FRI's external torque) skips the observer:
:meth:`ExternalWrenchEstimator.update_from_external_torque`.

The wrench is F_ext = (J J^T + lambda^2 I)^-1 J tau_ext (damped pseudo-inverse of J^T), low-pass filtered
(first order). It is the wrench the environment applies to the robot at the TCP, world axes
(LOCAL_WORLD_ALIGNED), [N, Nm].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .kernels import observer
from .kernels.codes import PSEUDO_INVERSE_SINGULAR, TORQUE_NOT_FINITE
from .robot_model import RobotModel, RobotState
from .validation import finite_array, finite_vector, non_negative, positive


@dataclass(frozen=True)
class EstimatorConfig:
    """observer_gain K_O [1/s]; cutoff_hz of the low-pass [Hz] (0 = none); pinv_damping lambda."""

    observer_gain: float = 200.0
    cutoff_hz: float = 20.0
    pinv_damping: float = 0.001

    def __post_init__(self) -> None:
        positive("observer_gain", self.observer_gain)
        non_negative("cutoff_hz", self.cutoff_hz)
        non_negative("pinv_damping", self.pinv_damping)


class ExternalWrenchEstimator:
    """Stateful estimator: call :meth:`reset` once, then one update per control step."""

    def __init__(self, robot: RobotModel, config: EstimatorConfig | None = None) -> None:
        self.robot = robot
        self.config = config or EstimatorConfig()
        self.data = robot.model.createData()
        self.tau_ext = np.zeros(robot.n)
        self.wrench = np.zeros(6)
        self._integral = np.zeros(robot.n)
        self._p0 = np.zeros(robot.n)
        self._cached_config: EstimatorConfig | None = None  # the config and dt of the two below
        self._cached_dt = 0.0
        self._damping2 = 0.0
        self._alpha = 1.0

    def reset(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> None:
        """Start observing at (q [rad], dq [rad/s]) with zero external torque."""
        q = self.robot.check_q("q", q)
        dq = finite_array("dq", dq, (self.robot.n,))
        self._p0 = pin.crba(self.robot.model, self.data, q) @ dq
        self._integral = np.zeros(self.robot.n)
        self.tau_ext = np.zeros(self.robot.n)
        self.wrench = np.zeros(6)

    def update(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], tau_measured: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]:
        """Advance the observer by ``dt`` [s] with measured joint torques [Nm]; returns F_ext (6,).

        Non-finite inputs leave the estimate unchanged and raise ValueError naming the field.
        """
        n = self.robot.n
        q = finite_vector("q", q, n)
        dq = finite_vector("dq", dq, n)
        tau = finite_vector("tau_measured", tau_measured, n)
        st = self.robot.update(q, dq)
        return self._estimate(st, tau, dt)

    def update_from_state(
        self, state: RobotState, tau_measured: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]:
        """:meth:`update` reusing the model quantities the controller computed at the same (q, dq).

        ``state`` is what :meth:`RobotModel.update` returned (M, C^T dq, g and J are taken from it): the
        same result as :meth:`update`.
        """
        n = self.robot.n
        tau = tau_measured
        if type(tau) is not np.ndarray or tau.dtype != np.float64 or tau.shape != (n,):
            tau = finite_array("tau_measured", tau_measured, (n,))
        return self._estimate(state, tau, dt)

    def _estimate(self, st: RobotState, tau: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """One observer step and its filtered wrench (``kernels.observer.estimate_wrench``); a non-finite
        ``tau`` raises naming ``tau_measured`` and changes nothing. Returns a copy of the wrench (6,)."""
        damping2, alpha = self._constants(dt)
        tau_ext = np.empty(self.robot.n)
        # kernels.observer.ObserverParams (floats: an int is a specialization of its own), ObserverMemory
        params = (float(dt), float(self.config.observer_gain), float(damping2), float(alpha))
        memory = (self._p0, self._integral, self.tau_ext)
        status = observer.estimate_wrench(
            st.M, st.ctdq, st.g, st.J, st.dq, tau, params, memory, tau_ext, self.wrench
        )
        if status == TORQUE_NOT_FINITE:
            finite_array("tau_measured", tau, (self.robot.n,))  # raises, naming the field
        self.tau_ext = tau_ext
        if status == PSEUDO_INVERSE_SINGULAR:
            self._filter(self._singular_wrench(st.J, tau_ext), alpha)
        return self.wrench.copy()

    def update_from_external_torque(
        self, q: NDArray[np.float64], tau_ext: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]:
        """Use an external joint torque the robot already estimated [Nm] (e.g. FRI); returns F_ext (6,)."""
        q = finite_array("q", q, (self.robot.n,))
        self.tau_ext = finite_array("tau_ext", tau_ext, (self.robot.n,))
        return self._map(q, self.tau_ext, dt)

    def _map(self, q: NDArray[np.float64], tau_ext: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """The filtered wrench of ``tau_ext`` [Nm] at q (the external-torque path, no observer)."""
        robot = self.robot
        J = pin.computeFrameJacobian(robot.model, self.data, q, robot.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        damping2, alpha = self._constants(dt)
        raw = np.empty(6)
        if not observer.damped_wrench(J, tau_ext, damping2, raw):  # singular J and no damping
            raw = self._singular_wrench(J, tau_ext)
        self._filter(raw, alpha)
        return self.wrench.copy()

    @staticmethod
    def _singular_wrench(J: NDArray[np.float64], tau_ext: NDArray[np.float64]) -> NDArray[np.float64]:
        """Least-squares F of J^T F = tau_ext where J J^T is singular (no damping)."""
        return np.asarray(np.linalg.lstsq(J @ J.T, J @ tau_ext, rcond=None)[0], dtype=np.float64)

    def _filter(self, raw: NDArray[np.float64], alpha: float) -> None:
        """Low-pass ``raw`` into :attr:`wrench` (in place; the update methods return copies)."""
        observer.low_pass(raw, alpha, self.wrench)

    def _constants(self, dt: float) -> tuple[float, float]:
        """lambda^2 and the low-pass coefficient, recomputed when the config or dt changes."""
        if self.config is not self._cached_config or dt != self._cached_dt:
            fc = self.config.cutoff_hz
            if self.config.observer_gain * positive("dt", dt) > 1.0:  # explicit Euler: |1 - K_O dt| < 1
                raise ValueError(
                    f"observer_gain: K_O * dt must be <= 1 for the discrete observer to converge, got "
                    f"{self.config.observer_gain:g} 1/s * {dt:g} s = {self.config.observer_gain * dt:g}"
                )
            alpha = 1.0 if fc <= 0.0 else 1.0 - math.exp(-2.0 * math.pi * fc * dt)
            self._damping2 = self.config.pinv_damping**2
            self._alpha = alpha
            self._cached_config, self._cached_dt = self.config, dt
        return self._damping2, self._alpha
