"""Read a trial bag back: per-topic counts, messages (deserialized with rclpy), metadata.

A complete bag (``metadata.yaml`` and an MCAP with summary) is read with ``rosbags.rosbag2.Reader``,
which also checks that the bag is what rosbag2 tools accept. A partial bag (recorder killed: no MCAP
summary, ``metadata.yaml`` without counts or missing) is recovered by streaming the MCAP records with
the ``mcap`` reader up to the last complete chunk.

Deserialization imports the message classes (rclpy); reading counts and metadata does not need them.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from eda_ros.recording.bag import SIDECAR
from eda_ros.recording.qos import QosProfile, profiles_from_yaml


@dataclass
class TopicInfo:
    """One recorded topic: type, offered QoS (from the MCAP channel), type hash, count [-]."""

    name: str
    msgtype: str
    offered_qos: list[QosProfile]
    type_hash: str
    channel_metadata: dict[str, str]
    count: int = 0


@dataclass
class TrialBag:
    """A bag read into memory. ``raw[topic]`` holds ``(t_ns, cdr_bytes)`` in log-time order."""

    path: Path
    topics: dict[str, TopicInfo]
    raw: dict[str, list[tuple[int, bytes]]]
    metadata: dict[str, Any] | None  # rosbag2_bagfile_information of metadata.yaml, None if missing
    sidecar: dict[str, Any] | None  # trial.json, None if missing
    complete: bool  # MCAP summary present (closed cleanly)
    reader: str  # "rosbags" or "mcap-recovery"
    rosbag2_record: str | None = None  # the MCAP "rosbag2" metadata record (serialized_metadata)
    _decoded: dict[str, list[tuple[int, Any]]] = field(default_factory=dict, repr=False)

    @property
    def counts(self) -> dict[str, int]:
        """Messages per topic [-]."""
        return {topic: len(items) for topic, items in self.raw.items()}

    @property
    def message_count(self) -> int:
        """Messages in total [-]."""
        return sum(len(items) for items in self.raw.values())

    @property
    def custom_data(self) -> dict[str, Any]:
        """``custom_data`` of metadata.yaml with the JSON values decoded (empty if unavailable)."""
        raw = (self.metadata or {}).get("custom_data") or {}
        decoded: dict[str, Any] = {}
        for key, value in raw.items():
            try:
                decoded[key] = json.loads(value)
            except (TypeError, ValueError):
                decoded[key] = value
        return decoded

    @property
    def result(self) -> dict[str, Any] | None:
        """The trial result (sidecar first, then custom_data), or None."""
        if self.sidecar and self.sidecar.get("result") is not None:
            return dict(self.sidecar["result"])
        value = self.custom_data.get("result")
        return dict(value) if isinstance(value, dict) else None

    @property
    def start_ns(self) -> int | None:
        """Earliest log time [ns], None for an empty bag."""
        times = [items[0][0] for items in self.raw.values() if items]
        return min(times) if times else None

    @property
    def end_ns(self) -> int | None:
        """Latest log time [ns], None for an empty bag."""
        times = [items[-1][0] for items in self.raw.values() if items]
        return max(times) if times else None

    def messages(self, topic: str) -> list[tuple[int, Any]]:
        """``(t_ns, rclpy message)`` of ``topic`` (empty if not recorded); deserialized once, cached."""
        if topic not in self._decoded:
            if topic not in self.raw:
                return []
            from rclpy.serialization import deserialize_message

            cls = message_class(self.topics[topic].msgtype)
            self._decoded[topic] = [(t, deserialize_message(data, cls)) for t, data in self.raw[topic]]
        return self._decoded[topic]

    def __iter__(self) -> Iterator[str]:
        return iter(self.raw)


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type`` (imported from ``pkg.msg``)."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise ValueError(f"msgtype: expected 'pkg/msg/Type', got {msgtype!r}")
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"msgtype: {msgtype!r} cannot be imported: {exc}") from exc


def find_mcap(path: Path) -> Path:
    """The MCAP file of bag directory ``path`` (or ``path`` itself if it is a file)."""
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"{path}: no .mcap file (not a bag directory)")
    return files[0]


def read_bag(path: str | Path) -> TrialBag:
    """Read a bag directory (or a bare ``.mcap``), complete or partial. Raises FileNotFoundError."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such bag")
    bag_dir = path if path.is_dir() else path.parent
    metadata = _load_metadata(bag_dir)
    sidecar = _load_json(bag_dir / SIDECAR)
    mcap_path = find_mcap(path)
    if metadata is not None and path.is_dir():
        try:
            return _read_rosbags(path, mcap_path, metadata, sidecar)
        except Exception:  # noqa: BLE001 (any failure of the strict reader -> recovery below)
            pass
    return _recover(path, mcap_path, metadata, sidecar)


def _load_metadata(bag_dir: Path) -> dict[str, Any] | None:
    meta_path = bag_dir / "metadata.yaml"
    if not meta_path.is_file():
        return None
    try:
        data = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None
    if not isinstance(data, dict):
        return None
    info = data.get("rosbag2_bagfile_information")
    return dict(info) if isinstance(info, dict) else None


def _load_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return dict(data) if isinstance(data, dict) else None


def _read_rosbags(
    path: Path, mcap_path: Path, metadata: dict[str, Any], sidecar: dict[str, Any] | None
) -> TrialBag:
    from rosbags.rosbag2 import Reader

    topics: dict[str, TopicInfo] = {}
    raw: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(path) as reader:
        channel_meta = _channel_metadata(mcap_path)
        for conn in reader.connections:
            meta = channel_meta.get(conn.topic, {})
            topics[conn.topic] = TopicInfo(
                conn.topic, conn.msgtype, profiles_from_yaml(meta.get("offered_qos_profiles", "")),
                meta.get("topic_type_hash", conn.digest), meta,
            )
            raw[conn.topic] = []
        for conn, t_ns, data in reader.messages():
            raw[conn.topic].append((t_ns, bytes(data)))
    for topic, items in raw.items():
        topics[topic].count = len(items)
    record = _rosbag2_record(mcap_path)
    return TrialBag(path, topics, raw, metadata, sidecar, True, "rosbags", record)


def _channel_metadata(mcap_path: Path) -> dict[str, dict[str, str]]:
    """Channel metadata per topic from the MCAP summary."""
    from mcap.reader import make_reader

    with mcap_path.open("rb") as handle:
        summary = make_reader(handle).get_summary()
    if summary is None:
        return {}
    return {ch.topic: dict(ch.metadata) for ch in summary.channels.values()}


def _rosbag2_record(mcap_path: Path) -> str | None:
    from mcap.reader import make_reader

    with mcap_path.open("rb") as handle:
        for record in make_reader(handle).iter_metadata():
            if record.name == "rosbag2":
                return str(record.metadata.get("serialized_metadata", ""))
    return None


def _recover(
    path: Path, mcap_path: Path, metadata: dict[str, Any] | None, sidecar: dict[str, Any] | None
) -> TrialBag:
    """Stream the MCAP records up to the first damaged one (a killed recorder's last open chunk)."""
    from mcap.records import Channel, DataEnd, Footer, Message, Schema
    from mcap.records import Metadata as McapMetadata
    from mcap.stream_reader import StreamReader

    schemas: dict[int, str] = {}
    channels: dict[int, TopicInfo] = {}
    raw: dict[str, list[tuple[int, bytes]]] = {}
    complete = False
    record_text: str | None = None
    with mcap_path.open("rb") as handle:
        try:
            for record in StreamReader(handle, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    if record.id not in channels:
                        meta = dict(record.metadata)
                        channels[record.id] = TopicInfo(
                            record.topic, schemas.get(record.schema_id, ""),
                            profiles_from_yaml(meta.get("offered_qos_profiles", "")),
                            meta.get("topic_type_hash", ""), meta,
                        )
                        raw.setdefault(record.topic, [])
                elif isinstance(record, Message):
                    info = channels.get(record.channel_id)
                    if info is not None:
                        raw[info.name].append((record.log_time, bytes(record.data)))
                elif isinstance(record, McapMetadata) and record.name == "rosbag2":
                    record_text = record.metadata.get("serialized_metadata")
                elif isinstance(record, DataEnd | Footer):
                    complete = complete or isinstance(record, Footer)
        except Exception:  # noqa: BLE001 (truncated or damaged tail: keep what was read)
            pass
    topics = {info.name: info for info in channels.values()}
    for topic, items in raw.items():
        items.sort(key=lambda item: item[0])
        topics[topic].count = len(items)
    return TrialBag(path, topics, raw, metadata, sidecar, complete, "mcap-recovery", record_text)
