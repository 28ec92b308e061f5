"""Robot profiles: how one robot stack names its joints and topics, and what the controller must do for it.

A profile is a YAML file ``config/robot_profile_<name>.yaml`` (or any path), selected by the parameter
``robot_profile`` of every node and by ``eda-ros trial --ros --robot-profile``. Shipped:

- ``sim``: the PyBullet ``sim_bridge`` as it is by default (URDF joint names, velocity measured, our gravity
  compensation, the wrench estimated from measured joint torques);
- ``kuka_drivers``: kuka_sunrise_fri_driver (``joint_1..7``, no velocity, effort controller);
- ``lbr_fri_ros2_stack``: lbr_fri_ros2_stack under ``/lbr`` (``lbr_A1..A7``, ``LBRTorqueCommand``).

:func:`load_profile` validates every field (``ValueError`` naming it, e.g. ``kuka_drivers: state.velocity``).
ROS-free: the nodes, ``sim_bridge`` and the trial runner read the same object.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from eda_ros import yaml_numbers
from eda_ros.config_paths import config_dir, config_file

DEFAULT_PROFILE = "sim"
COMMAND_TYPES = ("std_msgs/Float64MultiArray", "lbr_fri_idl/LBRTorqueCommand")
VELOCITY_SOURCES = ("measured", "derived")
EXTERNAL_SOURCES = ("estimator", "joint_torque", "wrench")
# controller parameters a profile may cap: the profile's value is the largest the controller accepts from
# its parameters or an impedance message (0 there, "no limit", becomes the cap)
CAPPED_LIMITS = (
    "max_cartesian_velocity",
    "max_cartesian_angular_velocity",
    "max_control_force",
    "max_path_deviation",
    "torque_rate_limit",
)
_KEYS = {
    "name", "description", "namespace", "joint_names", "state", "command", "external",
    "robot_compensates_gravity", "control_period", "startup_checks", "limits", "fri_state",
}
FRI_STATE_TYPE = "lbr_fri_idl/LBRState"


@dataclass(frozen=True)
class StartupChecks:
    """What must hold before the controller commands.

    period_tolerance: |median state period / control_period - 1| allowed [-];
    period_samples: joint states whose stamps give that median [-];
    max_external_force / max_external_torque: |F|, |M| of the external wrench at activation [N, Nm]
    (0 = not checked: the source gives no wrench before commanding).
    """

    period_tolerance: float = 0.25
    period_samples: int = 50
    max_external_force: float = 0.0
    max_external_torque: float = 0.0


@dataclass(frozen=True)
class RobotProfile:
    """One robot stack's interfaces. Topic fields are relative to ``namespace`` unless they start with '/'.

    joint_names: the stack's names of the URDF joints 1..n, in URDF order; the torque command is sent in
    this order. velocity: ``measured`` (JointState.velocity filled) or ``derived`` (empty: a filtered
    finite difference of the positions, :class:`eda_ros.core.velocity.FilteredDifference`, cut-off
    ``velocity_cutoff_hz``). external: ``estimator`` (our estimate from measured torques on
    ``/eda/external_wrench``), ``joint_torque`` (a JointState whose effort is the robot's external joint
    torque estimate) or ``wrench`` (a WrenchStamped in the stack's frame ``external_frame``, which is the
    URDF's frame ``external_model_frame``, about that frame's origin); ``external_cutoff_hz`` low-passes
    the robot's joint-torque estimate before use (0 = as it comes). fri_state_topic: where the stack
    publishes ``lbr_fri_idl/LBRState`` ("" = none); commanding then needs FRI in COMMANDING_ACTIVE and its
    sample time within the period tolerance of ``control_period``. control_period [s].
    limits: caps on the controller's parameters (see ``CAPPED_LIMITS``; per-DOF lists X Y Z A B C).
    """

    name: str
    description: str
    namespace: str
    joint_names: tuple[str, ...]
    state_topic: str
    velocity: str
    velocity_cutoff_hz: float
    command_topic: str
    command_type: str
    external: str
    external_topic: str
    external_frame: str
    external_model_frame: str
    external_cutoff_hz: float
    robot_compensates_gravity: bool
    fri_state_topic: str
    control_period: float
    checks: StartupChecks
    limits: dict[str, Any] = field(default_factory=dict)

    def topic(self, name: str) -> str:
        """The full name of a profile topic (``namespace`` + ``/`` + ``name`` unless absolute)."""
        if name.startswith("/"):
            return name
        return f"/{self.namespace}/{name}" if self.namespace else f"/{name}"

    @property
    def derive_velocity(self) -> bool:
        """Whether the controller must derive joint velocity from positions."""
        return self.velocity == "derived"


def profile_path(name_or_path: str) -> Path:
    """The file of a profile: a shipped name (``sim``) or a path to a YAML file."""
    if name_or_path.endswith((".yaml", ".yml")) or "/" in name_or_path:
        path = Path(name_or_path).expanduser()
        if not path.is_file():
            raise ValueError(f"robot_profile: no such file {path}")
        return path
    try:
        return config_file(f"robot_profile_{name_or_path}.yaml")
    except FileNotFoundError:
        raise ValueError(
            f"robot_profile: unknown profile {name_or_path!r} (shipped: {', '.join(shipped_profiles())}; "
            "or a path to a YAML file)"
        ) from None


def shipped_profiles() -> list[str]:
    """Names of the profiles in the config directory."""
    return sorted(p.stem.removeprefix("robot_profile_") for p in config_dir().glob("robot_profile_*.yaml"))


def load_profile(name_or_path: str = DEFAULT_PROFILE) -> RobotProfile:
    """Load and validate a profile; ValueError names the profile and the field."""
    path = profile_path(name_or_path)
    try:
        data = yaml_numbers.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"robot_profile: {path} is not valid YAML: {exc}") from None
    return profile_from_dict(data, str(path))


def profile_from_dict(data: Any, where: str = "robot_profile") -> RobotProfile:
    """A validated profile from a mapping (the YAML's content)."""
    r = _Reader(data, where)
    unknown = sorted(set(r.data) - _KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown} (known: {sorted(_KEYS)})")
    name = r.string("name")
    where = name
    r.where = name
    joints = r.data.get("joint_names")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) and j for j in joints):
        raise ValueError(f"{name}: joint_names: expected a list of non-empty strings, got {joints!r}")
    if len(set(joints)) != len(joints):
        raise ValueError(f"{name}: joint_names: names must be unique, got {joints}")
    state = r.section("state", {"topic", "velocity", "velocity_cutoff_hz"})
    command = r.section("command", {"topic", "type"})
    external = r.section("external", {"source", "topic", "frame", "model_frame", "cutoff_hz"})
    checks = r.section("startup_checks", {"period_tolerance", "period_samples", "max_external_force",
                                          "max_external_torque"})
    limits = r.data.get("limits") or {}
    if not isinstance(limits, dict) or set(limits) - set(CAPPED_LIMITS):
        raise ValueError(f"{name}: limits: expected a mapping with keys from {list(CAPPED_LIMITS)}, "
                         f"got {limits!r}")
    for key, value in limits.items():
        values = value if isinstance(value, list) else [value]
        if not values or not all(_positive_number(v) for v in values):
            raise ValueError(f"{name}: limits.{key}: expected numbers > 0, got {value!r}")
    source = r.choice(external, "external.source", EXTERNAL_SOURCES)
    fri_state = r.section("fri_state", {"topic"}) if "fri_state" in r.data else {}
    namespace = r.string("namespace", allow_empty=True).strip("/")
    period = r.number(r.data, "control_period", 1e-4, 0.1)
    samples = r.number(checks, "startup_checks.period_samples", 3, 10000)
    if samples != int(samples):
        raise ValueError(f"{name}: startup_checks.period_samples: expected an integer, got {samples!r}")
    return RobotProfile(
        name=name,
        description=str(r.data.get("description", "")),
        namespace=namespace,
        joint_names=tuple(joints),
        state_topic=r.string_in(state, "state.topic"),
        velocity=r.choice(state, "state.velocity", VELOCITY_SOURCES),
        velocity_cutoff_hz=r.number(state, "state.velocity_cutoff_hz", 1.0, 0.5 / period),
        command_topic=r.string_in(command, "command.topic"),
        command_type=r.choice(command, "command.type", COMMAND_TYPES),
        external=source,
        external_topic=r.string_in(external, "external.topic"),
        external_frame=str(external.get("frame", "")),
        external_model_frame=str(external.get("model_frame", "")),
        external_cutoff_hz=r.number(external, "external.cutoff_hz", 0.0, 0.5 / period)
        if "cutoff_hz" in external else 0.0,
        robot_compensates_gravity=r.boolean("robot_compensates_gravity"),
        fri_state_topic=r.string_in(fri_state, "fri_state.topic") if fri_state else "",
        control_period=period,
        checks=StartupChecks(
            r.number(checks, "startup_checks.period_tolerance", 0.01, 1.0),
            int(samples),
            r.number(checks, "startup_checks.max_external_force", 0.0, 1000.0),
            r.number(checks, "startup_checks.max_external_torque", 0.0, 1000.0),
        ),
        limits=dict(limits),
    )


def _positive_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0


class _Reader:
    """Field access with messages ``<profile>: <field>: ...``."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a mapping of profile fields, got {type(data).__name__}")
        self.data: dict[str, Any] = data
        self.where = where

    def fail(self, key: str, what: str, got: Any) -> ValueError:
        return ValueError(f"{self.where}: {key}: {what}, got {got!r}")

    def string(self, key: str, allow_empty: bool = False) -> str:
        return self.string_in(self.data, key, allow_empty)

    def string_in(self, section: dict[str, Any], key: str, allow_empty: bool = False) -> str:
        value = section.get(key.rsplit(".", 1)[-1])
        if not isinstance(value, str) or (not value and not allow_empty):
            raise self.fail(key, "expected a non-empty string" if not allow_empty else "expected a string",
                            value)
        return value

    def choice(self, section: dict[str, Any], key: str, choices: tuple[str, ...]) -> str:
        value = section.get(key.rsplit(".", 1)[-1])
        if value not in choices:
            raise self.fail(key, f"must be one of {', '.join(choices)}", value)
        return str(value)

    def number(self, section: dict[str, Any], key: str, low: float, high: float) -> float:
        value = section.get(key.rsplit(".", 1)[-1])
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.fail(key, "expected a number", value)
        if not low <= value <= high:
            raise self.fail(key, f"must be in [{low:g}, {high:g}]", value)
        return float(value)

    def boolean(self, key: str) -> bool:
        value = self.data.get(key)
        if not isinstance(value, bool):
            raise self.fail(key, "expected true or false", value)
        return value

    def section(self, key: str, keys: set[str]) -> dict[str, Any]:
        value = self.data.get(key)
        if not isinstance(value, dict):
            raise self.fail(key, f"expected a mapping with {sorted(keys)}", value)
        unknown = sorted(set(value) - keys)
        if unknown:
            raise ValueError(f"{self.where}: {key}: unknown key(s) {unknown} (known: {sorted(keys)})")
        return value


def state_index(got: list[str], wanted: tuple[str, ...], profile: str) -> list[int]:
    """Index of each of ``wanted`` (the profile's joint names, URDF order) in a joint state's names
    ``got`` (any order, extra names ignored); ValueError listing the missing ones."""
    missing = [n for n in wanted if n not in got]
    if missing:
        raise ValueError(
            f"name: joint(s) {', '.join(missing)} of the robot profile {profile!r} missing from the joint "
            f"state (got {', '.join(got) or 'no names'})"
        )
    return [got.index(n) for n in wanted]


def controller_values(values: dict[str, Any], profile: RobotProfile) -> dict[str, Any]:
    """The controller's parameter values under ``profile``: gravity compensation unless the robot does it,
    the control rate of the profile, and every limit of ``CAPPED_LIMITS`` at most the profile's cap (0,
    "no limit", becomes the cap)."""
    out = dict(values)
    out["compensate_gravity"] = not profile.robot_compensates_gravity
    out["rate_hz"] = 1.0 / profile.control_period
    for key, cap in profile.limits.items():
        out[key] = cap_limit(key, values[key], cap)
    return out


#: the limits a campaign's profile must not lower below the sequence's: those whose reach stops the
#: motion (the controller freezes x0 at the measured pose), and the control force, which bounds the push
#: and how fast a position-controlled move follows x0 (a lagging START meets the path deviation)
CAMPAIGN_LIMITS = ("max_path_deviation", "max_cartesian_velocity", "max_cartesian_angular_velocity",
                   "max_control_force")


def _lowered(
    profile: RobotProfile, values: dict[str, Any], keys: tuple[str, ...]
) -> dict[str, tuple[Any, Any]]:
    """key -> (the value of ``values`` as floats, the profile's cap of it) for the caps among ``keys``
    that lower it (0 = no limit)."""
    out = {}
    for key in keys:
        if key in profile.limits:
            raw = values[key]
            value = [float(v) for v in raw] if isinstance(raw, list | tuple) else float(raw)
            capped = cap_limit(key, value, profile.limits[key])
            if capped != value:
                out[key] = (value, capped)
    return out


def caps_below(
    profile: RobotProfile, values: dict[str, Any], keys: tuple[str, ...] = CAMPAIGN_LIMITS
) -> list[str]:
    """The caps of ``profile`` among ``keys`` that lower the limits ``values`` holds (a controller
    config's, 0 = no limit), each as "limits.KEY caps VALUE at CAP"."""
    return [f"limits.{key} caps {value} at {capped}"
            for key, (value, capped) in _lowered(profile, values, keys).items()]


def raised_profile_text(name_or_path: str, values: dict[str, Any],
                        keys: tuple[str, ...] = CAMPAIGN_LIMITS) -> str:
    """The text of the profile's file with its caps among ``keys`` that lower ``values`` (a controller
    config's) raised to them, every other line (and comment) kept; each raised line says what it was."""
    raise_to = {key: value for key, (value, _) in _lowered(load_profile(name_or_path), values, keys).items()}
    out, in_limits = [], False
    for line in profile_path(name_or_path).read_text().splitlines():
        if re.match(r"^\S", line):
            in_limits = line.startswith("limits:")
        m = re.match(r"^(\s+)([a-z_]+):\s*([^#]*?)\s*(#.*)?$", line) if in_limits else None
        if m is not None and m.group(2) in raise_to:
            new = raise_to.pop(m.group(2))
            note = f"; {m.group(4)[1:].strip()}" if m.group(4) else ""
            line = f"{m.group(1)}{m.group(2)}: {new}  # raised for a campaign from {m.group(3)}{note}"
        out.append(line)
    if raise_to:
        raise ValueError(f"{name_or_path}: limits: could not find the line of {', '.join(raise_to)}")
    return "\n".join(out) + "\n"


def cap_limit(key: str, value: Any, cap: Any) -> Any:
    """``value`` (a number or a list, 0 = no limit) capped by ``cap`` (a number or a list of the same
    length); ValueError naming ``key`` for lists of different lengths."""
    if isinstance(value, list):
        caps = cap if isinstance(cap, list) else [cap] * len(value)
        if len(caps) != len(value):
            raise ValueError(f"limits.{key}: expected {len(value)} values, got {len(caps)}")
        return [float(c) if v <= 0.0 else min(float(v), float(c)) for v, c in zip(value, caps, strict=True)]
    return float(cap) if value <= 0.0 else min(float(value), float(cap))
