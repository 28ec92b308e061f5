"""Message <-> core conversion. Every ``*_from_msg`` validates all fields and raises ValueError naming one.

User-facing 6-vectors are X, Y, Z, A, B, C; quaternions (x, y, z, w); times in ROS time [s].
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, Twist, Vector3, Wrench
from numpy.typing import NDArray

from eda_ros.controller.config import ControllerConfig
from eda_ros.controller.eda_controller import (
    OSCILLATION,
    SUBMOVEMENT,
    ControllerOutput,
    EdaController,
    MotionEvent,
    SafetyLimits,
)
from eda_ros.core import so3
from eda_ros.core.impedance import DAMPING_RATIO_RANGE, CartesianImpedance, JointImpedance
from eda_ros.core.kuka import core_to_xyzabc, xyzabc_index_to_core, xyzabc_to_core
from eda_ros.core.validation import finite_array, finite_scalar, in_range, non_negative
from eda_ros.primitives import BREAK_FRAMES, MAX_BREAK_CONDITIONS, BreakCondition, Oscillation, Submovement
from eda_ros.sequencer import (
    Cancel,
    Command,
    HoldPose,
    SendOscillation,
    SendSubmovement,
    SequenceMachine,
    SetImpedance,
)
from eda_ros_msgs.msg import BreakCondition as BreakConditionMsg
from eda_ros_msgs.msg import Cancel as CancelMsg
from eda_ros_msgs.msg import CartesianImpedance as ImpedanceMsg
from eda_ros_msgs.msg import ControllerState, SequencerState
from eda_ros_msgs.msg import MotionEvent as MotionEventMsg
from eda_ros_msgs.msg import Oscillation as OscillationMsg
from eda_ros_msgs.msg import Submovement as SubmovementMsg

FRAMES = ("tool", "world")
_BREAK_TYPES = {BreakConditionMsg.FORCE: "force", BreakConditionMsg.TORQUE: "torque",
                BreakConditionMsg.JOINT_TORQUE: "joint_torque"}
_EVENTS = {"started": MotionEventMsg.STARTED, "finished": MotionEventMsg.FINISHED,
           "broken": MotionEventMsg.BROKEN, "cancelled": MotionEventMsg.CANCELLED}
_KINDS = {SUBMOVEMENT: MotionEventMsg.SUBMOVEMENT, OSCILLATION: MotionEventMsg.OSCILLATION}

# The limits sent with an impedance when no sequence is named: the controller's defaults
SEQUENCER_LIMITS = ControllerConfig()


def stamp_to_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def seconds_to_stamp(t: float) -> Time:
    """Seconds as builtin_interfaces/Time, nanoseconds rounded (a fraction that rounds up to 1 s carries)."""
    sec = math.floor(t)
    nanosec = round((t - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=int(sec), nanosec=int(nanosec))


def vector3(name: str, v: Vector3) -> NDArray[np.float64]:
    """A finite (3,) array from a Vector3."""
    return finite_array(name, [v.x, v.y, v.z], (3,))


def pose_from_msg(name: str, pose: Pose) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(p [m], R) from a Pose; the quaternion must be finite and of norm 1 +- 1e-3."""
    p = finite_array(f"{name}.position", [pose.position.x, pose.position.y, pose.position.z], (3,))
    o = pose.orientation
    q = finite_array(f"{name}.orientation", [o.x, o.y, o.z, o.w], (4,))
    if abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
        raise ValueError(f"{name}.orientation: quaternion norm must be 1, got {np.linalg.norm(q):.6g}")
    return p, so3.quat_to_matrix(q)


def pose_to_msg(p: NDArray[np.float64], R: NDArray[np.float64]) -> Pose:
    """Pose from (p [m], R)."""
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in p)
    qx, qy, qz, qw = so3.matrix_to_quat(R)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (
        float(qx),
        float(qy),
        float(qz),
        float(qw),
    )
    return msg


def twist_to_msg(twist: NDArray[np.float64]) -> Twist:
    """Twist from (6,) [m/s, rad/s]."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z = (float(v) for v in twist[:3])
    msg.angular.x, msg.angular.y, msg.angular.z = (float(v) for v in twist[3:])
    return msg


def wrench_to_msg(w: NDArray[np.float64]) -> Wrench:
    """Wrench from (6,) [N, Nm]."""
    msg = Wrench()
    msg.force.x, msg.force.y, msg.force.z = (float(v) for v in w[:3])
    msg.torque.x, msg.torque.y, msg.torque.z = (float(v) for v in w[3:])
    return msg


def wrench_from_msg(name: str, w: Wrench) -> NDArray[np.float64]:
    """(6,) [N, Nm] from a Wrench."""
    return finite_array(name, [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], (6,))


def impedance_from_msg(
    msg: ImpedanceMsg, default_frame: str = "tool"
) -> tuple[CartesianImpedance, float, SafetyLimits, NDArray[np.float64], JointImpedance | None]:
    """(impedance, transition_time [s], limits, max_control_force (6,) core order, null-space impedance or
    None when nullspace_stiffness is 0 = keep the configured one) from the message; an empty frame_id is
    ``default_frame`` (the controller's ``stiffness_frame``)."""
    frame = msg.header.frame_id or default_frame
    if frame not in FRAMES:
        raise ValueError(
            f"impedance.header.frame_id: must be '', 'tool' or 'world', got {msg.header.frame_id!r}"
        )
    k = finite_array("impedance.stiffness", list(msg.stiffness), (6,))
    full_k = _matrix("impedance.stiffness_matrix", list(msg.stiffness_matrix))
    full_d = _matrix("impedance.damping_matrix", list(msg.damping_matrix))
    z = CartesianImpedance(
        xyzabc_to_core(k),
        xyzabc_to_core(finite_array("impedance.damping_ratio", list(msg.damping_ratio), (6,))),
        stiffness_matrix=full_k,
        damping_matrix=full_d,
        frame=frame,
    )
    limits = SafetyLimits(
        xyzabc_to_core(finite_array("impedance.max_path_deviation", list(msg.max_path_deviation), (6,))),
        msg.max_cartesian_velocity,
        msg.max_cartesian_angular_velocity,
    )
    force = xyzabc_to_core(finite_array("impedance.max_control_force", list(msg.max_control_force), (6,)))
    if np.any(force < 0.0):
        raise ValueError("impedance.max_control_force: values must be >= 0 (0 = no limit)")
    ns_k = non_negative("impedance.nullspace_stiffness", msg.nullspace_stiffness)
    nullspace = None
    if ns_k > 0.0:
        nullspace = JointImpedance(
            ns_k,
            in_range("impedance.nullspace_damping_ratio", msg.nullspace_damping_ratio, *DAMPING_RATIO_RANGE),
        )
    else:
        finite_scalar("impedance.nullspace_damping_ratio", msg.nullspace_damping_ratio)
    return z, non_negative("impedance.transition_time", msg.transition_time), limits, force, nullspace


def _matrix(name: str, values: list[float]) -> NDArray[np.float64] | None:
    if not values:
        return None
    if len(values) != 36:
        raise ValueError(
            f"{name}: expected 36 values (6x6 row-major, X Y Z A B C) or none, got {len(values)}"
        )
    M = finite_array(name, values, (36,)).reshape(6, 6)
    perm = xyzabc_to_core(np.arange(6)).astype(int)
    return M[np.ix_(perm, perm)]


def impedance_to_msg(z: CartesianImpedance) -> ImpedanceMsg:
    """The message of an impedance (diagonal or full), frame in header.frame_id."""
    msg = ImpedanceMsg()
    msg.header.frame_id = z.frame
    msg.stiffness = [float(v) for v in core_to_xyzabc(z.stiffness)]
    msg.damping_ratio = [float(v) for v in core_to_xyzabc(z.damping_ratio)]
    perm = xyzabc_to_core(np.arange(6)).astype(int)
    if z.stiffness_matrix is not None:
        msg.stiffness_matrix = [float(v) for v in z.stiffness_matrix[np.ix_(perm, perm)].ravel()]
    if z.damping_matrix is not None:
        msg.damping_matrix = [float(v) for v in z.damping_matrix[np.ix_(perm, perm)].ravel()]
    return msg


def _start(name: str, stamp: Time, t_now: float, tolerance: float) -> float:
    t = stamp_to_seconds(stamp)
    if t == 0.0:
        return t_now
    finite_scalar(name, t)
    if t < t_now - tolerance:
        raise ValueError(f"{name}: stale, {t_now - t:.3f} s in the past (tolerance {tolerance} s)")
    return max(t, t_now)


def break_condition_from_msg(name: str, msg: BreakConditionMsg) -> BreakCondition:
    """A validated BreakCondition from its message; ValueError naming the field under ``name``."""
    kind = _BREAK_TYPES.get(msg.type)
    if kind is None:
        raise ValueError(f"{name}.type: must be FORCE (0), TORQUE (1) or JOINT_TORQUE (2), got {msg.type}")
    threshold = finite_scalar(f"{name}.threshold", msg.threshold)
    if threshold <= 0.0:
        raise ValueError(f"{name}.threshold: must be > 0, got {threshold!r}")
    min_duration = non_negative(f"{name}.min_duration", msg.min_duration)
    if msg.frame not in BREAK_FRAMES:
        raise ValueError(f"{name}.frame: must be 'world' or 'tool', got {msg.frame!r}")
    axis = vector3(f"{name}.axis", msg.axis)
    if kind == "joint_torque":
        if msg.use_axis or np.any(axis != 0.0):
            raise ValueError(f"{name}.axis: a JOINT_TORQUE condition has no axis (use_axis false, axis zero)")
        return BreakCondition(kind, threshold, None, msg.frame, min_duration, int(msg.joint))
    if not msg.use_axis:
        if np.any(axis != 0.0):
            raise ValueError(f"{name}.axis: set use_axis for a condition along the axis, or leave it zero "
                             "for the magnitude")
        return BreakCondition(kind, threshold, None, msg.frame, min_duration)
    if float(np.linalg.norm(axis)) < 1e-9:
        raise ValueError(f"{name}.axis: zero length, a direction is needed with use_axis")
    return BreakCondition(kind, threshold, axis, msg.frame, min_duration)


def break_conditions_from_msg(name: str, msgs: list[BreakConditionMsg]) -> tuple[BreakCondition, ...]:
    """The validated conditions of a message's ``break_conditions`` (at most MAX_BREAK_CONDITIONS)."""
    if len(msgs) > MAX_BREAK_CONDITIONS:
        raise ValueError(f"{name}: at most {MAX_BREAK_CONDITIONS} conditions, got {len(msgs)}")
    return tuple(break_condition_from_msg(f"{name}[{i}]", m) for i, m in enumerate(msgs))


def break_condition_to_msg(c: BreakCondition) -> BreakConditionMsg:
    """The message of a condition."""
    kind = {v: k for k, v in _BREAK_TYPES.items()}[c.type]
    msg = BreakConditionMsg(type=kind, frame=c.frame, threshold=float(c.threshold),
                            min_duration=float(c.min_duration), joint=int(c.joint))
    if c.axis is not None:
        msg.use_axis = True
        msg.axis.x, msg.axis.y, msg.axis.z = (float(v) for v in c.axis)
    return msg


def motion_event_msg(event: MotionEvent) -> MotionEventMsg:
    """The message of a controller's motion event."""
    msg = _event_msg(event.kind, event.id, _EVENTS[event.event], event.t, event.wrench, event.reason)
    msg.condition = int(event.condition)
    msg.value = float(event.value)
    return msg


def rejected_event_msg(
    kind: str, id: int, t: float, reason: str, wrench: NDArray[np.float64] | None
) -> MotionEventMsg:
    """REJECTED of a motion message of ``kind`` (SUBMOVEMENT or OSCILLATION) with ``id`` at ``t`` [s]."""
    return _event_msg(kind, id, MotionEventMsg.REJECTED, t, wrench, reason)


def _event_msg(
    kind: str, id: int, event: int, t: float, wrench: NDArray[np.float64] | None, reason: str
) -> MotionEventMsg:
    """A MotionEvent; a wrench not known yet (None or not finite) as zeros."""
    msg = MotionEventMsg(kind=_KINDS[kind], id=int(id), event=event, condition=-1, reason=reason)
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = "world"
    if wrench is not None:
        msg.wrench = wrench_to_msg(np.where(np.isfinite(wrench), wrench, 0.0))
    return msg


def add_submovement_msg(
    ctrl: EdaController, msg: SubmovementMsg, t_now: float, tolerance: float
) -> Submovement:
    """Validate a Submovement message and queue it on the controller; returns the world-frame submovement."""
    start = _start("submovement.start_time", msg.start_time, t_now, tolerance)
    basis = msg.basis or "min_jerk"
    breaks = break_conditions_from_msg("submovement.break_conditions", list(msg.break_conditions))
    if msg.mode == SubmovementMsg.ABSOLUTE:
        p, R = pose_from_msg("submovement.target", msg.target)
        if msg.duration <= 0.0 or not math.isfinite(msg.duration):
            raise ValueError(f"submovement.duration: must be > 0, got {msg.duration!r}")
        return ctrl.add_target(start, msg.duration, p, R, basis, msg.id, t_now, breaks)
    if msg.mode != SubmovementMsg.RELATIVE:
        raise ValueError(f"submovement.mode: must be RELATIVE (0) or ABSOLUTE (1), got {msg.mode}")
    sm = Submovement(
        start,
        msg.duration,
        vector3("submovement.displacement", msg.displacement),
        vector3("submovement.rotation", msg.rotation),
        basis,
        msg.frame,
        msg.id,
        break_conditions=breaks,
    )
    return ctrl.add_submovement(sm, t_now)


def add_oscillation_msg(
    ctrl: EdaController, msg: OscillationMsg, t_now: float, tolerance: float
) -> Oscillation:
    """Validate an Oscillation message (force-type amplitudes through the stiffness) and overlay it."""
    start = _start("oscillation.start_time", msg.start_time, t_now, tolerance)
    breaks = break_conditions_from_msg("oscillation.break_conditions", list(msg.break_conditions))
    amp = xyzabc_to_core(finite_array("oscillation.amplitude", list(msg.amplitude), (6,)))
    if msg.amplitude_type == OscillationMsg.FORCE:
        amp = ctrl.displacement_amplitude(amp)
    elif msg.amplitude_type != OscillationMsg.DISPLACEMENT:
        raise ValueError(
            f"oscillation.amplitude_type: must be DISPLACEMENT (0) or FORCE (1), got {msg.amplitude_type}"
        )
    pattern = msg.pattern or "sine"
    axes = (0, 1)
    ratio = 1.0
    if pattern in ("lissajous", "spiral"):
        a, b = (int(v) for v in msg.lissajous_axes)
        try:
            axes = (xyzabc_index_to_core(a), xyzabc_index_to_core(b))
        except ValueError as exc:
            raise ValueError(f"oscillation.lissajous_axes: {exc}") from None
        if a == b:
            raise ValueError(f"oscillation.lissajous_axes: two different DOF, got ({a}, {b})")
        if pattern == "lissajous":
            ratio = in_range("oscillation.lissajous_ratio", msg.lissajous_ratio, 1e-3, 100.0)
    in_range("oscillation.spiral_growth", msg.spiral_growth, 0.0, 100.0)
    osc = Oscillation(
        start,
        amp,
        msg.frequency,
        xyzabc_to_core(finite_array("oscillation.phase", list(msg.phase), (6,))),
        pattern,
        axes,
        ratio,
        msg.spiral_growth,
        msg.rise_time,
        msg.hold_time,
        msg.fall_time,
        msg.duration,
        msg.frame,
        msg.id,
        breaks,
    )
    return ctrl.add_oscillation(osc, t_now)


def controller_state_msg(
    out: ControllerOutput,
    t: float,
    ctrl: EdaController,
    watchdog_tripped: bool = False,
    rejected: int = 0,
    last_error: str = "",
    cmd_order: NDArray[np.int64] | None = None,
) -> ControllerState:
    """The ControllerState of one controller step at time ``t`` [s]."""
    msg = ControllerState()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = "world"
    msg.x = pose_to_msg(out.p, out.R)
    msg.x0 = pose_to_msg(out.p0, out.R0)
    msg.twist = twist_to_msg(out.twist)
    msg.wrench = wrench_to_msg(out.law.wrench)
    msg.impedance = impedance_to_msg(out.impedance)
    msg.stored_energy = float(out.law.energy)
    subs, oscs = ctrl.trajectory.active_ids(t) if ctrl.trajectory is not None else ([], [])
    msg.active_submovements = subs
    msg.active_oscillations = oscs
    msg.broken_submovements = list(ctrl.broken[SUBMOVEMENT])
    msg.broken_oscillations = list(ctrl.broken[OSCILLATION])
    msg.torque_limited = out.law.torque_limited
    msg.torque_rate_limited = out.law.torque_rate_limited
    msg.force_limited = out.law.force_limited
    msg.path_deviation_stop = out.path_deviation_stop
    msg.velocity_limited = out.velocity_limited
    msg.joint_limit_active = out.law.joint_limit_active
    msg.watchdog_tripped = watchdog_tripped
    msg.safety_stops = ctrl.safety_stops
    msg.safety_stop = ctrl.safety_stop
    msg.rejected_inputs = rejected
    msg.last_error = last_error
    tau = out.law.tau if cmd_order is None else out.law.tau[cmd_order]
    msg.joint_torque_command = [float(v) for v in tau]
    return msg


def command_messages(
    cmds: list[Command], t: float, limits: ControllerConfig = SEQUENCER_LIMITS
) -> list[tuple[str, object]]:
    """(topic, message) for each sequencer command, primitives stamped to start at ``t`` [s] (0 = on
    receipt, what primitive_sequencer publishes); an impedance carries ``limits``' safety limits."""
    stamp = seconds_to_stamp(t)
    out: list[tuple[str, object]] = []
    for cmd in cmds:
        if isinstance(cmd, SetImpedance):
            m = impedance_to_msg(cmd.impedance)
            m.transition_time = cmd.transition
            m.max_path_deviation = list(limits.max_path_deviation)
            m.max_cartesian_velocity = limits.max_cartesian_velocity
            m.max_cartesian_angular_velocity = limits.max_cartesian_angular_velocity
            m.max_control_force = list(limits.max_control_force)
            out.append(("/eda/impedance", m))
        elif isinstance(cmd, SendSubmovement):
            s = SubmovementMsg(id=cmd.id, duration=cmd.duration, frame=cmd.frame, start_time=stamp,
                               break_conditions=[break_condition_to_msg(c) for c in cmd.break_conditions])
            if cmd.target is not None:
                s.mode = SubmovementMsg.ABSOLUTE
                s.target = pose_to_msg(*cmd.target)
            else:
                s.mode = SubmovementMsg.RELATIVE
                s.displacement.x, s.displacement.y, s.displacement.z = (float(v) for v in cmd.displacement)
                s.rotation.x, s.rotation.y, s.rotation.z = (float(v) for v in cmd.rotation)
            out.append(("/eda/submovement", s))
        elif isinstance(cmd, SendOscillation):
            o = OscillationMsg(
                id=cmd.id,
                frequency=cmd.frequency,
                rise_time=cmd.rise_time,
                frame="tool",
                start_time=stamp,
                amplitude_type=OscillationMsg.FORCE,
            )
            o.amplitude = [float(v) for v in core_to_xyzabc(cmd.amplitude)]
            out.append(("/eda/oscillation", o))
        elif isinstance(cmd, Cancel):
            out.append(("/eda/cancel", CancelMsg(ids=list(cmd.ids))))
        elif isinstance(cmd, HoldPose):
            hold = PoseStamped(pose=pose_to_msg(cmd.p, cmd.R))
            hold.header.frame_id = "world"
            out.append(("/eda/virtual_trajectory", hold))
    return out


def sequencer_state_msg(seq: SequenceMachine, t: float, force: float) -> SequencerState:
    """The SequencerState of ``seq`` at time ``t`` [s]; ``force`` = |F| [N] it judged on."""
    previous = seq.timeline[-2][1] if len(seq.timeline) > 1 else ""
    msg = SequencerState(
        state=seq.state.value,
        previous_state=previous,
        time_in_state=t - seq.timeline[-1][0] if seq.timeline else 0.0,
        depth=seq.depth,
        force=force,
    )
    msg.header.stamp = seconds_to_stamp(t)
    return msg
