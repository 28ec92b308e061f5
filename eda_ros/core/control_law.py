"""The EDA control law: tau = J^T F + g(q) (+ C dq) + null-space posture + joint-limit avoidance.

F = Z(x0 - x) is the Norton network's wrench at the TCP (LOCAL_WORLD_ALIGNED). No inverse kinematics.
Every output torque is finite, within the per-joint limits and the torque-rate limit; a non-finite input
yields the safe torque (gravity compensation plus joint damping, or the last safe torque) and an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .impedance import CartesianImpedance, ImpedanceSum, JointImpedance, pose_error
from .robot_model import RobotModel, RobotState
from .validation import finite_array, non_negative, non_negative_array, positive

IIWA14_TORQUE_LIMIT = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])  # [Nm]
SAFE_JOINT_DAMPING = 2.0  # [Nms/rad] joint damping of the safe torque


@dataclass(frozen=True)
class LawConfig:
    """Parameters of the law; arrays of length n (joints) or 6 (Cartesian DOF, x0 axes).

    Args:
        dt: control period [s] > 0 (for the torque-rate limit).
        torque_limit: (n,) [Nm] > 0.
        torque_rate_limit: (n,) [Nm/s] > 0.
        max_control_force: (6,) [N, Nm] per DOF in x0 axes; 0 = no limit.
        compensate_coriolis: add C(q, dq) dq.
        compensate_gravity: add g(q) (off when the robot compensates its own weight, as in FRI torque mode).
        nullspace: posture impedance projected into the null space of the TCP task (None = off).
        q_nullspace: (n,) posture [rad] for the null-space term (None = the posture at activation).
        joint_limit_margin: [rad] distance from a limit where avoidance starts (0 = off).
        joint_limit_stiffness: [Nm/rad] of the avoidance spring.
    """

    dt: float = 0.001
    torque_limit: NDArray[np.float64] = field(default_factory=lambda: IIWA14_TORQUE_LIMIT.copy())
    torque_rate_limit: NDArray[np.float64] = field(default_factory=lambda: np.full(7, 20000.0))
    max_control_force: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    compensate_coriolis: bool = True
    compensate_gravity: bool = True
    nullspace: JointImpedance | None = None
    q_nullspace: NDArray[np.float64] | None = None
    joint_limit_margin: float = 0.1
    joint_limit_stiffness: float = 200.0

    def __post_init__(self) -> None:
        positive("dt", self.dt)
        n = np.asarray(self.torque_limit).shape
        tl = finite_array("torque_limit", self.torque_limit)
        if tl.ndim != 1 or np.any(tl <= 0.0):
            raise ValueError(f"torque_limit: a vector of values > 0, got {self.torque_limit!r}")
        object.__setattr__(self, "torque_limit", tl)
        rate = finite_array("torque_rate_limit", self.torque_rate_limit, n)
        if np.any(rate <= 0.0):
            raise ValueError(f"torque_rate_limit: values must be > 0, got {self.torque_rate_limit!r}")
        object.__setattr__(self, "torque_rate_limit", rate)
        object.__setattr__(
            self, "max_control_force", non_negative_array("max_control_force", self.max_control_force, (6,))
        )
        if self.q_nullspace is not None:
            object.__setattr__(self, "q_nullspace", finite_array("q_nullspace", self.q_nullspace, n))
        non_negative("joint_limit_margin", self.joint_limit_margin)
        non_negative("joint_limit_stiffness", self.joint_limit_stiffness)


@dataclass
class LawOutput:
    """One evaluation: torque (n,) [Nm], commanded wrench F (6,) [N, Nm], stored energy [J], flags."""

    tau: NDArray[np.float64]
    wrench: NDArray[np.float64]
    energy: float
    torque_limited: bool = False
    torque_rate_limited: bool = False
    force_limited: bool = False
    joint_limit_active: bool = False
    error: str = ""


class ImpedanceLaw:
    """Stateful law (it remembers the last torque for the rate limit)."""

    def __init__(self, robot: RobotModel, config: LawConfig | None = None) -> None:
        self.robot = robot
        self.config = config or LawConfig(
            torque_limit=robot.effort_limit, torque_rate_limit=np.full(robot.n, 20000.0)
        )
        if self.config.torque_limit.shape != (robot.n,):
            raise ValueError(
                f"torque_limit: expected {robot.n} values, got {self.config.torque_limit.shape[0]}"
            )
        self.tau_prev: NDArray[np.float64] | None = None
        self.q_nullspace = self.config.q_nullspace
        self._derived_for: LawConfig | None = None
        self._derived: _Derived = self._constants()

    def _constants(self) -> _Derived:
        """Per-config constants of the hot path, recomputed whenever ``config`` is replaced."""
        cfg = self.config
        if cfg is not self._derived_for:
            m = cfg.joint_limit_margin
            lim = cfg.max_control_force
            self._derived = _Derived(
                bool(np.any(lim > 0.0)),
                lim > 0.0,
                -lim,
                lim.copy(),
                cfg.torque_rate_limit * cfg.dt,
                self.robot.lower + m,
                self.robot.upper - m,
            )
            self._derived_for = cfg
        return self._derived

    def set_nullspace(self, nullspace: JointImpedance | None) -> None:
        """Replace the null-space posture impedance (None = off)."""
        self.config = replace(self.config, nullspace=nullspace)

    def set_max_control_force(self, max_control_force: NDArray[np.float64]) -> None:
        """Replace the per-DOF force limit (6,) [N, Nm] in x0 axes, 0 = no limit."""
        self.config = replace(self.config, max_control_force=max_control_force)

    def reset(self, q: NDArray[np.float64], tau: NDArray[np.float64] | None = None) -> None:
        """Start from q (the null-space posture unless configured) and torque tau (default g(q))."""
        q = self.robot.check_q("q", q)
        if self.config.q_nullspace is None:
            self.q_nullspace = q.copy()
        self.tau_prev = self.robot.gravity(q) if tau is None else finite_array("tau", tau, (self.robot.n,))

    def compute(
        self,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        p0: NDArray[np.float64],
        R0: NDArray[np.float64],
        twist0: NDArray[np.float64],
        impedance: CartesianImpedance | ImpedanceSum,
    ) -> tuple[LawOutput, RobotState | None]:
        """Torque for measured (q [rad], dq [rad/s]) and x0 = (p0 [m], R0, twist0 [m/s, rad/s]) under Z."""
        if not (_finite(q) and _finite(dq) and _finite(p0) and _finite(R0) and _finite(twist0)):
            return self._safe(q, dq, "non-finite input (q, dq or x0)"), None
        if q.shape != (self.robot.n,) or dq.shape != (self.robot.n,):
            return self._safe(q, dq, f"q/dq: expected {self.robot.n} values"), None
        st = self.robot.update(q, dq)
        F, energy = impedance.wrench(pose_error(p0, R0, st.p, st.R), twist0 - st.J @ dq, R0, st.Lambda)
        out = LawOutput(np.zeros(self.robot.n), F, energy)
        cfg = self.config
        const = self._constants()
        if const.force_limit_on:
            F = self._limit_force(F, R0, out)
        JT = st.J.T
        tau = JT @ F + (st.nle if cfg.compensate_coriolis else st.g)
        if not cfg.compensate_gravity:
            tau = tau - st.g
        if cfg.nullspace is not None and self.q_nullspace is not None:
            tau0 = cfg.nullspace.torque(self.q_nullspace, q, dq, st.M)
            tau += tau0 - JT @ (st.Lambda @ (st.J @ (st.Minv @ tau0)))
        if cfg.joint_limit_margin > 0.0:
            tau_jl = self._joint_limit_torque(q, dq, st, out)
            if tau_jl is not None:
                tau += tau_jl
        if not _finite(tau):
            return self._safe(q, dq, "non-finite torque from the law (check the impedance and x0)"), st
        out.tau = self._limit(tau, out)
        return out, st

    def _limit_force(
        self, F: NDArray[np.float64], R0: NDArray[np.float64], out: LawOutput
    ) -> NDArray[np.float64]:
        const = self._constants()
        f_l, m_l = R0.T @ F[:3], R0.T @ F[3:]
        local = np.concatenate([f_l, m_l])
        # np.clip(local, -lim, lim) on the limited DOF, the others untouched
        bounded = np.minimum(np.maximum(local, const.force_low), const.force_high)
        clipped = np.where(const.force_active, bounded, local)
        if (clipped != local).any():
            out.force_limited = True
            F = np.concatenate([R0 @ clipped[:3], R0 @ clipped[3:]])
            out.wrench = F
        return F

    def _joint_limit_torque(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], st: RobotState, out: LawOutput
    ) -> NDArray[np.float64] | None:
        """The avoidance torque, or None when every joint is outside its margin (nothing to add)."""
        const = self._constants()
        lo = const.lower_margin - q
        hi = q - const.upper_margin
        if not (lo.max() > 0.0 or hi.max() > 0.0):
            return None
        k = self.config.joint_limit_stiffness
        push = np.where(lo > 0.0, k * lo, 0.0) - np.where(hi > 0.0, k * hi, 0.0)
        if not push.any():
            return None
        out.joint_limit_active = True
        inside = (lo > 0.0) | (hi > 0.0)
        damping = 2.0 * 0.7 * np.sqrt(k * st.M.diagonal())
        return push - np.where(inside, damping * dq, 0.0)

    def _limit(self, tau: NDArray[np.float64], out: LawOutput) -> NDArray[np.float64]:
        lim = self.config.torque_limit
        if self.tau_prev is not None:
            step = self._constants().rate_step
            lo, hi = self.tau_prev - step, self.tau_prev + step
            if (tau < lo).any() or (tau > hi).any():
                out.torque_rate_limited = True
                tau = np.minimum(np.maximum(tau, lo), hi)  # np.clip without its overhead
        if (np.abs(tau) > lim).any():
            out.torque_limited = True
            tau = np.minimum(np.maximum(tau, -lim), lim)
        self.tau_prev = tau
        return tau

    def safe_torque(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """g(q) (if compensated) minus joint damping when q and dq are usable, else the last safe torque."""
        n = self.robot.n
        if q.shape == (n,) and _finite(q):
            tau = self.robot.gravity(q) if self.config.compensate_gravity else np.zeros(n)
            if dq.shape == (n,) and _finite(dq):
                tau = tau - SAFE_JOINT_DAMPING * dq
            return tau
        return self.tau_prev.copy() if self.tau_prev is not None else np.zeros(n)

    def _safe(self, q: NDArray[np.float64], dq: NDArray[np.float64], error: str) -> LawOutput:
        out = LawOutput(np.zeros(self.robot.n), np.zeros(6), 0.0, error=error)
        out.tau = self._limit(
            self.safe_torque(np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64)), out
        )
        return out


@dataclass(frozen=True)
class _Derived:
    """Constants derived from a LawConfig: any force limit set, the limited DOF and their bounds, the torque
    step per cycle [Nm], and the joint positions [rad] where limit avoidance starts."""

    force_limit_on: bool
    force_active: NDArray[np.bool_]
    force_low: NDArray[np.float64]
    force_high: NDArray[np.float64]
    rate_step: NDArray[np.float64]
    lower_margin: NDArray[np.float64]
    upper_margin: NDArray[np.float64]


def _finite(a: NDArray[np.float64]) -> bool:
    # np.add.reduce is what np.sum runs, without its Python-level dispatch
    return math.isfinite(np.add.reduce(a, axis=None))
