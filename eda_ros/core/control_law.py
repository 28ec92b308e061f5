"""The EDA control law: tau = J^T F + g(q) (+ C dq) + null-space posture + joint-limit avoidance.

F = Z(x0 - x) is the Norton network's wrench at the TCP (LOCAL_WORLD_ALIGNED). No inverse kinematics.
Every output torque is finite, within the per-joint limits and the torque-rate limit; a non-finite input
yields the safe torque (gravity compensation plus joint damping, or the last safe torque) and an error.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .impedance import CartesianImpedance, ImpedanceSum, JointImpedance
from .kernels import codes
from .kernels.breaks import BRK_COLUMNS, evaluate_breaks
from .kernels.law import law_params_dtype, law_step, limit_torque
from .kernels.linalg import all_finite
from .kernels.step import motion_checks, trajectory_law_step
from .kernels.trajectory import TrajectoryPoint, TrajectoryRows, compose_trajectory
from .robot_model import LAMBDA_REGULARISATION, RobotModel, RobotState
from .validation import finite_array, non_negative, non_negative_array, positive, sum_is_finite

IIWA14_TORQUE_LIMIT = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])  # [Nm]
SAFE_JOINT_DAMPING = 2.0  # [Nms/rad] joint damping of the safe torque
_NO_BREAKS = np.zeros((0, BRK_COLUMNS))  # compute_along without break conditions
_NO_WRENCH = np.full(6, np.nan)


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
        joint_limit_damping_ratio: damping ratio >= 0 of the avoidance spring (D = 2 xi sqrt(K M_ii));
            0.7, as the impedances' default, damps it near critically.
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
    joint_limit_damping_ratio: float = 0.7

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
        non_negative("joint_limit_damping_ratio", self.joint_limit_damping_ratio)


@dataclass
class LawOutput:
    """One evaluation: torque (n,) [Nm], commanded wrench F (6,) [N, Nm], stored energy [J], flags, and the
    pose error e = [p0 - p, log(R0 R^T)] (6,) [m, rad] in world axes (zeros when the law could not run)."""

    tau: NDArray[np.float64]
    wrench: NDArray[np.float64]
    energy: float
    torque_limited: bool = False
    torque_rate_limited: bool = False
    force_limited: bool = False
    joint_limit_active: bool = False
    error: str = ""
    pose_error: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))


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
        self._KD = np.empty((6, 6)), np.empty((6, 6))  # scratch: (K, D) of a diagonal impedance
        self._diagonal_for: CartesianImpedance | None = None
        self._diagonal: tuple[object, ...] = ()
        self._derived: _Derived = self._constants()

    def _constants(self) -> _Derived:
        """Per-config constants of the hot path, recomputed whenever ``config`` is replaced."""
        cfg = self.config
        if cfg is not self._derived_for:
            m = cfg.joint_limit_margin
            lim = cfg.max_control_force
            ns = cfg.nullspace
            k_ns = np.asarray(ns.stiffness if ns is not None else 0.0)
            if k_ns.ndim == 1 and k_ns.shape != (self.robot.n,):
                n = self.robot.n
                raise ValueError(f"nullspace_stiffness: expected {n} values or one, got {k_ns.size}")
            n = self.robot.n
            params = np.zeros(1, dtype=law_params_dtype(n))
            c = params[0]
            c["force_limit_on"] = bool(np.any(lim > 0.0))
            c["force_high"] = lim
            c["compensate_coriolis"] = cfg.compensate_coriolis
            c["compensate_gravity"] = cfg.compensate_gravity
            c["nullspace_k"] = np.broadcast_to(k_ns, (n,))
            c["nullspace_xi"] = ns.damping_ratio if ns is not None else 0.0
            c["joint_limit_on"] = m > 0.0
            c["lower_margin"] = self.robot.lower + m
            c["upper_margin"] = self.robot.upper - m
            c["joint_limit_k"] = cfg.joint_limit_stiffness
            c["joint_limit_xi"] = cfg.joint_limit_damping_ratio
            c["rate_step"] = cfg.torque_rate_limit * cfg.dt
            c["torque_limit"] = cfg.torque_limit
            self._derived = _Derived(params, ns is not None, np.zeros(6))
            self._derived_for = cfg
        return self._derived

    def set_nullspace(self, nullspace: JointImpedance | None) -> None:
        """Replace the null-space posture impedance (None = off); ValueError (nothing changed) if it does not
        fit the robot."""
        old = self.config
        self.config = replace(old, nullspace=nullspace)
        try:
            self._constants()
        except ValueError:
            self.config = old
            raise

    def set_max_control_force(self, max_control_force: NDArray[np.float64]) -> None:
        """Replace the per-DOF force limit (6,) [N, Nm] in x0 axes, 0 = no limit."""
        self.config = replace(self.config, max_control_force=max_control_force)

    def reset(self, q: NDArray[np.float64], tau: NDArray[np.float64] | None = None) -> None:
        """Start from q (the null-space posture unless configured) and torque tau (default the hold torque,
        :meth:`hold_torque`: the torque-rate limit then ramps the first commands from it)."""
        q = self.robot.check_q("q", q)
        if self.config.q_nullspace is None:
            self.q_nullspace = q.copy()
        self.tau_prev = self.hold_torque(q) if tau is None else finite_array("tau", tau, (self.robot.n,))

    def hold_torque(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The torque [Nm] that holds the robot at q without us: g(q) if the law compensates gravity, else
        zeros (the robot compensates its own weight, FRI torque mode)."""
        if self.config.compensate_gravity:
            return self.robot.gravity(q)
        return np.zeros(self.robot.n)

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
        if q.shape != (self.robot.n,) or dq.shape != (self.robot.n,):
            return self._safe(q, dq, f"q/dq: expected {self.robot.n} values"), None
        if not all_finite(q, dq, p0, R0, twist0):
            return self._safe(q, dq, "non-finite input (q, dq or x0)"), None
        st = self.robot.update(q, dq)
        const = self._constants()
        n = self.robot.n
        if isinstance(impedance, CartesianImpedance) and impedance.is_diagonal:
            Z = self._diagonal_args(impedance)
        else:
            Z = (codes.IMPEDANCE_MATRICES, const.zero_6, const.zero_6, *impedance.matrices(R0, st.Lambda))
        tau, F, e = np.empty(n), np.empty(6), np.empty(6)
        memory = self._memory(q, tau)
        flags, energy = law_step(st.buffers(), q, dq, p0, R0, twist0, Z, const.params, memory, tau, F, e)
        return self._output(q, dq, flags, energy, tau, F, e), st

    def compute_along(
        self,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        x0_rows: TrajectoryRows,
        impedance: CartesianImpedance | ImpedanceSum,
        limits: NDArray[np.float64],
        t: float = 0.0,
        breaks: NDArray[np.float64] = _NO_BREAKS,
        wrench: NDArray[np.float64] = _NO_WRENCH,
    ) -> tuple[LawOutput, RobotState | None, TrajectoryPoint, MotionChecks]:
        """:meth:`compute` with x0 composed from ``x0_rows`` (:meth:`VirtualTrajectory.kernel_inputs`) in the
        same compiled call, plus the controller's checks against ``limits`` (8,) = max path deviation (6,)
        [m, rad] in x0 axes, max speed [m/s], max angular speed [rad/s] (0 = off); see
        ``kernels.step.motion_checks``; and the break-condition rows ``breaks``
        (:meth:`VirtualTrajectory.condition_rows`, updated in place) at time ``t`` [s] on the external
        ``wrench`` (6,) [N, Nm] (``kernels.breaks.evaluate_breaks``, whenever the model state is computed).
        Returns (output, model state, x0, checks)."""
        n = self.robot.n
        x0 = TrajectoryPoint(np.empty(3), np.empty((3, 3)), np.empty(6), np.empty(6))
        x0_out = x0.buffers()
        diagonal = isinstance(impedance, CartesianImpedance) and impedance.is_diagonal
        if diagonal and q.shape == (n,) and dq.shape == (n,):
            assert isinstance(impedance, CartesianImpedance)
            robot = self.robot
            state = robot.new_state(q, dq)
            const = self._constants()
            tau, F, e, twist = np.empty(n), np.empty(6), np.empty(6), np.empty(6)
            status, flags, energy, dof, dev, fast, fired = trajectory_law_step(
                x0_rows, x0_out, q, dq, robot.rigid_body_record, LAMBDA_REGULARISATION, state.buffers(),
                self._diagonal_args(impedance), const.params, self._memory(q, tau), limits, t, breaks, wrench,
                tau, F, e, twist,
            )  # fmt: skip
            if status == codes.X0_NOT_FINITE:
                out = self._safe(q, dq, "non-finite input (q, dq or x0)")
                return out, None, x0, MotionChecks(-1, 0.0, False, np.zeros(6), fired)
            if status == codes.MODEL_OK:
                out = self._output(q, dq, flags, energy, tau, F, e)
                if out.error:  # the safe torque: no pose error to check, the measured speed still counts
                    dof, dev = -1, 0.0
                return out, state, x0, MotionChecks(dof, dev, fast, twist, fired)
            if status == codes.STATE_NOT_FINITE:  # x0 was not composed
                compose_trajectory(*x0_rows, *x0_out)
        else:  # the law's own checks, or an impedance given as matrices
            compose_trajectory(*x0_rows, *x0_out)
        # the separate path (also where the model needs Pinocchio's inverse or a pseudo-inverse)
        out, st = self.compute(q, dq, x0.p, x0.R, x0.twist, impedance)
        if st is None:
            return out, st, x0, _NO_CHECKS
        twist = np.empty(6)
        found = motion_checks(st.J, dq, out.pose_error, x0.R, limits, twist)
        fired = evaluate_breaks(breaks, t, wrench, st.R, st.J) if breaks.shape[0] else 0
        return out, st, x0, MotionChecks(*found, twist, fired)

    def _diagonal_args(self, Z: CartesianImpedance) -> tuple[object, ...]:
        """``kernels.law.ImpedanceArgs`` of a diagonal impedance as a plain tuple (K, D: scratch it fills),
        kept for the last impedance (the same object at every step outside a blend)."""
        if Z is not self._diagonal_for:
            mode = codes.IMPEDANCE_TOOL_DIAGONAL if Z.frame == "tool" else codes.IMPEDANCE_WORLD_DIAGONAL
            self._diagonal = mode, Z.stiffness, Z.damping_ratio, *self._KD
            self._diagonal_for = Z
        return self._diagonal

    def _memory(
        self, q: NDArray[np.float64], tau: NDArray[np.float64]
    ) -> tuple[bool, NDArray[np.float64], NDArray[np.float64], bool]:
        """(null space on, its posture, last torque, whether there is one): ``kernels.law.LawMemory`` as a
        plain tuple; ``q`` and ``tau`` stand in for the posture and the last torque when there is none."""
        return (
            self._derived.nullspace_on and self.q_nullspace is not None,
            self.q_nullspace if self.q_nullspace is not None else q,
            self.tau_prev if self.tau_prev is not None else tau,
            self.tau_prev is not None,
        )

    def _output(
        self,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        flags: int,
        energy: float,
        tau: NDArray[np.float64],
        F: NDArray[np.float64],
        e: NDArray[np.float64],
    ) -> LawOutput:
        """The LawOutput of one ``law_step`` (the safe torque if it was not finite); remembers the torque."""
        if flags & codes.NON_FINITE:
            return self._safe(q, dq, "non-finite torque from the law (check the impedance and x0)")
        out = LawOutput(  # positional: this runs at every step
            tau,
            F,
            energy,
            flags & codes.TORQUE_LIMITED != 0,
            flags & codes.TORQUE_RATE_LIMITED != 0,
            flags & codes.FORCE_LIMITED != 0,
            flags & codes.JOINT_LIMIT_ACTIVE != 0,
            "",
            e,
        )
        self.tau_prev = tau
        return out

    def _limit(self, tau: NDArray[np.float64], out: LawOutput) -> NDArray[np.float64]:
        """``tau`` within the rate step around the last torque and the absolute limit; sets the flags."""
        prev = self.tau_prev
        tau = np.array(tau, dtype=np.float64)
        rate_step = self._constants().params[0]["rate_step"]  # [Nm per cycle]
        flags = limit_torque(
            tau, prev if prev is not None else tau, prev is not None, rate_step, self.config.torque_limit
        )
        out.torque_rate_limited = bool(flags & codes.TORQUE_RATE_LIMITED)
        out.torque_limited = bool(flags & codes.TORQUE_LIMITED)
        self.tau_prev = tau
        return tau

    def safe_torque(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """g(q) (if compensated) minus joint damping when q and dq are usable, else the last safe torque."""
        n = self.robot.n
        if q.shape == (n,) and sum_is_finite(q):
            tau = self.robot.gravity(q) if self.config.compensate_gravity else np.zeros(n)
            if dq.shape == (n,) and sum_is_finite(dq):
                tau = tau - SAFE_JOINT_DAMPING * dq
            return tau
        return self.tau_prev.copy() if self.tau_prev is not None else np.zeros(n)

    def _safe(self, q: NDArray[np.float64], dq: NDArray[np.float64], error: str) -> LawOutput:
        out = LawOutput(np.zeros(self.robot.n), np.zeros(6), 0.0, error=error)
        out.tau = self._limit(
            self.safe_torque(np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64)), out
        )
        return out


class MotionChecks(NamedTuple):
    """The controller's checks of one step (``kernels.step.motion_checks``): the first x0 DOF beyond its path
    deviation limit (-1 if none) and that deviation [m or rad], whether a speed limit was exceeded, and the
    TCP twist J dq (6,) [m/s, rad/s] they used (zeros when the law could not run), and how many break
    conditions fired (``kernels.breaks.evaluate_breaks``)."""

    path_dof: int
    deviation: float
    too_fast: bool
    twist: NDArray[np.float64]
    fired: int = 0


_NO_CHECKS = MotionChecks(-1, 0.0, False, np.zeros(6))
_NO_CHECKS.twist.setflags(write=False)


@dataclass(frozen=True)
class _Derived:
    """Constants derived from a LawConfig: the law kernels' record (``kernels.law.law_params_dtype``),
    whether the config has a null-space term, and six zeros."""

    params: NDArray[np.void]
    nullspace_on: bool
    zero_6: NDArray[np.float64]

