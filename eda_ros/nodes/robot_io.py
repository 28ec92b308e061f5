"""The controller's side of a robot stack's interfaces, as its :class:`RobotProfile` names them.

- :class:`CommandSender`: the torque command as ``std_msgs/Float64MultiArray`` (serialized, see
  :mod:`eda_ros.nodes.wire`) or, where ``lbr_fri_idl`` is importable, as ``lbr_fri_idl/LBRTorqueCommand``
  with ``joint_position`` = the measured position (the stack zeroes a torque whose position is unset);
- :class:`ExternalWrench`: the external wrench (6,) [N, Nm] at the TCP, world axes (LOCAL_WORLD_ALIGNED),
  exerted by the environment on the robot, from the profile's source: our estimate (``/eda/external_wrench``),
  the robot's external joint torques (JointState effort, mapped by ``J^T F = tau_ext``), or the robot's
  wrench estimate (WrenchStamped in a flange frame, moved to the TCP). Unless it is our estimate, the
  wrench is republished as ``/eda/external_wrench`` for ``primitive_sequencer``.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from eda_ros.core.robot_model import RobotModel
from eda_ros.core.wrench_estimator import EstimatorConfig, ExternalWrenchEstimator
from eda_ros.nodes import convert, wire
from eda_ros.robot_profile import RobotProfile, state_index

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ESTIMATE_TOPIC = "eda/external_wrench"  # what primitive_sequencer reads (in the node's namespace)
FLUSH_TIMEOUT = 0.2  # [s] longest wait for the last command (the hold torque) to be acknowledged


def message_type(name: str, field: str) -> Any:
    """The message class of ``pkg/Type``; ValueError naming ``field`` if its package is not built here."""
    pkg, _, cls = name.partition("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), cls)
    except (ImportError, AttributeError):
        raise ValueError(
            f"{field}: {name} is not importable: build the interface package {pkg} in your ROS workspace "
            "and source it (see docs/robot_lbr_fri_ros2_stack.md)"
        ) from None


class CommandSender:
    """Publishes torque commands in the profile's type on its command topic."""

    def __init__(self, node: Node, profile: RobotProfile) -> None:
        self.topic = profile.topic(profile.command_topic)
        self.n = len(profile.joint_names)
        self.lbr = profile.command_type == "lbr_fri_idl/LBRTorqueCommand"
        if self.lbr:
            self._type = message_type(profile.command_type, f"{profile.name}: command.type")
            self.pub = node.create_publisher(self._type, self.topic, COMMAND_QOS)
        else:
            self._encoder = wire.Float64ArrayEncoder(self.n, "joints")
            self.pub = node.create_publisher(Float64MultiArray, self.topic, COMMAND_QOS)

    def send(self, tau: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        """Torques (n,) [Nm] and the measured positions (n,) [rad], both in the command's joint order."""
        if self.lbr:
            msg = self._type()
            msg.joint_position = np.asarray(q, dtype=np.float64)
            msg.torque = np.asarray(tau, dtype=np.float64)
            self.pub.publish(msg)
        else:
            self.pub.publish(self._encoder.encode(tau))  # serialized

    def flush(self) -> None:
        """Wait (at most FLUSH_TIMEOUT) until the subscribers acknowledged what was sent."""
        self.pub.wait_for_all_acked(rclpy_duration(FLUSH_TIMEOUT))


def rclpy_duration(seconds: float) -> Any:
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))


class ExternalWrench:
    """The newest external wrench from the profile's source; :attr:`wrench` is None until one arrived."""

    def __init__(self, node: Node, profile: RobotProfile, robot: RobotModel) -> None:
        self.profile = profile
        self.robot = robot
        self.topic = profile.topic(profile.external_topic)
        self.wrench: NDArray[np.float64] | None = None
        self.q: NDArray[np.float64] | None = None  # the newest measured q [rad], URDF order (set by the node)
        self._index: list[int] | None = None
        self._data = robot.model.createData()
        if profile.external != "estimator":  # the robot's estimate stands in for ours
            self._pub = node.create_publisher(WrenchStamped, ESTIMATE_TOPIC, 10)
        if profile.external == "joint_torque":
            # the observer is not used on this path; its gain only bounds dt (K_O dt <= 1): 1/s allows 1 s
            self._map = ExternalWrenchEstimator(
                robot, EstimatorConfig(observer_gain=1.0, cutoff_hz=profile.external_cutoff_hz))
            self._last_stamp: float | None = None
            self.subscription = node.create_subscription(
                JointState, self.topic, self._on_torque, qos_profile_sensor_data)
        else:
            self.subscription = node.create_subscription(
                WrenchStamped, self.topic, self._on_wrench, qos_profile_sensor_data)
        if profile.external == "wrench":
            if not robot.model.existFrame(profile.external_model_frame):
                raise ValueError(f"{profile.name}: external.model_frame: {profile.external_model_frame!r} is "
                                 "not a frame of the robot model")
            self._frame_id = robot.model.getFrameId(profile.external_model_frame)

    def _on_torque(self, msg: JointState) -> None:
        names = list(msg.name)
        try:
            idx = state_index(names, self.profile.joint_names, self.profile.name)
            tau = np.asarray(msg.effort, dtype=np.float64)[idx]
        except (ValueError, IndexError):
            return  # the joint states name the problem; the check waits for a usable message
        if self.q is not None and np.all(np.isfinite(tau)):
            t = convert.stamp_to_seconds(msg.header.stamp)
            last, self._last_stamp = self._last_stamp, t
            # the first message (or one after a gap) is taken as it is: the low-pass starts there
            dt = t - last if last is not None and last < t < last + 1.0 else 1.0
            self.wrench = self._map.update_from_external_torque(self.q, tau, dt)
            self._relay(msg.header.stamp)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        """A wrench in world axes at the TCP (our estimate) or in the profile's flange frame (another frame
        is ignored: the check waits for a usable message)."""
        try:
            w = convert.wrench_from_msg("external.wrench", msg.wrench)
        except ValueError:
            return
        if self.profile.external == "estimator":
            self.wrench = w
        elif self.q is not None and msg.header.frame_id in ("", self.profile.external_frame):
            self.wrench = flange_to_tcp(self.robot, self._data, self.q, self._frame_id, w)
            self._relay(msg.header.stamp)

    def _relay(self, stamp: Any) -> None:
        """Republish the robot's estimate as ``/eda/external_wrench`` (what primitive_sequencer reads)."""
        assert self.wrench is not None
        out = WrenchStamped()
        out.header.stamp, out.header.frame_id = stamp, "world"
        out.wrench = convert.wrench_to_msg(self.wrench)
        self._pub.publish(out)


def flange_to_tcp(
    robot: RobotModel, data: pin.Data, q: NDArray[np.float64], frame_id: int, w: NDArray[np.float64]
) -> NDArray[np.float64]:
    """A wrench (6,) [N, Nm] in the axes of frame ``frame_id``, about its origin, as the same wrench about
    the TCP in world axes: F_w = R F, M_w = R M + (p_frame - p_tcp) x F_w."""
    pin.framesForwardKinematics(robot.model, data, q)
    oMf = data.oMf[frame_id]
    oMt = data.oMf[robot.tcp_id]
    f = oMf.rotation @ w[:3]
    m = oMf.rotation @ w[3:] + np.cross(oMf.translation - oMt.translation, f)
    return np.concatenate([f, m])


def tcp_to_flange(
    robot: RobotModel, data: pin.Data, q: NDArray[np.float64], frame_id: int, w: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The inverse of :func:`flange_to_tcp` (what a robot's flange wrench estimate reports)."""
    pin.framesForwardKinematics(robot.model, data, q)
    oMf = data.oMf[frame_id]
    oMt = data.oMf[robot.tcp_id]
    m_f = w[3:] - np.cross(oMf.translation - oMt.translation, w[:3])
    return np.concatenate([oMf.rotation.T @ w[:3], oMf.rotation.T @ m_f])


COMMANDING_ACTIVE = 4  # LBRState.session_state (FRI ESessionState)
SESSION_STATES = ("IDLE", "MONITORING_WAIT", "MONITORING_READY", "COMMANDING_WAIT", "COMMANDING_ACTIVE")


class FriState:
    """The newest ``lbr_fri_idl/LBRState`` of the profile's ``fri_state`` topic (FRI session and period)."""

    def __init__(self, node: Node, profile: RobotProfile) -> None:
        self.topic = profile.topic(profile.fri_state_topic)
        self.session_state: int | None = None
        self.sample_time = 0.0  # [s]
        msg_type = message_type("lbr_fri_idl/LBRState", f"{profile.name}: fri_state")
        self.subscription = node.create_subscription(msg_type, self.topic, self._on_state,
                                                     qos_profile_sensor_data)

    def _on_state(self, msg: Any) -> None:
        self.sample_time = float(msg.sample_time)
        self.session_state = int(msg.session_state)

    def error(self, period: float, tolerance: float) -> str | None:
        """None before the first state, "" if FRI commands at ``period`` [s] (+- ``tolerance``, relative),
        else why not."""
        state = self.session_state
        if state is None:
            return None
        if state != COMMANDING_ACTIVE:
            name = SESSION_STATES[state] if 0 <= state < len(SESSION_STATES) else "unknown"
            return (f"{self.topic}: session_state {state} ({name}), FRI must be COMMANDING_ACTIVE "
                    f"({COMMANDING_ACTIVE}): start the robot application's torque overlay first")
        if abs(self.sample_time / period - 1.0) > tolerance:
            return (f"{self.topic}: sample_time {self.sample_time * 1e3:.3f} ms, the robot profile expects "
                    f"{period * 1e3:.3f} ms")
        return ""
