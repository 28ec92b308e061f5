"""The EDA controller: the Norton network at run time, ROS-free.

Holds the virtual trajectory x0(t), the active (blended) impedance Z and the law, and enforces the
Sunrise-style safety limits. The ``impedance_controller`` node and the in-process trial runner both
drive this one class: :meth:`EdaController.step` once per joint state.

Safety (all optional, 0 = off):
- max path deviation per DOF (x0 axes, [m, rad]): beyond it x0 is frozen at the measured pose, every
  primitive is dropped and ``path_deviation_stop`` is reported (as Sunrise stops the motion); the flag
  stays set until the next :meth:`EdaController.activate`, new primitives are accepted meanwhile;
- max Cartesian speed [m/s, rad/s]: a submovement whose peak speed exceeds it is rejected; a measured
  TCP speed beyond it freezes x0 at the measured pose and reports ``velocity_limited``;
- max control force per DOF, torque and torque-rate limits, joint-limit avoidance: in the law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.control_law import ImpedanceLaw, LawConfig, LawOutput, MotionChecks
from eda_ros.core.impedance import CartesianImpedance, ImpedanceSum, interpolate
from eda_ros.core.robot_model import RobotModel, RobotState
from eda_ros.core.validation import finite_array, non_negative, non_negative_array
from eda_ros.primitives import (
    Oscillation,
    Submovement,
    VirtualTrajectory,
    force_amplitude_to_displacement,
    min_jerk,
)


@dataclass(frozen=True)
class SafetyLimits:
    """max_path_deviation (6,) [m x3, rad x3] in x0 axes; max_cartesian_velocity [m/s];
    max_cartesian_angular_velocity [rad/s]. Zero disables a limit."""

    max_path_deviation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    max_cartesian_velocity: float = 0.0
    max_cartesian_angular_velocity: float = 0.0

    def __post_init__(self) -> None:
        dev = non_negative_array("max_path_deviation", self.max_path_deviation, (6,))
        dev.setflags(write=False)  # the controller caches the limits in the kernel's layout
        object.__setattr__(self, "max_path_deviation", dev)
        non_negative("max_cartesian_velocity", self.max_cartesian_velocity)
        non_negative("max_cartesian_angular_velocity", self.max_cartesian_angular_velocity)


@dataclass
class ControllerOutput:
    """One step: the law's output plus the poses it acted on (world frame), and the model quantities at the
    measured (q, dq) (None when the law could not run; see ``ExternalWrenchEstimator.update_from_state``)."""

    law: LawOutput
    p: NDArray[np.float64]
    R: NDArray[np.float64]
    twist: NDArray[np.float64]
    p0: NDArray[np.float64]
    R0: NDArray[np.float64]
    impedance: CartesianImpedance
    path_deviation_stop: bool = False
    velocity_limited: bool = False
    state: RobotState | None = None


class EdaController:
    """x0(t) from primitives, Z blended over transition times, tau from the law.

    Times are in seconds on the caller's clock (sim time or wall time), non-decreasing.
    """

    def __init__(
        self,
        robot: RobotModel,
        impedance: CartesianImpedance,
        law_config: LawConfig | None = None,
        limits: SafetyLimits | None = None,
    ) -> None:
        self.robot = robot
        self.law = ImpedanceLaw(robot, law_config)
        self.limits = limits or SafetyLimits()
        self._z_from = impedance
        self._z_to = impedance
        self._z_t0 = 0.0
        self._z_T = 0.0
        self.trajectory: VirtualTrajectory | None = None
        self.events: list[str] = []
        self.path_deviation_stop = False
        self.velocity_limited = False

    @property
    def active(self) -> bool:
        """True between :meth:`activate` and :meth:`deactivate`."""
        return self.trajectory is not None

    def activate(self, q: NDArray[np.float64], t: float) -> None:
        """Start at the measured configuration: x0 = current TCP pose (no jump), torque = g(q)."""
        q = self.robot.check_q("q", q)
        p, R = self.robot.tcp_pose(q)
        self.trajectory = VirtualTrajectory(p, R)
        self.law.reset(q)
        # the impedance in force goes on from here: a blend cut short by a re-arm does not restart
        held = self.impedance_at(t) if t >= self._z_t0 else self._z_to
        self._z_from = self._z_to = held
        self._z_t0, self._z_T = t, 0.0
        self.path_deviation_stop = False
        self.velocity_limited = False

    def deactivate(self) -> None:
        """Stop commanding; primitives are dropped."""
        self.trajectory = None

    def warm_up(self) -> None:
        """Every compiled call of the loop once at a generic configuration, then deactivate: a step with a
        submovement and an oscillation (the fused kernel), the law on its own with the impedance as
        matrices (as after a path-deviation stop or under an impedance sum) and a step at a non-finite
        joint state (the safe torque).

        Loads the compiled kernels now (about 1 s per process on first use) rather than in the first
        control cycle, where a real-time loop or a lockstep simulation would see the delay.
        """
        n = self.robot.n
        q = self.robot.lower + 0.4 * (self.robot.upper - self.robot.lower)
        dq = np.zeros(n)
        self.activate(q, 0.0)
        self.add_submovement(Submovement(0.0, 1.0, np.array([0.0, 0.0, 0.001])), 0.0)
        self.add_oscillation(Oscillation(0.0, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.01]), 1.0), 0.0)
        self.step(q, dq, 0.001)
        rows = self._require_active().kernel_inputs(0.002)
        self.law.compute_along(q, dq, rows, ImpedanceSum((self._z_to,)), self._limit_values)
        self.step(np.full(n, np.nan), dq, 0.003)
        self.deactivate()
        self.events.clear()

    def impedance_at(self, t: float) -> CartesianImpedance:
        """The blended impedance at ``t`` [s] (minimum-jerk blend over the transition time)."""
        if self._z_T <= 0.0 or t >= self._z_t0 + self._z_T:
            return self._z_to
        return interpolate(self._z_from, self._z_to, min_jerk((t - self._z_t0) / self._z_T)[0])

    def set_impedance(self, impedance: CartesianImpedance, transition_time: float, t: float) -> None:
        """Blend from the impedance in force at ``t`` to ``impedance`` over ``transition_time`` [s]."""
        T = non_negative("transition_time", transition_time)
        current = self.impedance_at(t)
        if T > 0.0:  # what cannot be blended is refused now, not at every later step
            interpolate(current, impedance, 0.5)
        self._z_from, self._z_to, self._z_t0, self._z_T = current, impedance, t, T

    def set_limits(self, limits: SafetyLimits) -> None:
        """Replace the safety limits."""
        self.limits = limits

    @property
    def limits(self) -> SafetyLimits:
        """The safety limits in force."""
        return self._limits

    @limits.setter
    def limits(self, limits: SafetyLimits) -> None:
        self._limits = limits
        # the layout of kernels.step.motion_checks: path deviation (6,), speed, angular speed
        self._limit_values = np.array(
            [*limits.max_path_deviation, limits.max_cartesian_velocity, limits.max_cartesian_angular_velocity]
        )

    def add_submovement(self, sm: Submovement, t: float) -> Submovement:
        """Queue a submovement (a start in the past means now); returns it in world axes."""
        traj = self._require_active()
        if sm.start_time < t:
            sm = replace(sm, start_time=t)
        v_max = self.limits.max_cartesian_velocity
        if v_max > 0.0 and sm.peak_speed() > v_max:
            raise ValueError(
                f"submovement.duration: peak speed {sm.peak_speed():.3f} m/s exceeds "
                f"max_cartesian_velocity {v_max} m/s"
            )
        w_max = self.limits.max_cartesian_angular_velocity
        peak_w = sm.peak_angular_speed()
        if w_max > 0.0 and peak_w > w_max:
            raise ValueError(
                f"submovement.duration: peak angular speed {peak_w:.3f} rad/s exceeds {w_max} rad/s"
            )
        return traj.add_submovement(sm, t)

    def add_target(
        self,
        start_time: float,
        duration: float,
        p_target: NDArray[np.float64],
        R_target: NDArray[np.float64],
        basis: str,
        id: int,
        t: float,
    ) -> Submovement:
        """Queue a submovement to an absolute pose, from x0 as it will be at its start."""
        traj = self._require_active()
        start = max(start_time, t)
        p_from, R_from = traj.pose_at(start)
        return self.add_submovement(
            Submovement.to_target(start, duration, p_from, R_from, p_target, R_target, basis, id), t
        )

    def add_oscillation(self, osc: Oscillation, t: float) -> Oscillation:
        """Overlay an oscillation (displacement amplitudes; see :meth:`displacement_amplitude`)."""
        traj = self._require_active()
        if osc.start_time < t:
            osc = replace(osc, start_time=t)
        traj.add_oscillation(osc)
        return osc

    def displacement_amplitude(self, force_amplitude: NDArray[np.float64]) -> NDArray[np.float64]:
        """Force-type amplitude (6,) [N, Nm] as displacement [m, rad] through the target stiffness."""
        return force_amplitude_to_displacement(force_amplitude, np.diag(self._z_to.K_frame))

    def cancel(self, ids: set[int] | None, t: float) -> list[int]:
        """Stop primitives by id (None = all)."""
        return self._require_active().cancel(ids, t)

    def set_virtual_pose(self, p0: NDArray[np.float64], R0: NDArray[np.float64]) -> None:
        """Drive x0 directly (external generator): base = (p0, R0), queued primitives dropped."""
        self._require_active().reset(finite_array("virtual_trajectory.position", p0, (3,)), R0)

    def step(self, q: NDArray[np.float64], dq: NDArray[np.float64], t: float) -> ControllerOutput:
        """One control step at measured (q [rad], dq [rad/s]) and time ``t`` [s]."""
        traj = self._require_active()
        Z = self.impedance_at(t)
        tau_before = self.law.tau_prev  # the last torque sent: a stop's recomputation is limited from it
        out, st, x0, checks = self.law.compute_along(q, dq, traj.kernel_inputs(t), Z, self._limit_values)
        if st is None:
            z = np.zeros(3)
            return ControllerOutput(out, z, np.eye(3), np.zeros(6), x0.p, x0.R, Z)
        res = ControllerOutput(out, st.p, st.R, checks.twist, x0.p, x0.R, Z, state=st)
        if self._path_deviation_stop(checks) or self._velocity_limited(checks):
            # Freeze x0 at the measured pose, drop primitives, and command from there this very step.
            traj.reset(st.p, st.R)
            self.law.tau_prev = tau_before
            out, _ = self.law.compute(q, dq, st.p, st.R, np.zeros(6), Z)
            res.law, res.p0, res.R0 = out, st.p, st.R
        res.path_deviation_stop = self.path_deviation_stop
        res.velocity_limited = self.velocity_limited
        return res

    def _path_deviation_stop(self, checks: MotionChecks) -> bool:
        """Stop if the law's pose error exceeded a limit in x0 axes (``checks`` from the law's step)."""
        i = checks.path_dof
        if i < 0:
            return False
        self.path_deviation_stop = True
        lim = self.limits.max_path_deviation
        self.events.append(f"path deviation stop: DOF {i} deviates {checks.deviation:.4g} > {lim[i]:.4g}")
        return True

    def _velocity_limited(self, checks: MotionChecks) -> bool:
        """Freeze if the measured TCP speed exceeded a limit (``checks`` from the law's step)."""
        if not checks.too_fast:
            return False
        lin, ang = checks.twist[:3], checks.twist[3:]
        v, w = math.sqrt(lin.dot(lin)), math.sqrt(ang.dot(ang))
        self.velocity_limited = True
        self.events.append(f"Cartesian velocity limit: {v:.3f} m/s, {w:.3f} rad/s")
        return True

    def _require_active(self) -> VirtualTrajectory:
        if self.trajectory is None:
            raise RuntimeError("controller is not active: call activate() first")
        return self.trajectory
