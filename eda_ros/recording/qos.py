"""QoS profiles as rosbag2 Jazzy stores them (metadata version 9), without importing rclpy.

rosbag2 Jazzy writes ``offered_qos_profiles`` twice: in ``metadata.yaml`` as a YAML list of mappings, and
in the MCAP channel metadata under the key ``offered_qos_profiles`` as a YAML string of that same list.
Policies are lower-case names (``keep_last``, ``best_effort``, ...), durations ``{sec, nsec}``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

# rmw's "infinite" duration [ns]; what DDS reports for unset deadline/lifespan/lease
DURATION_INFINITE_NS = 9223372036854775807


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile. Policy names are rmw's lower-case strings; durations in [ns]."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The mapping rosbag2 Jazzy writes for one profile (metadata version 9)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> QosProfile:
        """Inverse of ``to_dict`` (accepts what rosbag2 Jazzy writes)."""
        return cls(
            history=str(data.get("history", "unknown")),
            depth=int(data.get("depth", 0)),
            reliability=str(data.get("reliability", "unknown")),
            durability=str(data.get("durability", "unknown")),
            deadline_ns=_nanoseconds(data.get("deadline")),
            lifespan_ns=_nanoseconds(data.get("lifespan")),
            liveliness=str(data.get("liveliness", "unknown")),
            liveliness_lease_duration_ns=_nanoseconds(data.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(data.get("avoid_ros_namespace_conventions", False)),
        )

    @classmethod
    def from_rclpy(cls, qos: Any) -> QosProfile:
        """From an ``rclpy.qos.QoSProfile`` (duck-typed: no rclpy import here)."""
        return cls(
            history=_policy_name(qos.history),
            depth=int(qos.depth),
            reliability=_policy_name(qos.reliability),
            durability=_policy_name(qos.durability),
            deadline_ns=_duration_ns(qos.deadline),
            lifespan_ns=_duration_ns(qos.lifespan),
            liveliness=_policy_name(qos.liveliness),
            liveliness_lease_duration_ns=_duration_ns(qos.liveliness_lease_duration),
            avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
        )


# What the eda_ros publishers offer: high-rate state streams are sensor data (best effort, depth 5),
# commands and events are reliable (depth 10). Used when no live publisher info is available
# (in-process trials) and to pick the recorder's subscription QoS.
SENSOR_DATA = QosProfile(reliability="best_effort", depth=5)
RELIABLE = QosProfile()
CLOCK = QosProfile(reliability="best_effort", depth=1)


def profiles_to_list(profiles: Iterable[QosProfile]) -> list[dict[str, Any]]:
    """metadata.yaml form: a list of mappings."""
    return [p.to_dict() for p in profiles]


def profiles_to_yaml(profiles: Sequence[QosProfile]) -> str:
    """MCAP channel metadata form: the YAML text of the list (empty string for no profiles)."""
    if not profiles:
        return ""
    return yaml.safe_dump(profiles_to_list(profiles), sort_keys=False, default_flow_style=False).strip()


def profiles_from_yaml(text: str | list[dict[str, Any]] | None) -> list[QosProfile]:
    """Parse either form (YAML string or already-parsed list); empty for none."""
    if not text:
        return []
    data = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(data, list):
        raise ValueError(f"offered_qos_profiles: expected a list, got {data!r}")
    return [QosProfile.from_dict(item) for item in data]


def _duration(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _nanoseconds(value: Any) -> int:
    if not isinstance(value, dict):
        return DURATION_INFINITE_NS
    return int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))


def _policy_name(policy: Any) -> str:
    name = getattr(policy, "name", None)
    return str(name).lower() if name is not None else str(policy).lower()


def _duration_ns(duration: Any) -> int:
    return int(getattr(duration, "nanoseconds", duration))
