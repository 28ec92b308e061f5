"""One validated parameter schema per component, shared by the ROS node, the CLI and the YAML loader.

A :class:`Schema` lists :class:`Param` entries (type, bounds, length, choices, unit, doc). ``validate``
turns a mapping (YAML, ROS parameters, ``--set key=value`` overrides) into a plain dict of checked
values; every error is a ``ValueError`` naming the key. Unknown keys are errors too.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml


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
                value = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                raise ValueError(f"{key}: cannot parse {text!r}: {exc}") from None
            out[key] = self.params[key].validate(value)
        return out

    def load_yaml(self, path: str | Path) -> dict[str, Any]:
        """Values from a YAML file, plain (``key: value``) or ROS form (``<node>: ros__parameters:``)."""
        file = Path(path)
        try:
            data = yaml.safe_load(file.read_text()) or {}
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
            return self.validate(data)
        except ValueError as exc:
            raise ValueError(f"{file}: {exc}") from None
