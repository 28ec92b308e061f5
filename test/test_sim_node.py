"""The ``sim_bridge`` node over DDS: lockstep stepping, reset service, bad commands, realtime drop-out,
and the loop closed with the ``impedance_controller`` node. Real nodes in subprocesses (``ros_process``)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from eda_ros.core.robot_model import RobotModel
from eda_ros.nodes.convert import stamp_to_seconds
from eda_ros_msgs.srv import ResetSim

pytestmark = pytest.mark.slow
SIM = ["-m", "sim_bridge.node", "--ros-args"]


class Probe:
    """Test-side node: records /joint_states and /sim/peg_pose, sends torque commands, calls /sim/reset."""

    def __init__(self) -> None:
        self.node = Node("sim_node_test_probe")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.states: list[JointState] = []
        self.poses: list[PoseStamped] = []
        self.node.create_subscription(
            JointState, "/joint_states", self.states.append, qos_profile_sensor_data
        )
        self.node.create_subscription(PoseStamped, "/sim/peg_pose", self.poses.append, 10)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(Float64MultiArray, "/eda/joint_torque_command", reliable)
        self.reset_client = self.node.create_client(ResetSim, "/sim/reset")

    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, cond, timeout)

    def wait_subscribed(self, timeout: float = 30.0) -> None:
        ready = self.spin_until(lambda: self.pub.get_subscription_count() > 0 and bool(self.states), timeout)
        assert ready, "sim_bridge is not publishing /joint_states or not subscribed to the torque command"

    def send(self, tau: Any) -> None:
        self.pub.publish(Float64MultiArray(data=[float(v) for v in tau]))

    def last_t(self) -> float:
        return stamp_to_seconds(self.states[-1].header.stamp)

    def reset(self, timeout: float = 30.0, **fields: Any) -> ResetSim.Response:
        assert self.reset_client.wait_for_service(timeout_sec=timeout)
        future = self.reset_client.call_async(ResetSim.Request(**fields))
        assert self.spin_until(future.done, timeout)
        return future.result()

    def close(self) -> None:
        self.node.destroy_node()


@pytest.fixture
def probe() -> Iterator[Probe]:
    rclpy.init()
    p = Probe()
    yield p
    p.close()
    rclpy.try_shutdown()


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.from_urdf()


def _step_gravity(probe: Probe, robot: RobotModel, n: int, timeout: float = 60.0) -> None:
    """Lockstep: answer each new state with g(q), n times (a state is answered once, by its stamp)."""
    answered = -1.0
    for _ in range(n):
        assert probe.spin_until(lambda a=answered: probe.last_t() > a, timeout), "no new state"
        answered = probe.last_t()
        probe.send(robot.gravity(np.asarray(probe.states[-1].position)))


def test_lockstep_n_commands_make_n_steps(ros_process, probe: Probe, robot: RobotModel) -> None:
    sim = ros_process([*SIM, "-p", "mode:=lockstep"], name="sim_bridge")
    sim.wait_for_output("ready: mode lockstep")
    probe.wait_subscribed()
    t0 = probe.last_t()
    q0 = np.asarray(probe.states[-1].position)
    n = 200
    _step_gravity(probe, robot, n)
    assert probe.spin_until(lambda: probe.last_t() >= t0 + n * 1e-3 - 1e-9, 30.0)
    probe.spin_until(lambda: False, 0.3)  # nothing further may arrive
    assert round((probe.last_t() - t0) * 1e3) == n
    last = probe.states[-1]
    assert list(last.name) == [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
    assert len(last.velocity) == 7 and len(last.effort) == 7
    assert np.allclose(last.effort, robot.gravity(np.asarray(last.position)), atol=1e-2)  # measured torque
    assert np.max(np.abs(np.asarray(last.position) - q0)) < 1e-3  # gravity compensation holds


def test_lockstep_rejects_nan_torque_without_stepping(ros_process, probe: Probe, robot: RobotModel) -> None:
    sim = ros_process([*SIM, "-p", "mode:=lockstep"], name="sim_bridge")
    sim.wait_for_output("ready")
    probe.wait_subscribed()
    _step_gravity(probe, robot, 5)
    assert probe.spin_until(lambda: round(probe.last_t() * 1e3) == 5, 10.0)
    q = np.asarray(probe.states[-1].position)
    probe.send([float("nan")] + robot.gravity(q).tolist()[1:])
    probe.send([1.0, 2.0, 3.0])  # wrong length
    probe.spin_until(lambda: False, 0.5)
    assert round(probe.last_t() * 1e3) == 5, "a rejected command stepped the world"
    sim.wait_for_output(r"torque command rejected .*data: torques must be finite")
    probe.send(robot.gravity(q))
    assert probe.spin_until(lambda: round(probe.last_t() * 1e3) == 6, 10.0)


def test_reset_service_validates_and_resets(ros_process, probe: Probe, robot: RobotModel) -> None:
    sim = ros_process([*SIM, "-p", "mode:=lockstep"], name="sim_bridge")
    sim.wait_for_output("ready")
    probe.wait_subscribed()
    _step_gravity(probe, robot, 3)
    bad = probe.reset(workpiece="octagon")
    assert not bad.success and "workpiece" in bad.message
    bad = probe.reset(workpiece="square", hole_dx=0.5)
    assert not bad.success and bad.message.startswith("hole_dx")
    bad = probe.reset(workpiece="square", joint_positions=[0.0] * 6)
    assert not bad.success and "joint_positions" in bad.message
    assert probe.spin_until(lambda: round(probe.last_t() * 1e3) == 3, 5.0)  # unchanged
    ok = probe.reset(workpiece="hexagon", hole_dx=0.002, hole_dy=-0.001, hole_yaw=0.1, seed=3)
    assert ok.success, ok.message
    n_before = len(probe.poses)
    assert probe.spin_until(lambda: len(probe.poses) > n_before, 5.0)
    assert probe.spin_until(lambda: round(probe.last_t() * 1e3) == 4, 10.0)  # one step past the last
    _step_gravity(probe, robot, 2)  # time keeps running forward across the reset
    assert probe.spin_until(lambda: round(probe.last_t() * 1e3) == 6, 10.0)


def test_realtime_without_commands_holds_under_gravity_compensation(ros_process, probe: Probe) -> None:
    sim = ros_process([*SIM, "-p", "mode:=realtime"], name="sim_bridge")
    sim.wait_for_output("ready: mode realtime")
    assert probe.spin_until(lambda: len(probe.poses) > 0, 30.0)
    sim.wait_for_output(r"command drop-out #1: no torque command yet .*gravity compensation only")
    p0 = probe.poses[-1]
    assert probe.spin_until(lambda: stamp_to_seconds(probe.poses[-1].header.stamp)
                            > stamp_to_seconds(p0.header.stamp) + 1.0, 30.0)
    a, b = p0.pose.position, probe.poses[-1].pose.position
    drift = np.linalg.norm([b.x - a.x, b.y - a.y, b.z - a.z])
    assert drift < 1e-4, f"TCP drifted {drift * 1e3:.3f} mm in 1 s of gravity compensation"


def test_lockstep_with_impedance_controller_holds_still(ros_process, probe: Probe) -> None:
    sim = ros_process([*SIM, "-p", "mode:=lockstep"], name="sim_bridge")
    sim.wait_for_output("ready")
    ctrl = ros_process(["-m", "eda_ros.nodes.impedance_controller", "--ros-args", "-p", "mode:=lockstep"],
                       name="impedance_controller")
    ctrl.wait_for_output("commanding", timeout=60.0)

    def sim_time() -> float:
        return stamp_to_seconds(probe.poses[-1].header.stamp) if probe.poses else -1.0

    assert probe.spin_until(lambda: sim_time() > 0.1, 60.0), "the loop does not run"
    p0, t0 = probe.poses[-1].pose.position, sim_time()
    assert probe.spin_until(lambda: sim_time() >= t0 + 2.0, 120.0), f"sim time stuck at {sim_time():.3f} s"
    worst = max(
        float(np.linalg.norm([m.pose.position.x - p0.x, m.pose.position.y - p0.y, m.pose.position.z - p0.z]))
        for m in probe.poses if stamp_to_seconds(m.header.stamp) >= t0
    )
    assert worst < 1e-3, f"TCP drifted {worst * 1e3:.3f} mm over 2 s"
