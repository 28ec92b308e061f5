"""One rosbag2 (Jazzy layout, metadata version 9, MCAP storage) per trial.

Layout of a bag directory ``<dir>/``, as ``ros2 bag record -s mcap`` on Jazzy writes it, plus a sidecar:

* ``<dir>_0.mcap``: profile ``ros2``; one schema per type (``ros2msg`` definition from the installed
  ``.msg`` files), one channel per topic with metadata ``offered_qos_profiles`` (YAML string, Jazzy
  format) and ``topic_type_hash`` (RIHS01), CDR messages with log time = receive time [ns], and at close
  the ``rosbag2`` metadata record plus the MCAP summary.
* ``metadata.yaml``: written at open (no counts yet, ``custom_data`` already there), rewritten when a
  topic is added and at close (counts, duration, result).
* ``trial.json``: the trial metadata, result, counts, package version and git revision.

Why not ``rosbags.rosbag2.Writer``: its MCAP channel metadata lacks the offered QoS that Jazzy reads
from there, its chunk size is fixed (1 MiB) and its file is not flushed per chunk, so a killed recorder
loses an unbounded tail. Here the ``mcap`` writer is used directly: a chunk is closed and handed to the
OS when it reaches ``chunk_size`` bytes or ``flush_period`` seconds, so SIGKILL loses at most that.

Serializing rclpy message objects needs rclpy (imported when first needed); bytes are written as given.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata as importlib_metadata
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from eda_ros.recording.qos import RELIABLE, SENSOR_DATA, QosProfile, profiles_to_list, profiles_to_yaml
from eda_ros.recording.types import TypeRegistry, msgtype_of, normalize

METADATA_VERSION = 9
MIN_FREE_BYTES = 50 * 1024 * 1024  # [B] refuse to open a bag with less free space than this
SIDECAR = "trial.json"
RESERVED_KEYS = ("package_version", "git_revision", "result")

# Offered QoS of the eda_ros publishers (sim_bridge/node.py, eda_ros/nodes/*.py), used when a topic is
# written without profiles (in-process trials), so in-process and --ros bags agree. Others: RELIABLE.
_SEQUENCER = QosProfile(depth=50)  # primitive_sequencer's command and result publishers
_LATCHED = QosProfile(depth=1, durability="transient_local")  # trial_visualizer's once-per-trial topics
DEFAULT_TOPIC_QOS: dict[str, QosProfile] = {
    "/joint_states": SENSOR_DATA,
    "/eda/submovement": _SEQUENCER,
    "/eda/oscillation": _SEQUENCER,
    "/eda/impedance": _SEQUENCER,
    "/eda/cancel": _SEQUENCER,
    "/eda/trial_result": _SEQUENCER,
    "/robot_description": _LATCHED,
    "/tf_static": _LATCHED,
    "/eda/visual/fixture": _LATCHED,
}


class RecordingError(RuntimeError):
    """A bag cannot be opened or written (unwritable directory, disk full, ...)."""


@dataclass
class _Topic:
    channel_id: int
    msgtype: str
    type_hash: str
    qos: list[QosProfile]
    count: int = 0


class _FlushingStream:
    """File wrapper for the MCAP writer: every write reaches the OS at once (survives SIGKILL)."""

    def __init__(self, handle: IO[bytes]) -> None:
        self._handle = handle

    def write(self, data: bytes) -> int:
        written = self._handle.write(data)
        self._handle.flush()
        return written

    def tell(self) -> int:
        return self._handle.tell()

    def flush(self) -> None:
        self._handle.flush()


def check_bag_target(path: Path, min_free_bytes: int = MIN_FREE_BYTES) -> None:
    """RecordingError unless a bag can be created at ``path``: it must not exist, its nearest existing
    parent must be a writable directory with ``min_free_bytes`` [B] free."""
    if path.exists():
        raise RecordingError(f"cannot create bag {path}: it exists already (not overwriting)")
    existing = path.parent
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise RecordingError(f"cannot create bag {path}: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise RecordingError(f"cannot create bag {path}: directory {existing} is not writable")
    free = shutil.disk_usage(existing).free
    if free < min_free_bytes:
        raise RecordingError(
            f"cannot create bag {path}: only {free / 2**20:.1f} MiB free on the file system of "
            f"{existing}, need at least {min_free_bytes / 2**20:.1f} MiB"
        )


def bag_dir(output_dir: str | os.PathLike[str], trial_id: str) -> Path:
    """``output_dir/<trial_id>`` with characters outside ``[A-Za-z0-9._-]`` replaced by ``_``."""
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", trial_id).strip(".") or "trial"
    return Path(output_dir) / safe


@lru_cache(maxsize=1)
def package_version() -> str:
    """Installed version of the eda_ros distribution, or "unknown"."""
    try:
        return importlib_metadata.version("eda_ros")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


@lru_cache(maxsize=1)
def git_revision() -> str:
    """``git rev-parse HEAD`` of the checkout holding this module (``-dirty`` if modified), else "unknown"."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5.0
        )
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "--", "."],
            capture_output=True, text=True, timeout=5.0,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev.stdout.strip() + ("-dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")


class TrialBagWriter:
    """Writes one trial into a new bag directory ``path``. Not thread-safe: use from one thread.

    ``trial_metadata`` (shape, offsets, parameters, ...; JSON-serializable values) goes into
    ``metadata.yaml`` ``custom_data`` (each value JSON-encoded) and into ``trial.json``.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        trial_metadata: Mapping[str, Any],
        *,
        chunk_size: int = 256 * 1024,
        flush_period: float = 0.5,
        compression: str = "zstd",
        min_free_bytes: int = MIN_FREE_BYTES,
        registry: TypeRegistry | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """Create the bag directory and files; raises RecordingError if that is impossible.

        ``chunk_size`` [B] and ``flush_period`` [s] bound what a SIGKILL can lose; ``compression`` is
        "zstd", "lz4" or "none" (per chunk).
        """
        self.path = Path(path)
        for key in RESERVED_KEYS:
            if key in trial_metadata:
                raise ValueError(f"trial_metadata: key {key!r} is reserved (use set_result for the result)")
        try:
            self.trial_metadata: dict[str, Any] = json.loads(json.dumps(dict(trial_metadata)))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"trial_metadata: not JSON-serializable: {exc}") from exc
        if chunk_size <= 0 or flush_period <= 0:
            raise ValueError(f"chunk_size/flush_period: must be > 0, got {chunk_size}, {flush_period}")
        compressions = {
            "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE
        }
        if compression not in compressions:
            raise ValueError(f"compression: expected one of {sorted(compressions)}, got {compression!r}")
        self.registry = registry or TypeRegistry()
        self.result: dict[str, Any] | None = None
        self.closed = False
        self._clock = clock
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._flush_period = flush_period
        check_bag_target(self.path, min_free_bytes)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        try:
            self.path.mkdir(parents=True)
            self._file: IO[bytes] = open(self.mcap_path, "xb")  # noqa: SIM115 (closed in close())
        except OSError as exc:
            raise RecordingError(f"cannot create bag {self.path}: {exc.strerror or exc}") from exc
        self._writer = McapWriter(
            _FlushingStream(self._file),  # type: ignore[arg-type]
            chunk_size=chunk_size,
            compression=compressions[compression],
        )
        self._guard(lambda: self._writer.start(profile="ros2", library=f"eda_ros {package_version()} (mcap)"))
        self._last_flush = self._clock()
        self._write_metadata_files()

    # ----- writing
    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[QosProfile] | None = None) -> None:
        """Register ``topic`` (``pkg/msg/Type``) with the profiles its publishers offer.

        ``offered_qos=None`` uses ``DEFAULT_TOPIC_QOS`` (reliable, depth 10, for unlisted topics).
        Registering a topic again with the same type is a no-op; another type raises ValueError.
        """
        msgtype = normalize(msgtype)
        known = self._topics.get(topic)
        if known is not None:
            if known.msgtype != msgtype:
                raise ValueError(f"topic {topic!r}: registered as {known.msgtype}, written as {msgtype}")
            return
        self._require_open()
        qos = list(offered_qos) if offered_qos is not None else [DEFAULT_TOPIC_QOS.get(topic, RELIABLE)]
        type_hash = self.registry.type_hash(msgtype)
        if msgtype not in self._schemas:
            definition = self.registry.definition(msgtype)
            self._schemas[msgtype] = self._guard(
                lambda: self._writer.register_schema(msgtype, "ros2msg", definition.encode())
            )
        channel_metadata = {"offered_qos_profiles": profiles_to_yaml(qos), "topic_type_hash": type_hash}
        channel_id = self._guard(
            lambda: self._writer.register_channel(topic, "cdr", self._schemas[msgtype], channel_metadata)
        )
        self._topics[topic] = _Topic(channel_id, msgtype, type_hash, qos)
        self._write_metadata_files()

    def write(self, topic: str, msgtype: str | None, message: Any, t_ns: int) -> None:
        """Write one message received at ``t_ns`` [ns].

        ``message`` is an rclpy message object (serialized with ``rclpy.serialization``) or its CDR
        bytes. ``msgtype`` may be None for message objects (taken from the class).
        """
        if isinstance(message, bytes | bytearray | memoryview):
            if msgtype is None:
                raise ValueError(f"topic {topic!r}: msgtype is required for serialized bytes")
            data = bytes(message)
        else:
            from rclpy.serialization import serialize_message

            msgtype = msgtype or msgtype_of(message)
            data = serialize_message(message)
        assert msgtype is not None
        if topic not in self._topics:
            self.add_topic(topic, msgtype)
        entry = self._topics[topic]
        self._require_open()
        t_ns = int(t_ns)
        self._guard(lambda: self._writer.add_message(entry.channel_id, t_ns, data, t_ns))
        entry.count += 1
        self._start_ns = t_ns if self._start_ns is None else min(self._start_ns, t_ns)
        self._end_ns = max(self._end_ns, t_ns)
        # the mcap writer closes a chunk by itself at chunk_size; this bounds the time a chunk stays open
        if self._clock() - self._last_flush >= self._flush_period:
            self.flush()

    def flush(self) -> None:
        """Close the current chunk and hand it to the OS (readable after a crash from then on)."""
        self._require_open()
        self._guard(self._writer.flush)
        self._last_flush = self._clock()

    def flush_if_due(self) -> None:
        """:meth:`flush` if the flush period has passed since the last one: call it from a timer, so the
        last messages before a quiet spell are on disk within the period too."""
        if not self.closed and self._clock() - self._last_flush >= self._flush_period:
            self.flush()

    def set_result(self, result: Mapping[str, Any]) -> None:
        """Set the trial result (JSON-serializable); written at ``close``."""
        try:
            self.result = json.loads(json.dumps(dict(result)))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"result: not JSON-serializable: {exc}") from exc

    def close(self) -> Path:
        """Finish the MCAP (summary, rosbag2 metadata record), rewrite metadata.yaml and trial.json."""
        if self.closed:
            return self.path
        info = self._bag_info()
        try:
            self._writer.add_metadata("rosbag2", {"serialized_metadata": _dump_yaml(info)})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            raise RecordingError(f"bag {self.path}: write failed: {exc.strerror or exc}") from exc
        finally:
            self._file.close()
            self.closed = True
        self._write_metadata_files()
        return self.path

    def abort(self) -> None:
        """Close the file without a summary (as a crash would); metadata files keep their last state."""
        if not self.closed:
            self._file.close()
            self.closed = True

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic [-]."""
        return {topic: entry.count for topic, entry in self._topics.items()}

    @property
    def message_count(self) -> int:
        """Messages written in total [-]."""
        return sum(entry.count for entry in self._topics.values())

    def __enter__(self) -> TrialBagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # ----- internals
    def _require_open(self) -> None:
        if self.closed:
            raise RecordingError(f"bag {self.path} is closed")

    def _guard(self, action: Callable[[], Any]) -> Any:
        """Run a writer action; a failing write (disk full, ...) becomes a RecordingError."""
        try:
            return action()
        except OSError as exc:
            raise RecordingError(f"bag {self.path}: write failed: {exc.strerror or exc}") from exc

    def custom_data(self) -> dict[str, str]:
        """``custom_data`` of metadata.yaml: every trial metadata value, version, revision, result (JSON)."""
        data = {key: json.dumps(value) for key, value in self.trial_metadata.items()}
        data["package_version"] = json.dumps(package_version())
        data["git_revision"] = json.dumps(git_revision())
        data["result"] = json.dumps(self.result)
        return data

    def _bag_info(self) -> dict[str, Any]:
        start = self._start_ns or 0
        duration = self._end_ns - start if self._start_ns is not None else 0
        count = self.message_count
        name = self.mcap_path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": topic,
                        "type": entry.msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": profiles_to_list(entry.qos),
                        "type_description_hash": entry.type_hash,
                    },
                    "message_count": entry.count,
                }
                for topic, entry in self._topics.items()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": self.custom_data(),
            "ros_distro": "jazzy",
        }

    def _write_metadata_files(self) -> None:
        info = self._bag_info()
        sidecar = {
            "trial_id": self.trial_metadata.get("trial_id", self.path.name),
            "metadata": self.trial_metadata,
            "result": self.result,
            "complete": self.closed,
            "package_version": package_version(),
            "git_revision": git_revision(),
            "bag_file": self.mcap_path.name,
            "starting_time_ns": info["starting_time"]["nanoseconds_since_epoch"],
            "duration_ns": info["duration"]["nanoseconds"],
            "message_count": info["message_count"],
            "topics": {topic: {"type": e.msgtype, "count": e.count} for topic, e in self._topics.items()},
        }
        try:
            _atomic_write(self.path / "metadata.yaml", _dump_yaml({"rosbag2_bagfile_information": info}))
            _atomic_write(self.path / SIDECAR, json.dumps(sidecar, indent=2) + "\n")
        except OSError as exc:
            raise RecordingError(f"bag {self.path}: cannot write metadata: {exc.strerror or exc}") from exc


def _dump_yaml(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
