"""One validated parameter schema per component, shared by the ROS node, the CLI and the YAML loader.

A component declares its parameters once, as a frozen :class:`Config` dataclass whose fields are made by
:func:`param` (default, description, unit, range, length, choices; the type comes from the annotation).
From that declaration come its :class:`Schema` (``Config.schema()``: checks mappings such as YAML files,
ROS parameters and ``--set key=value`` overrides), the typed object the code reads by attribute, the ROS
parameter declarations (``eda_ros.nodes.ros_params``) and the markdown table of the docs
(:meth:`Schema.markdown`). Every error is a ``ValueError`` naming the key; unknown keys are errors too.
This module imports nothing of eda_ros: every layer may use it.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Self

import yaml

from eda_ros import yaml_numbers


@dataclass(frozen=True)
class Param:
    """One parameter. ``kind`` is one of float, int, bool, str, float_list, str_list."""

    name: str
    kind: str
    default: Any
    doc: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    length: int | None = None
    choices: tuple[str, ...] | None = None

    def validate(self, value: Any) -> Any:
        """The checked, normalised value (float, int, bool, str, list of float or list of str)."""
        if self.kind == "float":
            return self._number(self.name, value)
        if self.kind == "int":
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or int(value) != value
            ):
                raise ValueError(f"{self.name}: expected an integer, got {value!r}")
            return int(self._number(self.name, value))
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{self.name}: expected true or false, got {value!r}")
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise ValueError(f"{self.name}: expected a string, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise ValueError(f"{self.name}: must be one of {', '.join(self.choices)}; got {value!r}")
            return value
        if self.kind in ("float_list", "str_list"):
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise ValueError(f"{self.name}: expected a list, got {value!r}")
            items = list(value)
            if self.length is not None and len(items) != self.length:
                raise ValueError(f"{self.name}: expected {self.length} values, got {len(items)}")
            if self.kind == "str_list":
                if not all(isinstance(v, str) for v in items):
                    raise ValueError(f"{self.name}: expected strings, got {items!r}")
                return items
            return [self._number(f"{self.name}[{i}]", v) for i, v in enumerate(items)]
        raise ValueError(f"{self.name}: unknown parameter kind {self.kind!r}")

    def _number(self, name: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{name}: expected a number, got {value!r}")
        out = float(value)
        if not math.isfinite(out):
            raise ValueError(f"{name}: must be finite, got {value!r}")
        if self.low is not None and out < self.low:
            raise ValueError(f"{name}: must be >= {self.low}{_unit(self.unit)}, got {out:g}")
        if self.high is not None and out > self.high:
            raise ValueError(f"{name}: must be <= {self.high}{_unit(self.unit)}, got {out:g}")
        return out


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


class Schema:
    """The parameters of one component, by name."""

    def __init__(self, component: str, params: Iterable[Param]) -> None:
        self.component = component
        self.params = {p.name: p for p in params}

    def defaults(self) -> dict[str, Any]:
        """Every parameter at its default."""
        return {name: p.validate(p.default) for name, p in self.params.items()}

    def validate(self, values: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """``base`` (default: defaults) updated with ``values``; unknown keys, bad values: ValueError."""
        out = dict(base) if base is not None else self.defaults()
        for key, value in values.items():
            if key not in self.params:
                raise ValueError(
                    f"{key}: unknown parameter of {self.component} (known: {', '.join(sorted(self.params))})"
                )
            out[key] = self.params[key].validate(value)
        return out

    def parse_overrides(self, items: Iterable[str]) -> dict[str, Any]:
        """``key=value`` strings (values in YAML syntax, e.g. ``k=[1, 2]``) as a checked mapping."""
        out: dict[str, Any] = {}
        for item in items:
            key, sep, text = item.partition("=")
            key = key.strip()
            if not sep or not key:
                raise ValueError(f"{item!r}: expected key=value")
            if key not in self.params:
                raise ValueError(
                    f"{key}: unknown parameter of {self.component} (known: {', '.join(sorted(self.params))})"
                )
            try:
                value = yaml_numbers.safe_load(text)
            except yaml.YAMLError as exc:
                raise ValueError(f"{key}: cannot parse {text!r}: {exc}") from None
            out[key] = self.params[key].validate(value)
        return out

    def load_yaml(self, path: str | Path, overrides_only: bool = False) -> dict[str, Any]:
        """Values from a YAML file, plain (``key: value``) or ROS form (``<node>: ros__parameters:``):
        the defaults updated with the file's, or (``overrides_only``) the file's alone, checked."""
        file = Path(path)
        try:
            data = yaml_numbers.safe_load(file.read_text()) or {}
        except OSError as exc:
            raise ValueError(f"{file}: cannot read: {exc.strerror}") from None
        except yaml.YAMLError as exc:
            raise ValueError(f"{file}: invalid YAML: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(f"{file}: expected a mapping at the top level")
        if len(data) == 1:
            (inner,) = data.values()
            if isinstance(inner, dict) and "ros__parameters" in inner:
                data = inner["ros__parameters"] or {}
        try:
            return self.validate(data, {} if overrides_only else None)
        except ValueError as exc:
            raise ValueError(f"{file}: {exc}") from None


    def markdown(self) -> str:
        """The parameters as a markdown table: name, type, default, range, unit, description."""
        rows = ["| parameter | type | default | range | unit | description |", "|---|---|---|---|---|---|"]
        for p in self.params.values():
            kind = p.kind.replace("_list", f"[{p.length}]" if p.length else "[]")
            rows.append(
                f"| `{p.name}` | {kind} | `{_yaml(p.default)}` | {_range(p)} | {_cell(p.unit)} | "
                f"{_cell(p.doc)} |"
            )
        return "\n".join(rows) + "\n"


def _yaml(value: Any) -> str:
    """``value`` as in a YAML file (flow style)."""
    text: str = yaml.safe_dump(value, default_flow_style=True, width=1000)
    return text.strip().removesuffix("\n...")


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _range(p: Param) -> str:
    if p.choices:
        return ", ".join(p.choices)
    if p.low is None and p.high is None:
        return ""
    low = "" if p.low is None else f"{p.low:g}"
    high = "" if p.high is None else f"{p.high:g}"
    return f"{low} … {high}"


_META = "eda_ros.param"
_KINDS = {
    float: "float",
    int: "int",
    bool: "bool",
    str: "str",
    tuple[float, ...]: "float_list",
    tuple[str, ...]: "str_list",
}


@dataclass(frozen=True)
class _Spec:
    doc: str
    unit: str
    low: float | None
    high: float | None
    length: int | None
    choices: tuple[str, ...] | None


def param(
    default: Any,
    doc: str,
    unit: str = "",
    low: float | None = None,
    high: float | None = None,
    length: int | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A field of a :class:`Config` dataclass: its default (a list is stored as a tuple), description,
    unit, range ``[low, high]`` (of every entry of a list), list length and choices of a string."""
    value = tuple(default) if isinstance(default, list) else default
    return dataclasses.field(default=value, metadata={_META: _Spec(doc, unit, low, high, length, choices)})


class Config:
    """Base of a component's parameters: subclass it as a frozen dataclass with :func:`param` fields.

    Construction validates every field (``ValueError`` naming it) and stores lists as tuples, so an
    instance is immutable; :meth:`check` adds a subclass's cross-field checks.
    """

    #: the component the parameters belong to (the node name where a node reads them)
    COMPONENT: ClassVar[str]
    _schemas: ClassVar[dict[type, Schema]] = {}

    @classmethod
    def schema(cls) -> Schema:
        """The schema of the fields, in declaration order."""
        if cls not in Config._schemas:
            hints = typing.get_type_hints(cls)
            params = []
            for f in dataclasses.fields(cls):  # type: ignore[arg-type]
                spec = f.metadata.get(_META)
                if spec is None:
                    raise TypeError(f"{cls.__name__}.{f.name}: declare it with eda_ros.params.param()")
                kind = _KINDS.get(hints[f.name])
                if kind is None:
                    raise TypeError(f"{cls.__name__}.{f.name}: unsupported type {hints[f.name]}")
                default = list(f.default) if isinstance(f.default, tuple) else f.default
                params.append(
                    Param(f.name, kind, default, spec.doc, spec.unit, spec.low, spec.high, spec.length,
                          spec.choices)
                )
            Config._schemas[cls] = Schema(cls.COMPONENT, params)
        return Config._schemas[cls]

    def __post_init__(self) -> None:
        for name, p in self.schema().params.items():
            value = p.validate(getattr(self, name))
            object.__setattr__(self, name, tuple(value) if isinstance(value, list) else value)
        self.check()

    def check(self) -> None:
        """Cross-field checks of a subclass (ValueError naming the field)."""

    @classmethod
    def from_values(cls, values: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> Self:
        """``values`` (e.g. overrides) over ``base`` (every parameter by name; default: the defaults),
        validated."""
        return cls(**cls.schema().validate(values, base))

    @classmethod
    def from_yaml(cls, path: str | Path) -> Self:
        """The defaults with the overrides of a YAML file (plain or ROS params form), validated."""
        file = Path(path)
        try:
            return cls.from_values(cls.schema().load_yaml(file))
        except ValueError as exc:
            message = str(exc)
            raise ValueError(message if message.startswith(f"{file}:") else f"{file}: {message}") from None

    def as_dict(self) -> dict[str, Any]:
        """Every parameter by name, lists as lists (the form of YAML and ROS parameters)."""
        out = {name: getattr(self, name) for name in self.schema().params}
        return {name: list(v) if isinstance(v, tuple) else v for name, v in out.items()}

    def replaced(self, overrides: Mapping[str, Any]) -> Self:
        """This configuration with ``overrides`` in place, validated."""
        return self.from_values(overrides, self.as_dict()) if overrides else self
