"""``trial_visualizer`` node: the standard ROS visual topics of the running trial, for RViz and Foxglove.

Run: ``ros2 run eda_ros trial_visualizer [--ros-args -p rate_hz:=50.0 -p workpiece:=hexagon]``.
Publishes what :mod:`eda_ros.visual.ros_visuals` describes (``/robot_description``, ``/tf``,
``/tf_static``, ``/eda/visual/markers``) from a timer at ``rate_hz`` in its own process: it only reads
topics, so nothing of it runs in the 1 kHz loops of the controller or the simulator.

Subscribes ``/joint_states`` (links by FK of the shipped URDF), ``/eda/controller_state`` (x0, TCP,
impedance), ``/eda/external_wrench``, ``/sim/contact_wrench`` (true wrench, simulation only),
``/eda/sequencer/state``, and the latched ``/sim/hole_pose`` / ``/sim/workpiece`` of sim_bridge. On a real
robot (no sim_bridge) the hole is the taught ``hole_pose`` parameter [x, y, z (m), yaw (rad)].
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from eda_ros.core.robot_model import RobotModel, default_urdf_path
from eda_ros.nodes import convert
from eda_ros.nodes.ros_params import declare_schema, read_schema, refuse_undeclared_overrides
from eda_ros.nodes.spin import init, spin_until_stopped
from eda_ros.params import Config, param
from eda_ros.visual import ros_visuals
from eda_ros.visual.fixture import fixture
from eda_ros.visual.scene import SceneSample, link_poses
from eda_ros_msgs.msg import ControllerState, SequencerState

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LOG_THROTTLE = 2.0  # [s]

@dataclass(frozen=True)
class VisualizerConfig(Config):
    """The trial_visualizer's parameters, validated on construction."""

    COMPONENT = "trial_visualizer"

    rate_hz: float = param(ros_visuals.VISUAL_RATE, "rate of /tf and the markers", "Hz", 1.0, 100.0)
    workpiece: str = param("square", "workpiece until sim_bridge's /sim/workpiece says otherwise")
    hole_pose: tuple[float, ...] = param(
        [],
        "taught hole entry [x, y, z (m), yaw (rad)] in the world; empty = the simulator's nominal hole; "
        "/sim/hole_pose replaces it",
    )

    def check(self) -> None:
        """The hole pose is empty or x, y, z, yaw."""
        if self.hole_pose and len(self.hole_pose) != 4:
            raise ValueError(f"hole_pose: expected [x, y, z, yaw] or [], got {list(self.hole_pose)}")


SCHEMA = VisualizerConfig.schema()


class TrialVisualizerNode(Node):
    """Latest inputs in, visual topics out on a timer."""

    def __init__(self) -> None:
        super().__init__("trial_visualizer")
        declare_schema(self, SCHEMA)
        refuse_undeclared_overrides(self)
        cfg = VisualizerConfig.from_values(read_schema(self, SCHEMA))
        hole = cfg.hole_pose
        self.robot = RobotModel.from_urdf()
        self._data = self.robot.model.createData()
        self._index = {name: i for i, name in enumerate(self.robot.joint_names)}
        self._workpiece = cfg.workpiece
        self._hole = (np.array(hole[:3]), float(hole[3])) if hole else None
        fixture(self._workpiece)  # an unknown workpiece fails at start
        self._q: np.ndarray | None = None
        self._state: ControllerState | None = None
        self._wrench = np.zeros(6)
        self._true: np.ndarray | None = None
        self._seq = ""
        self._pub_tf = self.create_publisher(TFMessage, "/tf", 10)
        self._pub_static = self.create_publisher(TFMessage, "/tf_static", LATCHED)
        self._pub_markers = self.create_publisher(MarkerArray, ros_visuals.MARKERS_TOPIC, 10)
        self._pub_fixture = self.create_publisher(MarkerArray, ros_visuals.FIXTURE_TOPIC, LATCHED)
        desc = self.create_publisher(String, "/robot_description", LATCHED)
        desc.publish(String(data=ros_visuals.robot_description(default_urdf_path())))
        self.create_subscription(JointState, "/joint_states", self._on_joints, qos_profile_sensor_data)
        self.create_subscription(ControllerState, "eda/controller_state", self._on_state, 10)
        self.create_subscription(WrenchStamped, "eda/external_wrench", self._on_wrench, 10)
        self.create_subscription(WrenchStamped, "/sim/contact_wrench", self._on_true, 10)
        self.create_subscription(SequencerState, "eda/sequencer/state", self._on_seq, 10)
        self.create_subscription(PoseStamped, "/sim/hole_pose", self._on_hole, LATCHED)
        self.create_subscription(String, "/sim/workpiece", self._on_workpiece, LATCHED)
        self._publish_fixture()
        self.create_timer(1.0 / cfg.rate_hz, self._tick)

    # ----- inputs (validated; a bad message is dropped with a throttled warning, the last good one kept)
    def _bad(self, topic: str, exc: Exception) -> None:
        self.get_logger().warning(f"{topic}: {exc}; ignored", throttle_duration_sec=LOG_THROTTLE)

    def _on_joints(self, msg: JointState) -> None:
        try:
            missing = [n for n in self._index if n not in msg.name]
            if missing:
                raise ValueError(f"name: joints {missing} missing")
            q = np.array([msg.position[list(msg.name).index(n)] for n in self.robot.joint_names])
            self._q = self.robot.check_q("position", q)
        except (ValueError, IndexError) as exc:
            self._bad("/joint_states", exc)

    def _on_state(self, msg: ControllerState) -> None:
        try:
            convert.pose_from_msg("x0", msg.x0)
            convert.pose_from_msg("x", msg.x)
            convert.impedance_from_msg(msg.impedance)
            self._state = msg
        except ValueError as exc:
            self._bad("/eda/controller_state", exc)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        try:
            self._wrench = convert.wrench_from_msg("wrench", msg.wrench)
        except ValueError as exc:
            self._bad("/eda/external_wrench", exc)

    def _on_true(self, msg: WrenchStamped) -> None:
        try:
            self._true = convert.wrench_from_msg("wrench", msg.wrench)
        except ValueError as exc:
            self._bad("/sim/contact_wrench", exc)

    def _on_seq(self, msg: SequencerState) -> None:
        self._seq = msg.state

    def _on_hole(self, msg: PoseStamped) -> None:
        try:
            p, R = convert.pose_from_msg("pose", msg.pose)
        except ValueError as exc:
            self._bad("/sim/hole_pose", exc)
            return
        self._hole = (p, float(np.arctan2(R[1, 0], R[0, 0])))
        self._publish_fixture()

    def _on_workpiece(self, msg: String) -> None:
        try:
            fixture(msg.data)
        except ValueError as exc:
            self._bad("/sim/workpiece", exc)
            return
        self._workpiece = msg.data
        self._publish_fixture()

    # ----- outputs
    def _publish_fixture(self) -> None:
        """/tf_static world -> hole and the (latched) workpiece and peg markers."""
        fx = fixture(self._workpiece, *(self._hole or (None, 0.0)))
        stamp = self.get_clock().now().to_msg()
        self._pub_static.publish(TFMessage(transforms=[
            ros_visuals.transform(ros_visuals.WORLD, "hole", fx.hole_p, fx.hole_R, stamp)]))
        self._pub_fixture.publish(ros_visuals.marker_array(
            ros_visuals.workpiece_markers(fx.workpiece, fx.hole_p, fx.hole_R, fx.table, stamp)))

    def sample(self) -> SceneSample | None:
        """The latest inputs as one sample (None until joint and controller states have arrived)."""
        if self._q is None or self._state is None:
            return None
        cs = self._state
        p, R = convert.pose_from_msg("x", cs.x)
        p0, R0 = convert.pose_from_msg("x0", cs.x0)
        impedance = convert.impedance_from_msg(cs.impedance)[0]
        return SceneSample(convert.stamp_to_seconds(cs.header.stamp), self._q, p, R, p0, R0, impedance,
                           self._wrench, self._true, self._seq)

    def _tick(self) -> None:
        if self._q is None:
            return
        stamp = self.get_clock().now().to_msg()
        s = self.sample()
        poses = link_poses(self.robot.model, self._data, self._q)
        self._pub_tf.publish(ros_visuals.tf_message(poses, stamp, None if s is None else (s.p0, s.R0)))
        if s is not None:
            self._pub_markers.publish(ros_visuals.marker_array(ros_visuals.sample_markers(s, stamp)))


def main(argv: list[str] | None = None) -> int:
    """Run until SIGINT/SIGTERM; 1 on a bad parameter."""
    stop = init(argv if argv is not None else sys.argv)
    try:
        node = TrialVisualizerNode()
    except ValueError as exc:
        print(f"trial_visualizer: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 1
    node.get_logger().info("ready")
    print("READY", flush=True)
    spin_until_stopped([node], stop)
    return 0


if __name__ == "__main__":
    sys.exit(main())
