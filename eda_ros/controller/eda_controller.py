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

Break conditions (Sunrise's ``breakWhen``): every submovement and oscillation may carry
``BreakCondition`` s on the external wrench given to :meth:`EdaController.step`, evaluated in the same
compiled call as the law; one that fires stops its motion in that very step (a submovement keeps the
displacement it reached, an oscillation fades out over its fall time), the others go on.
:attr:`EdaController.motion_events` reports when a motion starts, finishes, breaks or is cancelled.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.control_law import ImpedanceLaw, LawConfig, LawOutput, MotionChecks
from eda_ros.core.impedance import CartesianImpedance, ImpedanceSum, interpolate
from eda_ros.core.robot_model import RobotModel, RobotState
from eda_ros.core.validation import finite_array, non_negative, non_negative_array
from eda_ros.primitives import (
    BreakCondition,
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


SUBMOVEMENT = "submovement"
OSCILLATION = "oscillation"
STARTED = "started"
FINISHED = "finished"
BROKEN = "broken"
CANCELLED = "cancelled"
BROKEN_MEMORY = 16  # motions of each kind kept in EdaController.broken
_NO_WRENCH = np.full(6, np.nan)  # before a wrench is given: no break condition holds
_NEVER = BreakCondition("force", 1e12)  # warm_up's condition


@dataclass(frozen=True)
class MotionEvent:
    """What happened to one motion at time ``t`` [s]: ``kind`` SUBMOVEMENT or OSCILLATION, its ``id``,
    ``event`` STARTED, FINISHED, BROKEN or CANCELLED; BROKEN: the index ``condition`` of the condition that
    fired and its ``value`` [N or Nm]; the external ``wrench`` (6,) [N, Nm] given to that step (world axes,
    NaN before the first); ``reason`` of a CANCELLED or BROKEN one."""

    kind: str
    id: int
    event: str
    t: float
    wrench: NDArray[np.float64]
    condition: int = -1
    value: float = 0.0
    reason: str = ""


def _wrench_array(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """``w`` as the writable float64 (6,) array the kernels take (NaN allowed: a wrench not known)."""
    if type(w) is np.ndarray and w.dtype == np.float64 and w.shape == (6,) and w.flags.writeable:
        return w
    a = np.array(w, dtype=np.float64)
    if a.shape != (6,):
        raise ValueError(f"external_wrench: expected 6 values [N, Nm], got shape {a.shape}")
    return a


class _Watch:
    """The motions the controller follows for :class:`MotionEvent` s: not yet started, or running."""

    def __init__(self) -> None:
        self.pending: list[tuple[str, Submovement | Oscillation]] = []  # not started, by start time
        self.running: list[tuple[str, Submovement | Oscillation]] = []
        self.next_change = math.inf  # [s] the earliest start or end among them

    def add(self, kind: str, prim: Submovement | Oscillation) -> None:
        self.pending.append((kind, prim))
        self.next_change = min(self.next_change, prim.start_time)

    def remove(self, prim: Submovement | Oscillation) -> str | None:
        """Stop following ``prim``; its kind, None if it was not followed."""
        for group in (self.pending, self.running):
            for k, (kind, p) in enumerate(group):
                if p is prim:
                    del group[k]
                    return kind
        return None

    def advance(self, t: float) -> list[tuple[str, Submovement | Oscillation, str]]:
        """(kind, primitive, STARTED or FINISHED) of what changed by ``t`` [s], in time order."""
        changes: list[tuple[float, str, Submovement | Oscillation, str]] = []
        pending = []
        for kind, prim in self.pending:
            if prim.start_time <= t:
                changes.append((prim.start_time, kind, prim, STARTED))
                self.running.append((kind, prim))
            else:
                pending.append((kind, prim))
        self.pending = pending
        running = []
        for kind, prim in self.running:
            if prim.finished(t):
                changes.append((prim.end_time, kind, prim, FINISHED))
            else:
                running.append((kind, prim))
        self.running = running
        self.next_change = min([p.start_time for _, p in pending] + [p.end_time for _, p in running],
                               default=math.inf)
        changes.sort(key=lambda c: c[0])
        return [(kind, prim, what) for _, kind, prim, what in changes]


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
        #: what happened to the motions, in order (the caller takes them out)
        self.motion_events: list[MotionEvent] = []
        #: ids of the motions stopped by a break condition since activation, the last BROKEN_MEMORY of each
        self.broken: dict[str, deque[int]] = {
            SUBMOVEMENT: deque(maxlen=BROKEN_MEMORY), OSCILLATION: deque(maxlen=BROKEN_MEMORY)
        }
        self._watch = _Watch()
        self._wrench = _NO_WRENCH
        self._t = 0.0  # [s] of the last step
        self.path_deviation_stop = False
        self.velocity_limited = False
        #: steps in which a limit stopped the motion (path deviation, Cartesian velocity) since
        #: construction, never reset: a caller sees a new stop as an increase; the last one's text
        self.safety_stops = 0
        self.safety_stop = ""

    @property
    def active(self) -> bool:
        """True between :meth:`activate` and :meth:`deactivate`."""
        return self.trajectory is not None

    def activate(self, q: NDArray[np.float64], t: float) -> None:
        """Start at the measured configuration: x0 = current TCP pose (no jump), torque = g(q)."""
        q = self.robot.check_q("q", q)
        p, R = self.robot.tcp_pose(q)
        self._drop_all(t, "controller activated again")
        self.trajectory = VirtualTrajectory(p, R)
        for ids in self.broken.values():
            ids.clear()
        self.law.reset(q)
        # the impedance in force goes on from here: a blend cut short by a re-arm does not restart
        held = self.impedance_at(t) if t >= self._z_t0 else self._z_to
        self._z_from = self._z_to = held
        self._z_t0, self._z_T = t, 0.0
        self.path_deviation_stop = False
        self.velocity_limited = False

    def deactivate(self, t: float | None = None) -> None:
        """Stop commanding; primitives are dropped (CANCELLED at ``t`` [s], default the last step's time)."""
        self._drop_all(self._t if t is None else t, "controller deactivated")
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
        never = (_NEVER,)
        self.add_submovement(Submovement(0.0, 1.0, np.array([0.0, 0.0, 0.001]), break_conditions=never), 0.0)
        self.add_oscillation(
            Oscillation(0.0, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.01]), 1.0, break_conditions=never), 0.0
        )
        self.step(q, dq, 0.001, np.zeros(6))
        traj = self._require_active()
        rows = traj.kernel_inputs(0.002)
        self.law.compute_along(q, dq, rows, ImpedanceSum((self._z_to,)), self._limit_values, 0.002,
                               traj.condition_rows(), np.zeros(6))
        self.step(np.full(n, np.nan), dq, 0.003)
        self.deactivate(0.003)
        self.events.clear()
        self.motion_events.clear()
        self._wrench = _NO_WRENCH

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
        self._check_joints("submovement", sm.break_conditions)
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
        sm = traj.add_submovement(sm, t)
        self._follow(SUBMOVEMENT, sm, t)
        return sm

    def add_target(
        self,
        start_time: float,
        duration: float,
        p_target: NDArray[np.float64],
        R_target: NDArray[np.float64],
        basis: str,
        id: int,
        t: float,
        break_conditions: tuple[BreakCondition, ...] = (),
    ) -> Submovement:
        """Queue a submovement to an absolute pose, from x0 as it will be at its start."""
        traj = self._require_active()
        start = max(start_time, t)
        p_from, R_from = traj.pose_at(start)
        sm = Submovement.to_target(start, duration, p_from, R_from, p_target, R_target, basis, id,
                                   break_conditions)
        return self.add_submovement(sm, t)

    def add_oscillation(self, osc: Oscillation, t: float) -> Oscillation:
        """Overlay an oscillation (displacement amplitudes; see :meth:`displacement_amplitude`)."""
        traj = self._require_active()
        self._check_joints("oscillation", osc.break_conditions)
        if osc.start_time < t:
            osc = replace(osc, start_time=t)
        traj.add_oscillation(osc)
        self._follow(OSCILLATION, osc, t)
        return osc

    def _check_joints(self, kind: str, conditions: tuple[BreakCondition, ...]) -> None:
        """ValueError naming the condition whose joint index is not a joint of the robot."""
        for i, c in enumerate(conditions):
            if c.type == "joint_torque" and c.joint >= self.robot.n:
                raise ValueError(f"{kind}.break_conditions[{i}].joint: a joint index 0 .. "
                                 f"{self.robot.n - 1}, got {c.joint}")

    def _follow(self, kind: str, prim: Submovement | Oscillation, t: float) -> None:
        """Report the motion's events from now on (STARTED at once if it starts now)."""
        self._watch.add(kind, prim)
        if prim.start_time <= t:
            self._report_changes(t)

    def displacement_amplitude(self, force_amplitude: NDArray[np.float64]) -> NDArray[np.float64]:
        """Force-type amplitude (6,) [N, Nm] as displacement [m, rad] through the target stiffness."""
        return force_amplitude_to_displacement(force_amplitude, np.diag(self._z_to.K_frame))

    def cancel(self, ids: set[int] | None, t: float, reason: str = "cancelled") -> list[int]:
        """Stop primitives by id (None = all) at ``t`` [s]; returns the ids stopped."""
        traj = self._require_active()
        prims: list[Submovement | Oscillation] = [*traj.submovements, *traj.oscillations]
        hit = [p for p in prims if (ids is None or p.id in ids) and not p.finished(t)]
        stopped = traj.cancel(ids, t)
        for prim in hit:
            self._stopped(prim, CANCELLED, t, reason=reason)
        return stopped

    def set_virtual_pose(
        self, p0: NDArray[np.float64], R0: NDArray[np.float64], t: float | None = None
    ) -> None:
        """Drive x0 directly (external generator): base = (p0, R0), queued primitives dropped (CANCELLED at
        ``t`` [s], default the last step's time)."""
        traj = self._require_active()
        p0 = finite_array("virtual_trajectory.position", p0, (3,))
        traj.reset(p0, R0)
        self._drop_all(self._t if t is None else t, "x0 set by a pose")

    def _drop_all(self, t: float, reason: str) -> None:
        """Every followed motion is CANCELLED at ``t`` [s] with ``reason`` (the primitives are dropped)."""
        watch = self._watch
        for kind, prim in [*watch.pending, *watch.running]:
            event = MotionEvent(kind, prim.id, CANCELLED, t, self._wrench.copy(), reason=reason)
            self.motion_events.append(event)
        self._watch = _Watch()

    def _stopped(self, prim: Submovement | Oscillation, event: str, t: float, condition: int = -1,
                 value: float = 0.0, reason: str = "") -> None:
        """``prim`` was stopped at ``t`` [s] (BROKEN or CANCELLED): report it, stop following it."""
        kind = self._watch.remove(prim)
        if kind is not None:
            self.motion_events.append(
                MotionEvent(kind, prim.id, event, t, self._wrench.copy(), condition, value, reason)
            )

    def _report_changes(self, t: float) -> None:
        """STARTED and FINISHED of the followed motions by ``t`` [s]."""
        for kind, prim, what in self._watch.advance(t):
            self.motion_events.append(MotionEvent(kind, prim.id, what, t, self._wrench.copy()))

    def _break(self, traj: VirtualTrajectory, t: float) -> None:
        """Stop every motion whose break condition fired in this step at ``t`` [s] (BROKEN)."""
        for prim, i, value in traj.fired_conditions():
            if prim.cancel_time is not None:
                continue  # two conditions of one motion fired together: the first is reported
            traj.stop(prim, t)
            kind = SUBMOVEMENT if isinstance(prim, Submovement) else OSCILLATION
            self.broken[kind].append(prim.id)
            self._stopped(prim, BROKEN, t, i, value, prim.break_conditions[i].describe())

    def step(
        self,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        t: float,
        external_wrench: NDArray[np.float64] | None = None,
    ) -> ControllerOutput:
        """One control step at measured (q [rad], dq [rad/s]) and time ``t`` [s]. ``external_wrench`` (6,)
        [N, Nm]: the estimated external wrench at the TCP in world axes, which the break conditions read
        (None: the last one given; before any, and where it is not finite, no condition holds)."""
        traj = self._require_active()
        self._t = t
        if external_wrench is not None and external_wrench is not self._wrench:
            self._wrench = _wrench_array(external_wrench)
        if t >= self._watch.next_change:
            self._report_changes(t)
        Z = self.impedance_at(t)
        tau_before = self.law.tau_prev  # the last torque sent: a stop's recomputation is limited from it
        out, st, x0, checks = self.law.compute_along(
            q, dq, traj.kernel_inputs(t), Z, self._limit_values, t, traj.condition_rows(), self._wrench
        )
        while checks.fired:
            # x0 stops where it is in this step: the broken motions frozen at t, the step computed again
            self._break(traj, t)
            self.law.tau_prev = tau_before
            out, st, x0, checks = self.law.compute_along(
                q, dq, traj.kernel_inputs(t), Z, self._limit_values, t, traj.condition_rows(), self._wrench
            )
        if st is None:
            z = np.zeros(3)
            return ControllerOutput(out, z, np.eye(3), np.zeros(6), x0.p, x0.R, Z)
        res = ControllerOutput(out, st.p, st.R, checks.twist, x0.p, x0.R, Z, self.path_deviation_stop,
                               self.velocity_limited, st)  # fmt: skip
        if (checks.path_dof >= 0 or checks.too_fast) and (
            self._path_deviation_stop(checks) or self._velocity_limited(checks)
        ):
            # Freeze x0 at the measured pose, drop primitives, and command from there this very step.
            traj.reset(st.p, st.R)
            self._drop_all(t, self.events[-1])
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
        self._limit_stop(f"path deviation stop: DOF {i} deviates {checks.deviation:.4g} > {lim[i]:.4g}")
        return True

    def _velocity_limited(self, checks: MotionChecks) -> bool:
        """Freeze if the measured TCP speed exceeded a limit (``checks`` from the law's step)."""
        if not checks.too_fast:
            return False
        lin, ang = checks.twist[:3], checks.twist[3:]
        v, w = math.sqrt(lin.dot(lin)), math.sqrt(ang.dot(ang))
        self.velocity_limited = True
        self._limit_stop(f"Cartesian velocity limit: {v:.3f} m/s, {w:.3f} rad/s")
        return True

    def _limit_stop(self, what: str) -> None:
        """A limit stopped the motion this step: counted, kept as the last stop, and an event."""
        self.safety_stops += 1
        self.safety_stop = what
        self.events.append(what)

    def _require_active(self) -> VirtualTrajectory:
        if self.trajectory is None:
            raise RuntimeError("controller is not active: call activate() first")
        return self.trajectory
