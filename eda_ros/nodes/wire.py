"""The two messages of the 1 kHz path in their serialized form (CDR, as rmw_fastrtps puts them on the wire).

``sensor_msgs/JointState`` and ``std_msgs/Float64MultiArray`` cost about 15 and 4 us each way warm through
rclpy's message conversion, and several times that on cold caches. The realtime controller reads the joint
positions and velocities straight from the serialized bytes and writes the command as a fixed prefix plus
the seven doubles; the bridge reads the command and writes the state the same way. Only little-endian
plain CDR (XCDR1, what Fast DDS sends on x86 and ARM) is read here; anything else goes through
``rclpy.serialization``. The tests check all of it against rclpy's own serialization.

Layout: a 4-byte encapsulation header, then the payload, in which every primitive is aligned to its
size counted from the payload's start; strings are a uint32 length (with the NUL) and the bytes;
sequences a uint32 count and the elements.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from numpy.typing import NDArray
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

CDR_LE = b"\x00\x01"  # encapsulation kind of plain little-endian CDR (XCDR1)
_HEADER = 4  # [bytes] encapsulation header before the payload
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


@dataclass(frozen=True)
class WireJointState:
    """What the controller needs of a JointState: stamp [s], the serialized name sequence (compare it to
    skip decoding), the names when decoded, position [rad] and velocity [rad/s] as read (not yet checked
    for finiteness; position has one value per name, velocity one per name or none)."""

    stamp: float
    names_key: bytes
    names: list[str] | None
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]

    def decoded_names(self) -> list[str]:
        """The joint names (decoded from ``names_key`` when the fast path skipped them)."""
        return self.names if self.names is not None else _decode_names(self.names_key)


def _u32(buf: bytes, offset: int, field: str) -> int:
    if offset + 4 > len(buf):
        raise ValueError(f"{field}: message truncated at byte {offset} of {len(buf)}")
    return int(_U32.unpack_from(buf, offset)[0])


def _align(offset: int, size: int) -> int:
    """``offset`` (from the buffer start) moved up to a multiple of ``size`` counted from the payload."""
    rel = offset - _HEADER
    return _HEADER + (rel + size - 1) // size * size


def _skip_string(buf: bytes, offset: int, field: str) -> int:
    offset = _align(offset, 4)
    n = _u32(buf, offset, field)
    end = offset + 4 + n
    if n == 0 or end > len(buf) or buf[end - 1] != 0:
        raise ValueError(f"{field}: malformed string at byte {offset}")
    return end


def _doubles(buf: bytes, offset: int, field: str) -> tuple[NDArray[np.float64], int]:
    offset = _align(offset, 4)
    n = _u32(buf, offset, field)
    start = _align(offset + 4, 8) if n else offset + 4
    end = start + 8 * n
    if end > len(buf):
        raise ValueError(f"{field}: {n} values do not fit in the message")
    return np.frombuffer(buf, dtype="<f8", count=n, offset=start), end


def _decode_names(key: bytes) -> list[str]:
    """The name sequence serialized at the start of ``key`` (count, then strings) as a list."""
    n = int(_U32.unpack_from(key, 0)[0])
    names, o = [], 4
    for _ in range(n):
        o = (o + 3) // 4 * 4
        length = int(_U32.unpack_from(key, o)[0])
        names.append(key[o + 4:o + 3 + length].decode("utf-8"))
        o += 4 + length
    return names


def parse_joint_state(buf: bytes, known_names: bytes = b"") -> WireJointState:
    """Read a serialized JointState; ValueError naming the field if it is malformed.

    ``known_names``: the ``names_key`` of an earlier message; when this one carries the same bytes there,
    its names are not walked again. Non-CDR_LE encodings are deserialized by rclpy (names decoded then).
    """
    if buf[:2] != CDR_LE:
        try:
            msg = deserialize_message(buf, JointState)
        except Exception as exc:  # noqa: BLE001 - rclpy raises its own error types for a bad buffer
            raise ValueError(f"not a JointState: {exc}") from None
        return WireJointState(
            msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
            b"",
            list(msg.name),
            np.asarray(msg.position, dtype=np.float64),
            np.asarray(msg.velocity, dtype=np.float64),
        )
    if len(buf) < _HEADER + 12:
        raise ValueError("header: message truncated")
    sec, nanosec = _STAMP.unpack_from(buf, _HEADER)
    o = _skip_string(buf, _HEADER + 8, "header.frame_id")
    names_start = _align(o, 4)
    count = _u32(buf, names_start, "name")
    if known_names and buf.startswith(known_names, names_start):
        o = names_start + len(known_names)
    else:
        o = names_start + 4
        for i in range(count):
            o = _skip_string(buf, o, f"name[{i}]")
    # the key starts at a 4-aligned offset, so _decode_names can align within it
    key = buf[names_start:o]
    position, o = _doubles(buf, o, "position")
    velocity, _ = _doubles(buf, o, "velocity")
    if position.size != count or velocity.size not in (0, count):
        raise ValueError("position/velocity: must have one value per name (velocity may be empty)")
    return WireJointState(sec + 1e-9 * nanosec, key, None, position, velocity)


class Float64ArrayEncoder:
    """Serialized ``Float64MultiArray`` with one dimension ``label`` of ``size`` values: a prefix made once
    by rclpy, then the doubles (little-endian, 8-aligned in the payload)."""

    def __init__(self, size: int, label: str) -> None:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=size)]
        msg.data = [0.0] * size
        raw = serialize_message(msg)
        if raw[:2] != CDR_LE or len(raw) < 8 * size:
            raise RuntimeError("Float64MultiArray: the middleware does not serialize to little-endian CDR")
        self._prefix = raw[: len(raw) - 8 * size]
        self.size = size
        if self.encode(np.zeros(size)) != raw:
            raise RuntimeError("Float64MultiArray: unexpected serialized layout")

    def encode(self, values: NDArray[np.float64]) -> bytes:
        """The message carrying ``values`` ((size,) float64); ValueError for another length."""
        data = np.ascontiguousarray(values, dtype="<f8")
        if data.shape != (self.size,):
            raise ValueError(f"data: expected {self.size} values, got shape {data.shape}")
        return self._prefix + data.tobytes()


def read_float64_array(buf: bytes) -> NDArray[np.float64]:
    """The ``data`` of a serialized Float64MultiArray (layout skipped); ValueError if malformed."""
    if buf[:2] != CDR_LE:
        try:
            return np.asarray(deserialize_message(buf, Float64MultiArray).data, dtype=np.float64)
        except Exception as exc:  # noqa: BLE001 - rclpy raises its own error types for a bad buffer
            raise ValueError(f"not a Float64MultiArray: {exc}") from None
    dims = _u32(buf, _HEADER, "layout.dim")
    o = _HEADER + 4
    for i in range(dims):
        o = _skip_string(buf, o, f"layout.dim[{i}].label")
        o = _align(o, 4) + 8  # size, stride
    o = _align(o, 4) + 4  # data_offset
    data, _ = _doubles(buf, o, "data")
    return data


class JointStateEncoder:
    """Serialized ``JointState`` with fixed ``names`` and an empty frame_id: a template made by rclpy; the
    stamp and the position, velocity and effort (one each per name) are written into a copy. Without
    ``velocity`` the velocity sequence is empty (as kuka_drivers publishes it) and ``encode`` ignores it."""

    def __init__(self, names: list[str], velocity: bool = True) -> None:
        n = len(names)
        nv = n if velocity else 0
        msg = JointState(name=list(names), position=[0.0] * n, velocity=[0.0] * nv, effort=[0.0] * n)
        raw = serialize_message(msg)
        if raw[:2] != CDR_LE:
            raise RuntimeError("JointState: the middleware does not serialize to little-endian CDR")
        o = _skip_string(raw, _HEADER + 8, "header.frame_id")
        o = _align(o, 4) + 4
        for i in range(n):
            o = _skip_string(raw, o, f"name[{i}]")
        self._offsets = []
        for field in ("position", "velocity", "effort"):
            values, end = _doubles(raw, o, field)
            self._offsets.append(end - 8 * values.size)
            o = end
        self._template = raw
        self.size = n
        self._fields = (0, 1, 2) if velocity else (0, 2)
        check = JointState(name=list(names), position=[1.0] * n, velocity=[2.0] * nv, effort=[3.0] * n)
        check.header.stamp.sec, check.header.stamp.nanosec = 5, 6
        ones = np.ones(n)
        if self.encode(check.header.stamp, ones, 2.0 * ones, 3.0 * ones) != serialize_message(check):
            raise RuntimeError("JointState: unexpected serialized layout")

    def encode(
        self, stamp: Time, position: NDArray[np.float64], velocity: NDArray[np.float64],
        effort: NDArray[np.float64],
    ) -> bytes:
        """The message at ``stamp`` with the three (size,) arrays [rad, rad/s, Nm]."""
        buf = bytearray(self._template)
        _STAMP.pack_into(buf, _HEADER, stamp.sec, stamp.nanosec)
        n = self.size
        arrays = (position, velocity, effort)
        for i in self._fields:
            off, values = self._offsets[i], arrays[i]
            data = np.ascontiguousarray(values, dtype="<f8")
            if data.shape != (n,):
                raise ValueError(f"JointState: expected {n} values per field, got shape {data.shape}")
            buf[off:off + 8 * n] = data.tobytes()
        return bytes(buf)
