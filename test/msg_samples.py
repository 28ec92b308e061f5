"""Deterministic, non-default sample messages shared by the round-trip test and its publisher process."""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Twist, Vector3, Wrench
from std_msgs.msg import Header

from eda_ros_msgs.msg import (
    BreakCondition,
    CartesianImpedance,
    ControllerState,
    MotionEvent,
    Oscillation,
    Submovement,
)


def _header(frame: str) -> Header:
    return Header(stamp=Time(sec=1_700_000_123, nanosec=456_789), frame_id=frame)


def cartesian_impedance() -> CartesianImpedance:
    msg = CartesianImpedance()
    msg.header = _header("tool")
    msg.stiffness = [1500.0, 1600.0, 1700.0, 150.0, 160.0, 170.0]
    msg.damping_ratio = [0.7, 0.71, 0.72, 0.73, 0.74, 0.75]
    msg.stiffness_matrix = [float(i) * 1.5 for i in range(36)]
    msg.damping_matrix = [float(36 - i) / 4.0 for i in range(36)]
    msg.nullspace_stiffness = 12.5
    msg.nullspace_damping_ratio = 0.55
    msg.max_control_force = [20.0, 21.0, 22.0, 2.0, 2.1, 2.2]
    msg.max_path_deviation = [0.05, 0.06, 0.07, 0.3, 0.31, 0.32]
    msg.max_cartesian_velocity = 0.25
    msg.max_cartesian_angular_velocity = 1.25
    msg.transition_time = 0.4
    return msg


def submovement() -> Submovement:
    msg = Submovement()
    msg.id = 4_000_000_001
    msg.start_time = Time(sec=42, nanosec=999_999_999)
    msg.duration = 1.75
    msg.basis = Submovement.BUMP
    msg.frame = Submovement.FRAME_TOOL
    msg.mode = Submovement.ABSOLUTE
    msg.displacement = Vector3(x=0.01, y=-0.02, z=-0.03)
    msg.rotation = Vector3(x=0.1, y=-0.2, z=0.3)
    msg.target = Pose(
        position=Point(x=0.5, y=-0.1, z=0.3),
        orientation=Quaternion(x=1.0, y=0.0, z=0.0, w=0.0),
    )
    msg.break_conditions = [
        BreakCondition(type=BreakCondition.FORCE, frame=BreakCondition.FRAME_TOOL, use_axis=True,
                       axis=Vector3(x=0.0, y=0.0, z=1.0), threshold=10.5, min_duration=0.002),
        BreakCondition(type=BreakCondition.JOINT_TORQUE, threshold=4.25, joint=6),
    ]
    return msg


def oscillation() -> Oscillation:
    msg = Oscillation()
    msg.id = 7
    msg.start_time = Time(sec=3, nanosec=5)
    msg.amplitude = [0.001, 0.002, 0.0, 0.0, 0.0, 0.05]
    msg.amplitude_type = Oscillation.FORCE
    msg.frequency = 2.5
    msg.phase = [0.0, 1.5707963267948966, 0.0, 0.0, 0.0, 3.0]
    msg.pattern = Oscillation.LISSAJOUS
    msg.lissajous_axes = [0, 1]
    msg.lissajous_ratio = 1.5
    msg.spiral_growth = 0.1
    msg.rise_time = 0.2
    msg.hold_time = 3.0
    msg.fall_time = 0.3
    msg.duration = 3.5
    msg.frame = Oscillation.FRAME_TOOL
    msg.break_conditions = [BreakCondition(type=BreakCondition.TORQUE, threshold=1.5)]
    return msg


def controller_state() -> ControllerState:
    msg = ControllerState()
    msg.header = _header("world")
    msg.x = Pose(position=Point(x=0.4, y=0.1, z=0.2), orientation=Quaternion(x=0.0, y=1.0, z=0.0, w=0.0))
    msg.x0 = Pose(position=Point(x=0.41, y=0.11, z=0.19), orientation=Quaternion(x=0.0, y=0.0, z=1.0, w=0.0))
    msg.twist = Twist(linear=Vector3(x=0.01, y=0.02, z=0.03), angular=Vector3(x=-0.1, y=-0.2, z=-0.3))
    msg.wrench = Wrench(force=Vector3(x=1.0, y=-2.0, z=-15.0), torque=Vector3(x=0.1, y=0.2, z=-0.3))
    msg.impedance = cartesian_impedance()
    msg.stored_energy = 0.125
    msg.active_submovements = [1, 2, 4_294_967_295]
    msg.active_oscillations = [7]
    msg.broken_submovements = [3, 4_294_967_294]
    msg.broken_oscillations = [9]
    msg.torque_limited = True
    msg.torque_rate_limited = False
    msg.force_limited = True
    msg.path_deviation_stop = False
    msg.velocity_limited = True
    msg.joint_limit_active = False
    msg.watchdog_tripped = True
    msg.rejected_inputs = 18_446_744_073_709_551_615
    msg.last_error = "stiffness[2]=-1 must be >= 0 — ünïcode ok"
    msg.joint_torque_command = [1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0]
    return msg


def motion_event() -> MotionEvent:
    msg = MotionEvent()
    msg.header = _header("world")
    msg.kind = MotionEvent.SUBMOVEMENT
    msg.id = 4_000_000_001
    msg.event = MotionEvent.BROKEN
    msg.condition = 1
    msg.value = 10.0625
    msg.wrench = Wrench(force=Vector3(x=0.5, y=-0.25, z=10.0), torque=Vector3(x=0.01, y=0.02, z=-0.03))
    msg.reason = "|F| >= 10 N"
    return msg


# topic name -> (message type, factory)
SAMPLES: dict[str, tuple[type, Any]] = {
    "/test/cartesian_impedance": (CartesianImpedance, cartesian_impedance),
    "/test/submovement": (Submovement, submovement),
    "/test/oscillation": (Oscillation, oscillation),
    "/test/controller_state": (ControllerState, controller_state),
    "/test/motion_event": (MotionEvent, motion_event),
}


def message_fields(msg: Any, prefix: str = "") -> dict[str, Any]:
    """Flatten a message into {dotted.field: python value} (arrays as lists)."""
    out: dict[str, Any] = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        key = f"{prefix}{name}"
        if hasattr(value, "get_fields_and_field_types"):
            out.update(message_fields(value, key + "."))
        elif hasattr(value, "tolist"):
            out[key] = value.tolist()
        elif isinstance(value, (list, tuple)) or type(value).__name__ == "array":
            out[key] = list(value)
        else:
            out[key] = value
    return out
