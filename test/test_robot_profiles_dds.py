"""Robot profiles over DDS: the controller with each real-stack profile against a ``sim_bridge`` speaking that
stack's interfaces (a whole trial), and the controller's start-up refusals and exit path against a joint-state
stream this test publishes as the robot would.

lbr_fri_ros2_stack's messages come from a test-only interface package (``test/interfaces/lbr_fri_idl``, the
two message definitions of the stack) that the fixture ``lbr_fri_idl_env`` builds into ``build/`` once and
puts on the nodes' paths; nothing of it is installed for users.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from conftest import REPO_ROOT, RosProcess
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from eda_ros.core.robot_model import RobotModel
from eda_ros.nodes.convert import seconds_to_stamp
from eda_ros.trial import TrialSpec, run_trial
from eda_ros.trial.ros_runner import run_ros_trial
from sim_bridge.world import SimConfig

pytestmark = pytest.mark.slow

KUKA_JOINTS = [f"joint_{i}" for i in range(1, 8)]
CTRL = [sys.executable, "-m", "eda_ros.nodes.impedance_controller", "--ros-args", "-p"]


# ---------------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def default_timeline() -> list[str]:
    """The states of the square-peg trial in-process (the simulator's own profile)."""
    return [s for _, s in run_trial(TrialSpec("square")).timeline]


# ---------------------------------------------------------------------------------------------- trials
@pytest.mark.timeout(900)  # a fresh checkout builds the test lbr_fri_idl first (~30 s), a trial takes ~1 min
@pytest.mark.parametrize("profile", ["kuka_drivers", "lbr_fri_ros2_stack"])
def test_a_trial_over_dds_inserts_the_square_peg_with_each_robot_profile(
    profile: str, default_timeline: list[str], monkeypatch: pytest.MonkeyPatch, request: pytest.FixtureRequest
) -> None:
    if profile == "lbr_fri_ros2_stack":
        for key, value in request.getfixturevalue("lbr_fri_idl_env").items():
            monkeypatch.setenv(key, value)
    res = run_ros_trial(TrialSpec("square"), timeout=900.0, robot_profile=profile)
    assert res.success, f"{res.reason} (logs: {res.logs})"
    assert res.true_depth_mm > 30.0 and res.robot_profile == profile
    assert [s for _, s in res.timeline] == default_timeline
    # the two nodes spoke the stack's interfaces, not the simulator's own
    logs = Path(str(res.logs))
    ctrl = (logs / "impedance_controller.log").read_text()
    expected = {
        "kuka_drivers": "state /joint_states, command /effort_controller/commands "
                        "(std_msgs/Float64MultiArray)",
        "lbr_fri_ros2_stack": "state /lbr/joint_states, command /lbr/command/torque "
                              "(lbr_fri_idl/LBRTorqueCommand)",
    }[profile]
    assert f"configured: robot profile {profile}, mode lockstep" in ctrl and expected in ctrl, ctrl
    assert f"robot profile {profile}" in (logs / "sim_bridge.log").read_text()


# ---------------------------------------------------------------------------------------------- a robot
class FakeRobot:
    """Publishes kuka_drivers' joint states (no velocity) and external joint torques from a thread, as the
    driver does, and records the torque commands that come back."""

    def __init__(self, names: list[str], period: float, q: np.ndarray, tau_ext: np.ndarray) -> None:
        self.node = Node("profile_test_robot")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.names, self.period = names, period
        self.q, self.tau_ext = q.copy(), tau_ext
        self.commands: list[np.ndarray] = []
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            Float64MultiArray, "/effort_controller/commands", self._on_cmd, reliable)
        self._pub = self.node.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)
        self._pub_ext = self.node.create_publisher(
            JointState, "/external_torque_broadcaster/joint_states", qos_profile_sensor_data)
        self._running = True
        self.silent = False  # True: the robot stops publishing (a driver or network that stalls)
        self.velocity = np.zeros(len(names))  # [rad/s] the joints move at this speed
        self._restart = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _on_cmd(self, msg: Float64MultiArray) -> None:
        self.commands.append(np.asarray(msg.data, dtype=np.float64))

    def _run(self) -> None:
        k, deadline = 0, time.monotonic()
        while self._running:
            if self._restart:
                k, self._restart = 0, False
            k += 1
            self.q += self.velocity * self.period
            stamp = seconds_to_stamp(k * self.period)  # the robot's clock: exactly one period per state
            js = JointState(name=self.names, position=self.q.tolist(), effort=[0.0] * len(self.names))
            js.header.stamp = stamp
            if not self.silent:
                self._pub.publish(js)
            if k % 10 == 0:
                ext = JointState(name=KUKA_JOINTS, effort=self.tau_ext.tolist())
                ext.header.stamp = stamp
                self._pub_ext.publish(ext)
            deadline += self.period
            time.sleep(max(0.0, deadline - time.monotonic()))

    def restart(self) -> None:
        """The driver restarts with the robot standing: its clock starts again from one period."""
        self.velocity = np.zeros(len(self.names))
        self._restart = True

    def spin_until(self, cond: Any, timeout: float) -> bool:
        return spin_until(self.executor, cond, timeout)

    def drain(self, quiet: float = 0.3, timeout: float = 30.0) -> None:
        """Take every command still queued: spin until none came for ``quiet`` [s]."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            n = len(self.commands)
            self.spin_until(lambda n=n: len(self.commands) > n, quiet)
            if len(self.commands) == n:
                return

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)
        self.node.destroy_node()


@pytest.fixture
def ros() -> Iterator[None]:
    rclpy.init()
    yield
    rclpy.try_shutdown()


def _q_home() -> np.ndarray:
    return np.array(SimConfig.from_yaml().q_home)


def _controller(name: str) -> RosProcess:
    # watchdog 100 ms: this test's Python publisher may stall on a loaded machine; the checks under test
    # do not depend on it
    return RosProcess([*CTRL, "robot_profile:=kuka_drivers", "-p", "mode:=realtime", "-p",
                       "watchdog_timeout:=0.1"], None, REPO_ROOT, name)


@contextmanager
def _against(robot: FakeRobot, name: str) -> Iterator[tuple[FakeRobot, RosProcess]]:
    """A realtime kuka_drivers controller against ``robot``; its output is shown if the test fails."""
    ctrl = _controller(name)
    try:
        yield robot, ctrl
    except BaseException:
        sys.stderr.write(f"\n----- output of {ctrl.name} -----\n{ctrl.output()}\n")
        raise
    finally:
        robot.close()
        ctrl.close()


def _wrench_torque(q: np.ndarray, wrench: list[float]) -> np.ndarray:
    """tau_ext = J^T F [Nm] of a wrench (6,) [N, Nm] at the peg tip, world axes."""
    return RobotModel.from_urdf().jacobian(q).T @ np.array(wrench)


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("urdf names", r"rejected JointState: name: joint\(s\) joint_1, joint_2, joint_3, joint_4, "
                       r"joint_5, joint_6, joint_7 of the robot profile 'kuka_drivers' missing"),
        ("missing joint", r"rejected JointState: name: joint\(s\) joint_4 of the robot profile "
                          r"'kuka_drivers' missing from the joint state \(got joint_1, joint_2, joint_3, "
                          r"joint_5"),
        ("100 Hz", r"refused to command: state period: joint states come every 10\.000 ms "
                   r".*expects 1\.000 ms"),
        ("pushed", r"refused to command: external wrench at activation: \|F\| = 30\.0\d N"),
    ],
)
def test_the_controller_refuses_to_command_and_says_why(ros: None, case: str, expected: str) -> None:
    q = _q_home()
    names = {"urdf names": [f"lbr_iiwa_joint_{i}" for i in range(1, 8)],
             "missing joint": [n for n in KUKA_JOINTS if n != "joint_4"]}.get(case, KUKA_JOINTS)
    tau_ext = _wrench_torque(q, [0.0, 0.0, -30.0, 0.0, 0.0, 0.0]) if case == "pushed" else np.zeros(7)
    positions = q if len(names) == 7 else np.delete(q, 3)
    with _against(FakeRobot(names, 0.01 if case == "100 Hz" else 0.001, positions, tau_ext),
                  f"controller_{case.replace(' ', '_')}") as (robot, ctrl):
        ctrl.wait_for_output(expected, timeout=90.0)
        robot.spin_until(lambda: False, 1.0)
        assert ctrl.running()
        assert not robot.commands, f"{len(robot.commands)} torque commands sent"
        assert "commanding: x0 set" not in ctrl.output()


def _pulling(robot: FakeRobot, ctrl: RosProcess) -> None:
    """Wait until the controller commands, then push the robot 0.01 rad away in joint 1 (about 6 mm at the
    peg tip, within the profile's 30 mm path deviation) over 0.5 s (about 12 mm/s, below its 0.1 m/s:
    a jump would look like a fast motion and freeze x0) until the impedance pulls back with a torque of
    its own (not the hold torque)."""
    ctrl.wait_for_output("commanding: x0 set", timeout=90.0)
    assert robot.spin_until(lambda: len(robot.commands) > 200, 30.0)
    # moved by the robot's own clock (0.02 rad/s per state's period): a stalled publisher thread of this
    # test process cannot turn the push into a jump
    robot.velocity[0] = 0.02
    robot.spin_until(lambda: robot.q[0] >= _q_home()[0] + 0.01, 30.0)
    robot.velocity[0] = 0.0
    pulled = robot.spin_until(lambda: abs(robot.commands[-1][0]) > 1.0, 30.0)
    assert pulled, f"no restoring torque: last command {robot.commands[-1]}"


def _hold_came_last(robot: FakeRobot) -> None:
    """The last command is the hold torque (kuka_drivers: the robot compensates its weight, so zero added
    torque), and the last other one pulled (a watchdog trip of a starved test process may have sent a
    hold torque before)."""
    last = robot.commands[-1]
    assert np.array_equal(last, np.zeros(7)), f"last command {last}"
    pulling = [c for c in robot.commands if np.any(c != 0.0)]
    assert pulling and abs(pulling[-1][0]) > 1.0, f"the last command before the hold torque: {pulling[-1:]}"


def test_sigterm_while_commanding_sends_the_hold_torque_last(ros: None) -> None:
    robot = FakeRobot(KUKA_JOINTS, 0.001, _q_home(), np.zeros(7))
    with _against(robot, "controller_sigterm") as (robot, ctrl):
        _pulling(robot, ctrl)
        os.killpg(ctrl.pid, signal.SIGTERM)
        assert ctrl.popen.wait(timeout=20.0) == 0
        robot.drain()
        _hold_came_last(robot)
        assert "stopped by a signal: sent the hold torque" in ctrl.output()


def test_a_watchdog_trip_sends_the_hold_torque_last(ros: None) -> None:
    robot = FakeRobot(KUKA_JOINTS, 0.001, _q_home(), np.zeros(7))
    with _against(robot, "controller_watchdog") as (robot, ctrl):
        _pulling(robot, ctrl)
        robot.silent = True  # no joint states from now on: the 100 ms watchdog trips
        ctrl.wait_for_output(r"watchdog: no joint states for more than 100 ms; sent the hold torque", 30.0)
        robot.drain()
        n = len(robot.commands)
        robot.spin_until(lambda: False, 0.5)
        assert len(robot.commands) == n, "commanding went on after the watchdog's hold torque"
        _hold_came_last(robot)
        assert ctrl.running()


def test_a_driver_restart_rearms_without_the_velocity_of_before(ros: None) -> None:
    """kuka_drivers sends no velocity: the controller derives it from positions and stamps. A driver that
    restarts (its clock goes back) with the robot standing, after a motion, is followed with x0 re-armed
    at the measured pose and velocity derived afresh: the command at rest is the hold torque (zero), with
    no damping of the motion before the restart."""
    robot = FakeRobot(KUKA_JOINTS, 0.001, _q_home(), np.zeros(7))
    with _against(robot, "controller_restart") as (robot, ctrl):
        ctrl.wait_for_output("commanding: x0 set", timeout=90.0)
        robot.velocity[0] = 0.02  # [rad/s] about 12 mm/s at the peg tip, below the profile's 0.1 m/s
        robot.spin_until(lambda: False, 3.0)
        moving = len(robot.commands)
        assert moving > 1000 and abs(robot.commands[-1][0]) > 0.5, (
            f"the impedance does not resist the motion: last command {robot.commands[-1]}")
        robot.restart()
        ctrl.wait_for_output(r"clock went back by \d+\.\d+ s for 3 messages", timeout=10.0)
        robot.spin_until(lambda: ctrl.output().count("commanding: x0 set") == 2, 10.0)
        assert ctrl.output().count("commanding: x0 set") == 2, "the controller did not re-arm"
        robot.spin_until(lambda: False, 0.5)
        n = len(robot.commands)
        robot.spin_until(lambda: len(robot.commands) > n + 200, 10.0)
        at_rest = np.array(robot.commands[n:])
        # the new clock stays below the old one here: a velocity kept from before would act all along
        assert np.max(np.abs(at_rest)) < 0.05, (
            f"standing after the restart, the command is not the hold torque: max |tau| "
            f"{np.max(np.abs(at_rest), axis=0)} Nm")
