"""eda_ros_msgs: every interface constructs with defaults; messages survive a DDS round trip."""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from msg_samples import SAMPLES, message_fields
from rclpy.node import Node

import eda_ros_msgs.action
import eda_ros_msgs.msg
import eda_ros_msgs.srv

TEST_DIR = Path(__file__).resolve().parent
PKG_DIR = TEST_DIR.parent / "eda_ros_msgs"


def _interface_names(kind: str) -> list[str]:
    return sorted(p.stem for p in (PKG_DIR / kind).glob(f"*.{kind}"))


def test_every_interface_file_is_generated() -> None:
    assert _interface_names("msg") == [
        "BreakCondition",
        "Cancel",
        "CartesianImpedance",
        "ControllerState",
        "MotionEvent",
        "Oscillation",
        "SequencerState",
        "Submovement",
        "TrialResult",
    ]
    assert _interface_names("srv") == ["ResetSim", "Snapshot"]
    assert _interface_names("action") == ["Assemble"]


@pytest.mark.parametrize("name", _interface_names("msg"))
def test_message_constructs_with_defaults(name: str) -> None:
    cls = getattr(eda_ros_msgs.msg, name)
    msg = cls()
    assert msg == cls()
    for field in msg.get_fields_and_field_types():
        getattr(msg, field)


@pytest.mark.parametrize("name", _interface_names("srv"))
def test_service_constructs_with_defaults(name: str) -> None:
    srv = getattr(eda_ros_msgs.srv, name)
    assert srv.Request() == srv.Request()
    assert srv.Response() == srv.Response()
    assert srv.Response().success is False


def test_action_constructs_with_defaults() -> None:
    action = eda_ros_msgs.action.Assemble
    assert list(action.Goal().override_keys) == []
    assert action.Result().success is False
    assert action.Feedback().state == ""


def test_constants_and_defaults() -> None:
    sub = eda_ros_msgs.msg.Submovement()
    assert (sub.MIN_JERK, sub.BUMP) == ("min_jerk", "bump")
    assert (sub.FRAME_WORLD, sub.FRAME_TOOL) == ("world", "tool")
    assert (sub.RELATIVE, sub.ABSOLUTE) == (0, 1)
    assert (sub.basis, sub.frame, sub.mode) == ("min_jerk", "world", sub.RELATIVE)
    assert sub.target.orientation.w == 1.0
    osc = eda_ros_msgs.msg.Oscillation()
    assert (osc.DISPLACEMENT, osc.FORCE) == (0, 1)
    assert (osc.SINE, osc.LISSAJOUS, osc.SPIRAL) == ("sine", "lissajous", "spiral")
    assert (osc.pattern, osc.frame, osc.amplitude_type) == ("sine", "world", osc.DISPLACEMENT)
    imp = eda_ros_msgs.msg.CartesianImpedance()
    assert len(imp.stiffness) == len(imp.damping_ratio) == len(imp.max_control_force) == 6
    assert len(imp.max_path_deviation) == 6
    assert list(imp.stiffness_matrix) == [] and list(imp.damping_matrix) == []
    brk = eda_ros_msgs.msg.BreakCondition()
    assert (brk.FORCE, brk.TORQUE, brk.JOINT_TORQUE) == (0, 1, 2)
    assert (brk.type, brk.frame, brk.use_axis, brk.threshold) == (brk.FORCE, "world", False, 0.0)
    assert list(sub.break_conditions) == [] and list(osc.break_conditions) == []
    ev = eda_ros_msgs.msg.MotionEvent()
    assert (ev.SUBMOVEMENT, ev.OSCILLATION) == (0, 1)
    assert (ev.STARTED, ev.FINISHED, ev.BROKEN, ev.CANCELLED, ev.REJECTED) == (0, 1, 2, 3, 4)


def test_every_field_has_a_comment() -> None:
    """Units / meaning are documented: every field has an inline comment or sits in a block of lines
    (no blank line in between) that starts with a comment."""
    files = [p for p in sorted(PKG_DIR.glob("*/*")) if p.suffix in (".msg", ".srv", ".action")]
    assert len(files) == 12
    for path in files:
        documented = False
        for number, raw in enumerate(path.read_text().splitlines(), 1):
            line = raw.strip()
            if not line or line == "---":
                documented = False
            elif line.startswith("#"):
                documented = True
            elif "=" not in line.split("#")[0]:  # a field (constants are self-describing)
                assert documented or "#" in line, f"{path.name}:{number} has no comment: {line}"


@pytest.mark.parametrize("module", ["eda_ros_msgs.msg", "eda_ros_msgs.srv", "eda_ros_msgs.action"])
def test_typesupport_loads(module: str) -> None:
    mod = importlib.import_module(module)
    for name in dir(mod):
        if name[0].isupper():
            cls = getattr(mod, name)
            # importing the C type support is what publish/subscribe needs
            if hasattr(cls, "__class__") and hasattr(type(cls), "__import_type_support__"):
                type(cls).__import_type_support__()


@pytest.mark.slow  # two processes over DDS
def test_round_trip_between_two_processes(ros_process) -> None:
    """A publisher subprocess and a subscriber here exchange the samples over DDS; all fields equal."""
    publisher = ros_process([TEST_DIR / "sample_publisher.py"], name="sample_publisher")
    publisher.wait_for_output("READY", timeout=30)

    context = rclpy.Context()
    rclpy.init(context=context)
    received: dict[str, object] = {}
    try:
        node = Node("eda_ros_test_subscriber", context=context)
        for topic, (kind, _factory) in SAMPLES.items():
            node.create_subscription(kind, topic, lambda msg, t=topic: received.setdefault(t, msg), 10)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 30.0
        while len(received) < len(SAMPLES) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)

    missing = sorted(set(SAMPLES) - set(received))
    assert not missing, f"nothing received on {missing}\npublisher output:\n{publisher.output()}"
    for topic, (kind, factory) in SAMPLES.items():
        expected = factory()
        got = received[topic]
        assert isinstance(got, kind)
        assert message_fields(got) == message_fields(expected), topic
        assert got == expected, topic
    assert publisher.stop() == 0, publisher.output()
    assert "STOPPED" in publisher.output()


def test_stamps_of_a_1_ms_clock_are_monotonic_and_carry_into_seconds() -> None:
    """offset + n * 1 ms: a fraction that rounds up to 1 s carries (12 - 1e-12 s is 12 s, not 11 s)."""
    from eda_ros.nodes.convert import seconds_to_stamp, stamp_to_seconds

    edge = seconds_to_stamp(12.0 - 1e-12)
    assert (edge.sec, edge.nanosec) == (12, 0)
    for offset in (0.0, 2.776, 10.912, 1797288596.25):
        stamps = [seconds_to_stamp(offset + n * 0.001) for n in range(3000)]
        assert all(0 <= s.nanosec < 1_000_000_000 for s in stamps)
        ts = [stamp_to_seconds(s) for s in stamps]
        assert all(b > a for a, b in zip(ts, ts[1:], strict=False)), offset
        assert max(abs(t - (offset + n * 0.001)) for n, t in enumerate(ts)) < 1e-6
    neg = seconds_to_stamp(-5.0)
    assert (neg.sec, neg.nanosec) == (-5, 0)


def test_sequencer_commands_become_their_topics_messages() -> None:
    from eda_ros.core.impedance import CartesianImpedance
    from eda_ros.nodes.convert import command_messages
    from eda_ros.sequencer import Cancel, HoldPose, SetImpedance

    R = np.diag([-1.0, 1.0, -1.0])
    out = command_messages([SetImpedance(CartesianImpedance(np.full(6, 100.0)), 0.1), Cancel((3, 4)),
                            HoldPose(np.array([0.5, 0.1, 0.2]), R)], 0.0)
    assert [topic for topic, _ in out] == ["/eda/impedance", "/eda/cancel", "/eda/virtual_trajectory"]
    hold = out[2][1]
    assert hold.header.frame_id == "world"
    assert (hold.pose.position.x, hold.pose.position.y, hold.pose.position.z) == (0.5, 0.1, 0.2)
    q = hold.pose.orientation
    assert np.allclose([q.x, q.y, q.z, q.w], [0.0, 1.0, 0.0, 0.0])  # R = rotation by pi about y
    assert list(out[1][1].ids) == [3, 4]
