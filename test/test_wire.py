"""eda_ros.nodes.wire: the serialized JointState and Float64MultiArray of the 1 kHz path, against rclpy's own
serialization."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from eda_ros.nodes import wire

IIWA = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]


def _joint_state(rng: np.random.Generator, names: list[str], frame_id: str, effort: bool) -> JointState:
    msg = JointState()
    msg.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
    msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
    msg.header.frame_id = frame_id
    msg.name = names
    msg.position = rng.normal(size=len(names)).tolist()
    msg.velocity = rng.normal(size=len(names)).tolist()
    msg.effort = rng.normal(size=len(names)).tolist() if effort else []
    return msg


def test_joint_states_read_as_rclpy_wrote_them() -> None:
    rng = np.random.default_rng(7)
    for i in range(200):  # every alignment: frame_id and name lengths 0..8 past a multiple of 4 and 8
        names = [f"j{'x' * int(rng.integers(0, 9))}{k}" for k in range(int(rng.integers(0, 9)))]
        msg = _joint_state(rng, names, "f" * (i % 9), effort=bool(i % 2))
        got = wire.parse_joint_state(serialize_message(msg))
        assert got.decoded_names() == names
        np.testing.assert_array_equal(got.position, msg.position)
        np.testing.assert_array_equal(got.velocity, msg.velocity)
        assert got.stamp == pytest.approx(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, abs=1e-9)


def test_known_names_skip_the_walk_and_other_names_are_still_read() -> None:
    rng = np.random.default_rng(1)
    first = wire.parse_joint_state(serialize_message(_joint_state(rng, IIWA, "", True)))
    msg = _joint_state(rng, IIWA, "", True)
    fast = wire.parse_joint_state(serialize_message(msg), first.names_key)
    assert fast.names_key == first.names_key and fast.decoded_names() == IIWA
    np.testing.assert_array_equal(fast.velocity, msg.velocity)
    reordered = list(reversed(IIWA))
    other = wire.parse_joint_state(serialize_message(_joint_state(rng, reordered, "", True)), first.names_key)
    assert other.names_key != first.names_key and other.decoded_names() == reordered


def test_malformed_joint_states_are_rejected_naming_the_field() -> None:
    msg = _joint_state(np.random.default_rng(2), IIWA, "base", False)
    raw = serialize_message(msg)
    velocity_end = raw.index(np.array(msg.velocity).tobytes()) + 8 * 7
    for cut in range(velocity_end):  # cut anywhere before velocity's end: never a valid message
        with pytest.raises(ValueError):
            wire.parse_joint_state(raw[:cut])
    msg.velocity = msg.velocity[:3]  # rclpy serializes it; the controller must not
    with pytest.raises(ValueError, match="position/velocity"):
        wire.parse_joint_state(serialize_message(msg))
    with pytest.raises(ValueError, match="not a JointState"):
        wire.parse_joint_state(b"\x00\x00" + raw[2:12])  # another encapsulation goes to rclpy, which fails


def test_torque_command_encodes_as_rclpy_does() -> None:
    enc = wire.Float64ArrayEncoder(7, "joints")
    tau = np.random.default_rng(3).normal(size=14)[::2]  # not contiguous
    raw = enc.encode(tau)
    msg = deserialize_message(raw, Float64MultiArray)
    np.testing.assert_array_equal(msg.data, tau)
    assert (msg.layout.dim[0].label, msg.layout.dim[0].size, msg.layout.dim[0].stride) == ("joints", 7, 7)
    reference = Float64MultiArray(data=tau.tolist())
    reference.layout.dim = msg.layout.dim
    assert raw == serialize_message(reference)
    with pytest.raises(ValueError, match="data: expected 7"):
        enc.encode(np.zeros(6))


def test_torque_commands_read_as_rclpy_wrote_them() -> None:
    rng = np.random.default_rng(4)
    for labels in ([], ["joints"], ["a", "joints_x"], ["x" * 5, "y", "z" * 9]):
        msg = Float64MultiArray(data=rng.normal(size=int(rng.integers(0, 9))).tolist())
        msg.layout.dim = [MultiArrayDimension(label=lab, size=3, stride=3) for lab in labels]
        msg.layout.data_offset = 2
        np.testing.assert_array_equal(wire.read_float64_array(serialize_message(msg)), msg.data)
    raw = serialize_message(Float64MultiArray(data=[1.0] * 7))
    with pytest.raises(ValueError, match="data"):
        wire.read_float64_array(raw[:-8])
    with pytest.raises(ValueError, match="not a Float64MultiArray"):
        wire.read_float64_array(b"\x00\x00" + raw[2:6])


def test_joint_state_encoder_writes_what_rclpy_writes() -> None:
    enc = wire.JointStateEncoder(IIWA)
    rng = np.random.default_rng(5)
    q, dq, tau = rng.normal(size=7), rng.normal(size=7), rng.normal(size=7)
    ref = JointState(name=IIWA, position=q.tolist(), velocity=dq.tolist(), effort=tau.tolist())
    ref.header.stamp.sec, ref.header.stamp.nanosec = 1_797_000_000, 123_456_789
    assert enc.encode(ref.header.stamp, q, dq, tau) == serialize_message(ref)
    with pytest.raises(ValueError, match="expected 7 values"):
        enc.encode(ref.header.stamp, q, dq, tau[:6])
