"""Node parameters and services at the boundary, on real rclpy nodes built in this process: start-up
overrides checked with the field named (overrides of undeclared parameters refused too), runtime sets
refused or validated, the simulated gravity in the sim node's own model, the snapshot service, stamps
across a reset; and each node's main exiting with 1 on such an override."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from eda_ros.config_paths import config_file
from eda_ros.nodes import convert
from eda_ros.nodes.impedance_controller import ImpedanceControllerNode
from eda_ros.nodes.primitive_sequencer import PrimitiveSequencerNode, overrides_from_goal
from eda_ros.nodes.trial_recorder import TRIAL_TOPICS, TrialRecorderNode
from eda_ros.nodes.trial_recorder import main as recorder_main
from eda_ros.primitives import Submovement
from eda_ros.recording import RecordingError
from eda_ros.sequencer import Algorithm1, Algorithm1Params, Observation, State, TaskFrame
from eda_ros_msgs.msg import Cancel as CancelMsg
from eda_ros_msgs.msg import CartesianImpedance as ImpedanceMsg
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


def test_goal_override_index_on_a_scalar_is_refused() -> None:
    with pytest.raises(ValueError, match=r"force_threshold\[0\]: force_threshold is not a list"):
        overrides_from_goal(["force_threshold[0]"], [1.0])
    with pytest.raises(ValueError, match=r"align_stiffness\[0\]: align_stiffness is not a list"):
        overrides_from_goal(["align_stiffness", "align_stiffness[0]"], [400.0, 1.0])


def test_sequencer_final_orientation_parameter(ros_args: list[str]) -> None:
    _init(ros_args, final_orientation="[0.0,1.0,0.0,0.0]")
    node = PrimitiveSequencerNode()
    assert node.config.final_orientation == (0.0, 1.0, 0.0, 0.0)
    node.destroy_node()
    rclpy.shutdown()
    rclpy.init(args=["--ros-args", "-p", "final_orientation:=[0.0,1.0,0.0]"])
    with pytest.raises(ValueError, match="final_orientation: expected"):
        PrimitiveSequencerNode()


def test_sequencer_watchdog_ends_a_trial_when_the_controller_falls_silent(ros_args: list[str]) -> None:
    _init(ros_args, controller_timeout=0.2)
    node = PrimitiveSequencerNode()
    try:
        assert node.config.final_orientation == ()
        R = np.diag([-1.0, 1.0, -1.0])
        obs = Observation(1.0, np.array([0.58, 0.0, 0.19]), R, np.zeros(6))
        seq = Algorithm1(Algorithm1Params.from_values({}), TaskFrame(np.array([0.58, 0.0, 0.15]), R))
        seq.start(obs)
        node._seq, node._last_obs, node._state_wall = seq, obs, time.monotonic()
        node._watchdog()
        assert not seq.done  # a state just arrived
        node._state_wall -= 0.5
        node._watchdog()
        assert seq.done and seq.state is State.FAILED and "no /eda/controller_state for" in seq.reason
        node._ready = Future()
        node._on_cancel(None)  # type: ignore[arg-type]
        assert node._ready.done() and node._ready.result() is False  # a waiting goal stops waiting
    finally:
        node.destroy_node()


def test_controller_empty_cancel_and_default_frame(ros_args: list[str]) -> None:
    """Cancel with no ids and all = false cancels nothing (Cancel.msg); an impedance with an empty
    frame_id is in the node's stiffness_frame."""
    _init(ros_args, mode="lockstep", stiffness_frame="world")
    node = ImpedanceControllerNode()
    try:
        node.trigger_configure()
        ctrl = node.ctrl
        assert ctrl is not None
        ctrl.activate(np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0]), 0.0)
        ctrl.add_submovement(Submovement(0.0, 5.0, np.array([0.0, 0.0, 0.01])), 0.0)
        node._on_cancel(CancelMsg(ids=[], all=False), 0.1)
        (sm,) = ctrl.trajectory.submovements  # type: ignore[union-attr]
        assert sm.cancel_time is None
        node._on_cancel(CancelMsg(ids=[], all=True), 0.1)
        assert ctrl.trajectory.submovements[0].cancel_time == pytest.approx(0.1)  # type: ignore[union-attr]
        msg = ImpedanceMsg(stiffness=[500.0] * 3 + [50.0] * 3, damping_ratio=[0.7] * 6,
                           max_control_force=[100.0] * 3 + [20.0] * 3)
        z, *_ = convert.impedance_from_msg(msg, node.config.stiffness_frame)
        assert z.frame == "world"
        assert convert.impedance_from_msg(msg)[0].frame == "tool"
    finally:
        node.destroy_node()


def test_trial_recorder_checks_its_output_dir_at_start(ros_args: list[str], tmp_path: Path) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    _init(ros_args, output_dir=str(blocker / "bags"))
    with pytest.raises(RecordingError, match="is not a directory"):
        TrialRecorderNode()
    rclpy.shutdown()
    (tmp_path / "bags" / "run").mkdir(parents=True)  # a bag of that id is there already
    rclpy.init(args=["--ros-args", "-p", f"output_dir:={tmp_path / 'bags'}", "-p", "trial_id:=run"])
    with pytest.raises(RecordingError, match="exists already"):
        TrialRecorderNode()


NODES: dict[str, Callable[[], Node]] = {
    "sim_bridge": SimBridgeNode,
    "impedance_controller": ImpedanceControllerNode,
    "primitive_sequencer": PrimitiveSequencerNode,
    "trial_recorder": TrialRecorderNode,
}
MODULES = {
    "sim_bridge": "sim_bridge.node",
    "impedance_controller": "eda_ros.nodes.impedance_controller",
    "primitive_sequencer": "eda_ros.nodes.primitive_sequencer",
    "trial_recorder": "eda_ros.nodes.trial_recorder",
}
DECLARED = {"sim_bridge": "mode", "impedance_controller": "mode", "primitive_sequencer": "shape",
            "trial_recorder": "output_dir"}  # a parameter each node declares (a string)


@pytest.mark.parametrize("name", NODES)
def test_undeclared_overrides_are_refused_naming_them(name: str, ros_args: list[str], tmp_path: Path) -> None:
    """Global and node-specific ``-p`` and a params file: each undeclared name in the error, a declared one
    and ROS's own ``use_sim_time`` (also from a ``/**`` section) pass."""
    declared = f"{DECLARED[name]}:={tmp_path / 'bags' if name == 'trial_recorder' else 'lockstep'}"
    params = tmp_path / "params.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    use_sim_time: false\n"
                      f"{name}:\n  ros__parameters:\n    from_file: 1.0\n")
    ros_args += ["--ros-args", "--params-file", str(params), "-p", declared, "-p", "use_sim_time:=false",
                 "-p", "no_such_param:=1.0", "-p", f"{name}:own_bogus:=2", "-p", "other_node:elsewhere:=3"]
    rclpy.init(args=ros_args)
    with pytest.raises(ValueError, match=rf"^from_file, no_such_param, own_bogus: not parameters of {name} "
                                         r"\(declared: [^)]*\buse_sim_time\b") as info:
        NODES[name]()
    assert "elsewhere" not in str(info.value) and f"{DECLARED[name]}," in str(info.value)
    rclpy.shutdown()
    params.write_text("/**:\n  ros__parameters:\n    use_sim_time: false\n")
    rclpy.init(args=["--ros-args", "--params-file", str(params), "-p", f"{name}:{declared}"])
    node = NODES[name]()
    assert node.get_parameter("use_sim_time").value is False
    node.destroy_node()

@pytest.mark.parametrize("name", ["sim_bridge", "impedance_controller"])
def test_shipped_params_files_start_their_nodes(name: str, ros_args: list[str]) -> None:
    """``config/<node>.yaml`` is a ROS params file of that node: ``--params-file`` takes it."""
    rclpy.init(args=["--ros-args", "--params-file", str(config_file(f"{name}.yaml"))])
    node = NODES[name]()
    assert node.get_parameter("mode").value == "realtime"
    node.destroy_node()


def test_sequencer_names_algorithm1_keys_goal_overrides(ros_args: list[str]) -> None:
    _init(ros_args, force_threshold=-5.0)
    with pytest.raises(ValueError, match="force_threshold: not a parameter of primitive_sequencer .*"
                                         "per-goal overrides of /eda/assemble"):
        PrimitiveSequencerNode()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("flush_period:=-1.0", "flush_period"),
        ("flush_period:=0.0", "flush_period"),
        ("flush_period:=1", "flush_period"),  # an int where a double is declared
        ("min_free_mb:=-5.0", "min_free_mb"),
        ("discovery_period:=0.0", "discovery_period"),
        ("topics:=['']", "topics: expected a list of topic names"),
        ("split_on_result:=maybe", "split_on_result"),
    ],
)
def test_trial_recorder_refuses_bad_values(override: str, message: str, ros_args: list[str],
                                           tmp_path: Path) -> None:
    ros_args += ["--ros-args", "-p", f"output_dir:={tmp_path}", "-p", override]
    rclpy.init(args=ros_args)
    with pytest.raises(ValueError, match=message):
        TrialRecorderNode()


def test_trial_recorder_parameters_are_read_only(ros_args: list[str], tmp_path: Path) -> None:
    _init(ros_args, output_dir=tmp_path, flush_period=0.2)
    node = TrialRecorderNode()
    try:
        assert node.flush_period == 0.2 and node.topics == TRIAL_TOPICS  # the sim profile adds none
        result = node.set_parameters([Parameter("flush_period", value=1.0)])[0]
        assert not result.successful and "read-only" in result.reason
    finally:
        node.destroy_node()


def test_trial_recorder_main_exits_1_on_a_bad_value(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    try:
        assert recorder_main(["trial_recorder", "--ros-args", "-p", f"output_dir:={tmp_path}",
                              "-p", "min_free_mb:=-5.0"]) == 1
    finally:
        rclpy.try_shutdown()
    assert "min_free_mb" in capsys.readouterr().err


@pytest.mark.parametrize("name", MODULES)
def test_node_main_exits_1_on_an_undeclared_override(name: str, ros_process: Callable[..., object]) -> None:
    proc = ros_process(["-m", MODULES[name], "--ros-args", "-p", "no_such_param:=1.0"], name=name)
    code = proc.popen.wait(timeout=60)  # type: ignore[attr-defined]
    out = proc.output()  # type: ignore[attr-defined]
    assert code == 1 and "no_such_param: not a parameter of" in out, out
