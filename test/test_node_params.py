"""Node parameters and services at the boundary, on real rclpy nodes built in this process: start-up
overrides checked with the field named, runtime sets refused or validated, the simulated gravity in the
sim node's own model, the snapshot service, stamps across a reset."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import rclpy
from rclpy.parameter import Parameter

from eda_ros.nodes.impedance_controller import ImpedanceControllerNode
from eda_ros_msgs.srv import Snapshot
from sim_bridge.node import SimBridgeNode


@pytest.fixture
def ros_args() -> Iterator[list[str]]:
    """``rclpy.init`` with the `-p` overrides a test appends (``ros_args.append(...)`` before init)."""
    args: list[str] = []
    yield args
    rclpy.try_shutdown()


def _init(args: list[str], **params: object) -> None:
    args += ["--ros-args", *[a for k, v in params.items() for a in ("-p", f"{k}:={v}")]]
    rclpy.init(args=args)


def test_sim_node_start_up_overrides_name_the_field(ros_args: list[str]) -> None:
    _init(ros_args, command_timeout=1)  # an int where a double is declared
    with pytest.raises(ValueError, match="command_timeout"):
        SimBridgeNode()
    rclpy.shutdown()
    rclpy.init(args=["--ros-args", "-p", "observer_gain:=5000.0"])  # K_O dt = 5: the observer diverges
    with pytest.raises(ValueError, match="observer_gain: K_O \\* dt must be <= 1"):
        SimBridgeNode()


def test_sim_node_refuses_runtime_sets_and_models_its_gravity(ros_args: list[str]) -> None:
    _init(ros_args, gravity=5.0, mode="lockstep")
    node = SimBridgeNode()
    try:
        for name, value in (("mode", "bogus"), ("command_timeout", 0.5)):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and "read-only" in result.reason
        assert node.get_parameter("command_timeout").value == pytest.approx(0.05)
        q = np.asarray(node.sim_config.q_home) + 0.2
        cid, robot = node.world.client_id, node.world.body_ids["robot"]
        g_sim = pb.calculateInverseDynamics(robot, q.tolist(), [0.0] * 7, [0.0] * 7, physicsClientId=cid)
        assert np.max(np.abs(g_sim)) > 1.0
        assert np.allclose(node.robot.gravity(q), g_sim, atol=1e-9)  # the drop-out compensation's model
    finally:
        node.destroy_node()


def test_sim_node_stamps_increase_across_a_reset(ros_args: list[str]) -> None:
    _init(ros_args, mode="lockstep")
    node = SimBridgeNode()
    try:
        for _ in range(3):
            node._step(np.asarray(node.robot.gravity(node.world.joint_state()[0])))
        last = node._time_offset + node.world.time
        node._reset_world("square", 0.0, 0.0, 0.0, None, 0)
        assert node._time_offset + node.world.time == pytest.approx(last + node.dt)
    finally:
        node.destroy_node()


def test_snapshot_refused_while_realtime_commanding(ros_args: list[str], tmp_path: Path) -> None:
    _init(ros_args, mode="realtime")
    node = SimBridgeNode()
    try:
        path = tmp_path / "scene.png"
        res = node._on_snapshot(Snapshot.Request(width=64, height=48, path=str(path)), Snapshot.Response())
        assert res.success and path.read_bytes().startswith(b"\x89PNG")  # not commanded: renders
        node._cmd, node._dropout = np.zeros(7), False  # as while torque commands arrive
        res = node._on_snapshot(Snapshot.Request(width=64, height=48, path=str(path)), Snapshot.Response())
        assert not res.success and "lockstep" in res.message
    finally:
        node.destroy_node()


def test_controller_parameters_checked_when_set_and_locked_while_configured(ros_args: list[str]) -> None:
    _init(ros_args, mode="lockstep")
    node = ImpedanceControllerNode()
    try:
        bad = node.set_parameters([Parameter("mode", value="bogus")])[0]
        assert not bad.successful and "mode" in bad.reason
        ok = node.set_parameters([Parameter("rate_hz", value=500.0)])[0]
        assert ok.successful and node.get_parameter("rate_hz").value == 500.0
        node.trigger_configure()
        assert node.ctrl is not None
        locked = node.set_parameters([Parameter("rate_hz", value=1000.0)])[0]
        assert not locked.successful and "configure" in locked.reason
    finally:
        node.destroy_node()
