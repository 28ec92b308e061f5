"""The trial_visualizer node over DDS: its /tf is Pinocchio's FK of the joint states it receives, its
stiffness ellipsoid is the stiffness it receives, its hole is sim_bridge's (or the taught parameter)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from eda_ros.core import so3
from eda_ros.core.impedance import CartesianImpedance
from eda_ros.core.robot_model import RobotModel
from eda_ros.nodes import convert
from eda_ros.visual.scene import FORCE_SCALE, TRANSLATIONAL_STIFFNESS_SCALE
from eda_ros_msgs.msg import ControllerState, SequencerState

pytestmark = pytest.mark.slow  # a real node over DDS

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
Q = np.array([0.2, 0.6, -0.3, -1.3, 0.4, 0.8, -0.5])
R0 = so3.exp3(np.array([0.3, -0.2, 0.5]))
K_TOOL = np.array([300.0, 900.0, 1600.0, 30.0, 60.0, 90.0])
WRENCH = np.array([4.0, -2.0, -12.0, 0.1, 0.2, 0.0])


class Probe:
    """Publishes joint, controller, wrench and sequencer states; collects what the visualizer sends."""

    def __init__(self) -> None:
        self.node = Node("visualizer_test_probe")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        n = self.node
        self.pub_js = n.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)
        self.pub_cs = n.create_publisher(ControllerState, "/eda/controller_state", 10)
        self.pub_w = n.create_publisher(WrenchStamped, "/eda/external_wrench", 10)
        self.pub_seq = n.create_publisher(SequencerState, "/eda/sequencer/state", 10)
        self.pub_hole = n.create_publisher(PoseStamped, "/sim/hole_pose", LATCHED)
        self.pub_wp = n.create_publisher(String, "/sim/workpiece", LATCHED)
        self.tf: list[TFMessage] = []
        self.static: list[TFMessage] = []
        self.markers: list[MarkerArray] = []
        self.fixture: list[MarkerArray] = []
        self.description: list[String] = []
        n.create_subscription(TFMessage, "/tf", self.tf.append, 10)
        n.create_subscription(TFMessage, "/tf_static", self.static.append, LATCHED)
        n.create_subscription(MarkerArray, "/eda/visual/markers", self.markers.append, 10)
        n.create_subscription(MarkerArray, "/eda/visual/fixture", self.fixture.append, LATCHED)
        n.create_subscription(String, "/robot_description", self.description.append, LATCHED)
        n.create_timer(0.01, self._tick)

    def _tick(self) -> None:
        js = JointState(name=[f"lbr_iiwa_joint_{i}" for i in range(1, 8)], position=Q.tolist())
        self.pub_js.publish(js)
        cs = ControllerState()
        cs.x = convert.pose_to_msg(np.array([0.55, 0.02, 0.2]), R0)
        cs.x0 = convert.pose_to_msg(np.array([0.56, 0.0, 0.18]), R0)
        cs.impedance = convert.impedance_to_msg(CartesianImpedance(K_TOOL, frame="tool"))
        self.pub_cs.publish(cs)
        w = WrenchStamped(wrench=convert.wrench_to_msg(WRENCH))
        self.pub_w.publish(w)
        self.pub_seq.publish(SequencerState(state="SEARCH"))

    def spin_until(self, cond: Any, timeout: float = 30.0) -> bool:
        return spin_until(self.executor, cond, timeout)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def probe(ros_process: Any) -> Iterator[tuple[Probe, Any]]:
    vis = ros_process(["-m", "eda_ros.nodes.trial_visualizer", "--ros-args", "-p", "rate_hz:=50.0",
                       "-p", "hole_pose:=[0.6, 0.01, 0.15, 0.1]"], name="trial_visualizer")
    vis.wait_for_output("READY", timeout=60)
    rclpy.init()
    p = Probe()
    try:
        yield p, vis
        assert vis.running(), "the visualizer died:\n" + vis.output()
    finally:
        p.close()
        rclpy.try_shutdown()


def test_tf_is_pinocchio_fk_and_ellipsoid_is_the_stiffness(probe: tuple[Probe, Any]) -> None:
    p, _ = probe
    assert p.spin_until(lambda: len(p.tf) > 5 and len(p.markers) > 5 and p.description)
    model = RobotModel.from_urdf().model
    data = model.createData()
    pin.framesForwardKinematics(model, data, Q)
    tf = {t.child_frame_id: t for t in p.tf[-1].transforms}
    assert {f"lbr_iiwa_link_{i}" for i in range(8)} | {"peg", "peg_tip", "x0"} <= set(tf)
    for name in ("lbr_iiwa_link_3", "lbr_iiwa_link_7", "peg_tip"):
        t = tf[name].transform
        oMf = data.oMf[model.getFrameId(name)]
        np.testing.assert_allclose([t.translation.x, t.translation.y, t.translation.z], oMf.translation,
                                   atol=1e-9)
        q = np.array([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])
        np.testing.assert_allclose(so3.quat_to_matrix(q), oMf.rotation, atol=1e-9)
        assert tf[name].header.frame_id == "world"
    # the translational ellipsoid: principal axes = tool axes of x0, diameters 2 x k x scale
    markers = {(m.ns, m.id): m for m in p.markers[-1].markers}
    ell = markers[("stiffness", 0)]
    o = ell.pose.orientation
    axes = so3.quat_to_matrix(np.array([o.x, o.y, o.z, o.w]))
    diam = np.array([ell.scale.x, ell.scale.y, ell.scale.z])
    K_world = R0 @ np.diag(K_TOOL[:3]) @ R0.T
    for i in range(3):
        k = diam[i] / (2.0 * TRANSLATIONAL_STIFFNESS_SCALE)
        np.testing.assert_allclose(K_world @ axes[:, i], k * axes[:, i], atol=1e-6 * k)
    np.testing.assert_allclose(sorted(diam / (2.0 * TRANSLATIONAL_STIFFNESS_SCALE)), K_TOOL[:3], rtol=1e-9)
    np.testing.assert_allclose([ell.pose.position.x, ell.pose.position.y, ell.pose.position.z],
                               [0.56, 0.0, 0.18], atol=1e-9)
    arrow = markers[("wrench", 0)]
    a, b = arrow.points
    np.testing.assert_allclose([b.x - a.x, b.y - a.y, b.z - a.z], FORCE_SCALE * WRENCH[:3], atol=1e-9)
    assert markers[("state", 0)].text == "SEARCH"
    assert "file://" in p.description[0].data and "lbr_iiwa_link_7" in p.description[0].data


def test_hole_from_parameter_then_from_sim_bridge(probe: tuple[Probe, Any]) -> None:
    p, _ = probe
    assert p.spin_until(lambda: p.static and p.fixture)
    hole = p.static[-1].transforms[0]
    assert (hole.header.frame_id, hole.child_frame_id) == ("world", "hole")
    t = hole.transform.translation
    np.testing.assert_allclose([t.x, t.y, t.z], [0.6, 0.01, 0.15], atol=1e-12)  # the taught parameter
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose = convert.pose_to_msg(np.array([0.582, -0.003, 0.15]), so3.exp3(np.array([0.0, 0.0, 0.05])))
    p.pub_hole.publish(msg)
    p.pub_wp.publish(String(data="hexagon"))

    def moved() -> bool:
        tr = p.static[-1].transforms[0].transform
        return abs(tr.translation.x - 0.582) < 1e-9 and len(p.fixture[-1].markers) > 15

    assert p.spin_until(moved)
    rz = p.static[-1].transforms[0].transform.rotation
    assert 2.0 * np.arctan2(rz.z, rz.w) == pytest.approx(0.05, abs=1e-9)
    peg = [m for m in p.fixture[-1].markers if m.ns == "peg"][0]
    assert peg.header.frame_id == "peg" and len(peg.points) == 3 * (2 * 4 + 2 * 6)  # hexagonal prism


def test_hole_of_the_running_sim_bridge(ros_process: Any, probe: tuple[Probe, Any]) -> None:
    p, _ = probe
    sim = ros_process(["-m", "sim_bridge.node", "--ros-args", "-p", "mode:=lockstep",
                       "-p", "workpiece:=hexagon",
                       "-p", "hole_dx:=0.003", "-p", "hole_dy:=-0.002", "-p", "hole_yaw:=0.1"],
                      name="sim_bridge")
    sim.wait_for_output("ready", timeout=120)
    holes: list[PoseStamped] = []
    p.node.create_subscription(PoseStamped, "/sim/hole_pose", holes.append, LATCHED)

    def from_sim() -> bool:
        tr = p.static[-1].transforms[0].transform if p.static else None
        return bool(holes) and tr is not None and abs(tr.translation.y + 0.002) < 1e-9

    assert p.spin_until(from_sim, 60.0)
    h = holes[-1].pose
    np.testing.assert_allclose([h.position.x, h.position.y, h.position.z], [0.583, -0.002, 0.15], atol=1e-9)
    rz = p.static[-1].transforms[0].transform.rotation
    assert 2.0 * np.arctan2(rz.z, rz.w) == pytest.approx(0.1, abs=1e-9)
    assert p.spin_until(lambda: len(p.fixture[-1].markers) == 3 * 6 + 1 + 1 + 1)  # hexagon boxes, table, peg


def test_trial_recorder_records_the_visual_topics_into_every_bag(
        ros_process: Any, probe: tuple[Probe, Any],
        tmp_path: Any) -> None:
    from eda_ros.recording import read_bag
    from eda_ros_msgs.msg import TrialResult

    p, _ = probe
    rec = ros_process(["-m", "eda_ros.nodes.trial_recorder", "--ros-args", "-p", f"output_dir:={tmp_path}",
                       "-p", "trial_id:=vis"], name="trial_recorder")
    rec.wait_for_output("READY", timeout=60)
    rec.wait_for_output("SUBSCRIBED /robot_description", timeout=30)
    rec.wait_for_output("SUBSCRIBED /tf ", timeout=30)
    pub_result = p.node.create_publisher(TrialResult, "/eda/trial_result", QoSProfile(depth=50))
    assert p.spin_until(lambda: pub_result.get_subscription_count() > 0)
    for _ in range(2):  # two trials: the second bag gets the latched topics again
        p.spin_until(lambda: False, 2.0)
        pub_result.publish(TrialResult(trial_id="t", shape="square"))
        p.spin_until(lambda: False, 0.3)
    rec.wait_for_output(r"CLOSED \S+vis_1 ", timeout=30)
    for name in ("vis", "vis_1"):
        bag = read_bag(tmp_path / name)
        for topic in ("/robot_description", "/tf_static", "/eda/visual/fixture"):
            assert bag.counts.get(topic) == 1, (name, topic, bag.counts)
        # the visualizer's 50 Hz for about 2 s of trial, not the probe's 100 Hz joint states (whose rate
        # falls on a loaded host): the rate over the bag's own receive times
        times = [t for t, _ in bag.raw["/tf"]]
        rate = (len(times) - 1) / max(1e-9 * (times[-1] - times[0]), 1e-9)
        assert bag.counts["/tf"] >= 40 and rate <= 60.0, (rate, bag.counts)
        assert bag.counts["/eda/visual/markers"] >= 40


def test_rviz_and_foxglove_configs_name_the_published_topics() -> None:
    import json
    from pathlib import Path

    import yaml

    from eda_ros.nodes.trial_recorder import TRIAL_TOPICS
    from eda_ros.visual import ros_visuals

    config = Path(__file__).resolve().parent.parent / "config"
    rviz = yaml.safe_load((config / "eda_ros.rviz").read_text())
    displays = {d["Class"]: d for d in rviz["Visualization Manager"]["Displays"]}
    assert rviz["Visualization Manager"]["Global Options"]["Fixed Frame"] == ros_visuals.WORLD
    robot = displays["rviz_default_plugins/RobotModel"]["Description Topic"]
    assert (robot["Value"], robot["Durability Policy"]) == ("/robot_description", "Transient Local")
    markers = {d["Topic"]["Value"]: d["Topic"]["Durability Policy"]
               for d in rviz["Visualization Manager"]["Displays"] if d["Class"].endswith("MarkerArray")}
    assert markers == {ros_visuals.FIXTURE_TOPIC: "Transient Local", ros_visuals.MARKERS_TOPIC: "Volatile"}
    layout = json.loads((config / "foxglove_layout.json").read_text())
    three_d = layout["configById"]["3D!eda"]["topics"]
    assert set(three_d) == {"/robot_description", ros_visuals.FIXTURE_TOPIC, ros_visuals.MARKERS_TOPIC}
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert paths and all(p.split(".")[0] in TRIAL_TOPICS for p in paths)  # every plot is in the bags
    assert set(three_d) <= set(TRIAL_TOPICS)
