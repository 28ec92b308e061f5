"""The parameter space Z of section III-B: named parameters, each split into value regions (bins).

One cell per combination of bins (3^8 = 6,561 for the paper's eight parameters), each value drawn
uniformly inside its bin, seeded per trial key (cell index, sample index) so every key always gives the
same Z. ROS-free and simulator-free.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from eda_ros import yaml_numbers

# parameter name -> (Algorithm 1 key, indices of that 6-vector it sets, unit, allowed value range)
KNOWN_PARAMETERS: dict[str, tuple[str, tuple[int, ...], str, tuple[float, float]]] = {
    "k_x": ("align_stiffness", (0,), "N/m", (0.0, 5000.0)),
    "k_y": ("align_stiffness", (1,), "N/m", (0.0, 5000.0)),
    "k_z": ("align_stiffness", (2,), "N/m", (0.0, 5000.0)),
    "k_A": ("align_stiffness", (3,), "Nm/rad", (0.0, 300.0)),
    "k_B": ("align_stiffness", (4,), "Nm/rad", (0.0, 300.0)),
    "k_C": ("align_stiffness", (5,), "Nm/rad", (0.0, 300.0)),
    "damp_t": ("align_damping", (0, 1, 2), "", (0.0, 2.0)),
    "damp_r": ("align_damping", (3, 4, 5), "", (0.0, 2.0)),
}
STRATEGIES = ("grid", "active")
# the trial runner's limits (eda_ros.trial.runner.MAX_HOLE_OFFSET, MAX_HOLE_YAW), here without its simulator
MAX_HOLE_OFFSET_MM = 5.0
MAX_HOLE_YAW_DEG = math.degrees(0.2)
STORE_FORMAT = 2  # part of the configuration hash: stores of format 1 (before hole yaw) are refused
SEQUENCE_NAMES = ("algorithm1", "protocol")  # eda_ros.sequencer.SEQUENCES, here without the sequencer
DEFAULT_CONFIG = "campaign.yaml"  # looked up by eda_ros.config_paths (source tree config/ or share dir)


@dataclass(frozen=True)
class Parameter:
    """One parameter of Z and its regions [lo, hi] (inclusive, sorted, disjoint)."""

    name: str
    bins: tuple[tuple[float, float], ...]

    @property
    def low(self) -> float:
        return self.bins[0][0]

    @property
    def high(self) -> float:
        return self.bins[-1][1]


def _parse_bins(name: str, raw: Any) -> tuple[tuple[float, float], ...]:
    lo_ok, hi_ok = KNOWN_PARAMETERS[name][3]
    if not isinstance(raw, list | tuple) or not raw:
        raise ValueError(f"parameters.{name}.bins: need a non-empty list of [low, high], got {raw!r}")
    bins: list[tuple[float, float]] = []
    for i, b in enumerate(raw):
        if not isinstance(b, list | tuple) or len(b) != 2:
            raise ValueError(f"parameters.{name}.bins[{i}]: need [low, high], got {b!r}")
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in b):
            raise ValueError(f"parameters.{name}.bins[{i}]: not numbers: {b!r}")
        lo, hi = float(b[0]), float(b[1])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"parameters.{name}.bins[{i}]: not finite: {b!r}")
        if lo >= hi:
            raise ValueError(f"parameters.{name}.bins[{i}]: empty bin [{lo:g}, {hi:g}] (need low < high)")
        if lo < lo_ok or hi > hi_ok:
            raise ValueError(
                f"parameters.{name}.bins[{i}]: [{lo:g}, {hi:g}] outside the allowed [{lo_ok:g}, {hi_ok:g}]"
            )
        bins.append((lo, hi))
    bins.sort()
    for (alo, ahi), (blo, bhi) in zip(bins, bins[1:], strict=False):
        if blo <= ahi:
            raise ValueError(f"parameters.{name}.bins: [{alo:g}, {ahi:g}] and [{blo:g}, {bhi:g}] overlap")
    return tuple(bins)


def _parse_uniform(field_name: str, raw: Any, limit: float) -> tuple[float, float]:
    """[lo, hi] of ``{uniform: [lo, hi]}`` inside [-limit, limit]; lo == hi is allowed (fixed)."""
    if not isinstance(raw, dict) or set(raw) != {"uniform"}:
        raise ValueError(f"{field_name}: need {{uniform: [low, high]}}, got {raw!r}")
    b = raw["uniform"]
    if not isinstance(b, list | tuple) or len(b) != 2:
        raise ValueError(f"{field_name}.uniform: need [low, high], got {b!r}")
    lo, hi = (_finite(f"{field_name}.uniform", v, limit) for v in b)
    if lo > hi:
        raise ValueError(f"{field_name}.uniform: low {lo:g} > high {hi:g}")
    return lo, hi


def _finite(field_name: str, v: Any, limit: float) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"{field_name}: not a number: {v!r}")
    x = float(v)
    if not math.isfinite(x) or abs(x) > limit:
        raise ValueError(f"{field_name}: {v!r} outside [-{limit:g}, {limit:g}]")
    return x


@dataclass(frozen=True)
class HoleDistribution:
    """Hole displacement of each trial: per axis a range [lo, hi] drawn uniformly, seeded per trial key
    (lo == hi: fixed). Offsets in mm, yaw about the hole axis in degrees."""

    dx_mm: tuple[float, float] = (0.0, 0.0)
    dy_mm: tuple[float, float] = (0.0, 0.0)
    yaw_deg: tuple[float, float] = (0.0, 0.0)

    @property
    def fixed_offset(self) -> bool:
        return self.dx_mm[0] == self.dx_mm[1] and self.dy_mm[0] == self.dy_mm[1]

    @classmethod
    def from_config(cls, offset: Any, yaw: Any) -> HoleDistribution:
        """``hole_offset_mm``: [dx, dy] or {uniform: [lo, hi]} (both axes); ``hole_yaw_deg``: a number or
        {uniform: [lo, hi]}. ValueError names the field."""
        if isinstance(offset, dict):
            dx = dy = _parse_uniform("hole_offset_mm", offset, MAX_HOLE_OFFSET_MM)
        elif isinstance(offset, list | tuple) and len(offset) == 2:
            fx, fy = (_finite("hole_offset_mm", v, MAX_HOLE_OFFSET_MM) for v in offset)
            dx, dy = (fx, fx), (fy, fy)
        else:
            raise ValueError(f"hole_offset_mm: need [dx, dy] or {{uniform: [low, high]}}, got {offset!r}")
        if isinstance(yaw, dict):
            y = _parse_uniform("hole_yaw_deg", yaw, MAX_HOLE_YAW_DEG)
        else:
            fyaw = _finite("hole_yaw_deg", yaw, MAX_HOLE_YAW_DEG)
            y = (fyaw, fyaw)
        return cls(dx, dy, y)

    def to_dict(self) -> dict[str, Any]:
        """The configuration form; a fixed zero yaw is left out (hash of configurations without yaw)."""
        out: dict[str, Any] = {
            "hole_offset_mm": [self.dx_mm[0], self.dy_mm[0]]
            if self.fixed_offset
            else {"uniform": list(self.dx_mm)}
        }
        if self.yaw_deg != (0.0, 0.0):
            fixed = self.yaw_deg[0] == self.yaw_deg[1]
            out["hole_yaw_deg"] = self.yaw_deg[0] if fixed else {"uniform": list(self.yaw_deg)}
        return out

    def draw(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """(dx [mm], dy [mm], yaw [deg]); fixed axes do not consume random numbers."""
        dx, dy, yaw = (
            lo if lo == hi else float(rng.uniform(lo, hi))
            for lo, hi in (self.dx_mm, self.dy_mm, self.yaw_deg)
        )
        return dx, dy, yaw


@dataclass(frozen=True)
class ActiveSettings:
    """``--strategy active``: the seeded stratified first batch, then batches of workers x k keys."""

    initial_trials: int = 64
    batch_per_worker: int = 4

    @classmethod
    def from_config(cls, raw: Any) -> ActiveSettings:
        if raw is None:
            return cls()
        if not isinstance(raw, dict):
            raise ValueError(f"active: need a mapping, got {raw!r}")
        known = {"initial_trials", "batch_per_worker"}
        extra = sorted(set(raw) - known)
        if extra:
            raise ValueError(f"active: unknown keys {', '.join(extra)} (known: {', '.join(sorted(known))})")
        values = {}
        for key in sorted(known):
            v = raw.get(key, getattr(cls, key))
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"active.{key}: need an integer >= 1, got {v!r}")
            values[key] = v
        return cls(**values)


@dataclass(frozen=True)
class CampaignConfig:
    """What a campaign samples and how; ``config_hash`` identifies its trial inputs in a result store."""

    parameters: tuple[Parameter, ...]
    samples_per_cell: int = 1
    seed: int = 0
    strategy: str = "grid"
    hole: HoleDistribution = field(default_factory=HoleDistribution)
    overrides: dict[str, Any] = field(default_factory=dict)
    active: ActiveSettings = field(default_factory=ActiveSettings)
    # digests of the other files that decide a trial (simulator config, workpieces, URDF), set by
    # eda-ros campaign so that editing one of them is a different configuration
    inputs: dict[str, str] = field(default_factory=dict)
    # the sequence every trial runs, and simulator settings over config/sim_bridge.yaml (flat keys of
    # sim_bridge.world.SimConfig, checked by eda-ros campaign, e.g. the drive friction to calibrate)
    sequence: str = "algorithm1"
    simulator: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def n_cells(self) -> int:
        return math.prod(len(p.bins) for p in self.parameters)

    @property
    def n_trials(self) -> int:
        return self.n_cells * self.samples_per_cell

    @classmethod
    def from_dict(cls, data: Any) -> CampaignConfig:
        """Validated configuration; ValueError names the bad field."""
        if isinstance(data, dict) and "campaign" in data:
            beside = sorted(str(k) for k in data if k != "campaign")
            if beside:
                raise ValueError(f"campaign config: unknown keys beside campaign: {', '.join(beside)}")
            data = data["campaign"]
        if not isinstance(data, dict):
            raise ValueError(f"campaign config: need a mapping, got {type(data).__name__}")
        known_keys = {
            "parameters",
            "samples_per_cell",
            "seed",
            "strategy",
            "hole_offset_mm",
            "hole_yaw_deg",
            "overrides",
            "active",
            "sequence",
            "simulator",
        }
        extra = sorted(set(data) - known_keys)
        if extra:
            raise ValueError(
                f"campaign config: unknown keys {', '.join(extra)} (known: {', '.join(sorted(known_keys))})"
            )
        raw_params = data.get("parameters")
        if not isinstance(raw_params, dict) or not raw_params:
            raise ValueError("parameters: need a non-empty mapping name -> {bins: [[low, high], ...]}")
        unknown = [n for n in raw_params if n not in KNOWN_PARAMETERS]
        if unknown:
            raise ValueError(
                f"parameters: unknown parameter names {', '.join(map(str, unknown))} "
                f"(known: {', '.join(KNOWN_PARAMETERS)})"
            )
        params = []
        for name in KNOWN_PARAMETERS:  # fixed order, whatever the file's order
            if name in raw_params:
                spec = raw_params[name]
                if isinstance(spec, dict) and set(spec) != {"bins"}:
                    extra_keys = sorted(str(k) for k in set(spec) - {"bins"})
                    raise ValueError(
                        f"parameters.{name}: only bins is allowed, got {', '.join(extra_keys) or 'no bins'}"
                    )
                raw_bins = spec.get("bins") if isinstance(spec, dict) else spec
                params.append(Parameter(name, _parse_bins(name, raw_bins)))
        spc = data.get("samples_per_cell", 1)
        if not isinstance(spc, int) or isinstance(spc, bool) or spc < 1:
            raise ValueError(f"samples_per_cell: need an integer >= 1, got {spc!r}")
        seed = data.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed: need an integer >= 0, got {seed!r}")
        strategy = data.get("strategy", "grid")
        if strategy not in STRATEGIES:
            raise ValueError(f"strategy: must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
        hole = HoleDistribution.from_config(
            data.get("hole_offset_mm", [0.0, 0.0]), data.get("hole_yaw_deg", 0.0)
        )
        overrides = data.get("overrides")
        if overrides is None:
            overrides = {}
        if not isinstance(overrides, dict):
            raise ValueError(f"overrides: need a mapping of Algorithm 1 keys, got {overrides!r}")
        check_not_set_by_z("overrides.", overrides, [p.name for p in params])
        active = ActiveSettings.from_config(data.get("active"))
        sequence = data.get("sequence", "algorithm1")
        if sequence not in SEQUENCE_NAMES:
            raise ValueError(f"sequence: must be one of {', '.join(SEQUENCE_NAMES)}, got {sequence!r}")
        simulator = data.get("simulator")
        if simulator is None:
            simulator = {}
        if not isinstance(simulator, dict):
            raise ValueError(f"simulator: need a mapping of sim_bridge settings, got {simulator!r}")
        return cls(tuple(params), spc, seed, strategy, hole, dict(overrides), active,
                   sequence=sequence, simulator=dict(simulator))

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> CampaignConfig:
        """``path``, or the packaged ``config/campaign.yaml`` when None (a file of that name elsewhere is
        read as given)."""
        if path is None:
            from eda_ros.config_paths import config_file

            try:
                file = config_file(DEFAULT_CONFIG)
            except FileNotFoundError as exc:
                raise ValueError(str(exc)) from None
        else:
            file = Path(path)
        try:
            data = yaml_numbers.safe_load(file.read_text())
        except OSError as exc:
            raise ValueError(f"{file}: cannot read: {exc.strerror}") from None
        except yaml.YAMLError as exc:
            raise ValueError(f"{file}: not YAML: {exc}") from None
        try:
            return cls.from_dict(data)
        except ValueError as exc:
            raise ValueError(f"{file}: {exc}") from None

    def design_dict(self) -> dict[str, Any]:
        """Everything that decides a trial's inputs for a key: not the strategy, which only picks keys."""
        return {
            "store_format": STORE_FORMAT,
            "parameters": {p.name: {"bins": [list(b) for b in p.bins]} for p in self.parameters},
            "samples_per_cell": self.samples_per_cell,
            "seed": self.seed,
            **self.hole.to_dict(),
            "sequence": self.sequence,
            "overrides": self.overrides,
            **({"simulator": self.simulator} if self.simulator else {}),
            **({"inputs": self.inputs} if self.inputs else {}),
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.design_dict(),
            "strategy": self.strategy,
            "active": asdict(self.active),
        }

    def config_hash(self, shape: str) -> str:
        """sha256 of everything that decides a trial's inputs (the shape included, the strategy not: a grid
        and an active run draw the same (Z, hole, seed) for a key, so they may share a store)."""
        blob = json.dumps({"shape": shape, **self.design_dict()}, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of every parameter, in ``names`` order: the corners of the campaign's space."""
        return np.array([p.low for p in self.parameters]), np.array([p.high for p in self.parameters])

    def cell_of_z(self, z: list[float]) -> int:
        """The cell whose bins hold Z (values in ``names`` order); ValueError naming the first parameter
        whose value lies in none of its bins."""
        bins = []
        for p, v in zip(self.parameters, z, strict=True):
            b = next((i for i, (lo, hi) in enumerate(p.bins) if lo <= v <= hi), None)
            if b is None:
                shown = ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in p.bins)
                raise ValueError(f"{p.name} {v:g} lies in none of the campaign's bins ({shown})")
            bins.append(b)
        return self.cell_of(bins)

    def cell_bins(self, cell: int) -> list[int]:
        """Bin index per parameter of a cell (mixed radix, first parameter fastest)."""
        if not 0 <= cell < self.n_cells:
            raise ValueError(f"cell: must be in [0, {self.n_cells}), got {cell}")
        out = []
        for p in self.parameters:
            cell, r = divmod(cell, len(p.bins))
            out.append(r)
        return out

    def cell_of(self, bins: list[int]) -> int:
        """Inverse of :meth:`cell_bins`."""
        cell = 0
        for p, b in zip(reversed(self.parameters), reversed(bins), strict=True):
            cell = cell * len(p.bins) + b
        return cell

    def sample(self, cell: int, sample: int) -> tuple[dict[str, float], int]:
        """Z for the trial key (cell, sample) and the trial's simulator seed; deterministic."""
        rng = np.random.default_rng([self.seed, cell, sample])
        z = {}
        for p, b in zip(self.parameters, self.cell_bins(cell), strict=True):
            lo, hi = p.bins[b]
            z[p.name] = float(rng.uniform(lo, hi))
        return z, int(rng.integers(0, 2**31 - 1))

    def hole_of(self, cell: int, sample: int) -> tuple[float, float, float]:
        """Hole (dx [mm], dy [mm], yaw [deg]) of the trial key; its own seeded stream, so Z and the seed do
        not depend on the hole distribution."""
        return self.hole.draw(np.random.default_rng([self.seed, cell, sample, 1]))

    def keys(self, limit: int | None = None) -> list[tuple[int, int]]:
        """Trial keys in run order: sample 0 of every cell in a seeded shuffled order, then sample 1, ..."""
        order = np.random.default_rng([self.seed, 2**20]).permutation(self.n_cells)
        out: list[tuple[int, int]] = []
        for s in range(self.samples_per_cell):
            for c in order:
                out.append((int(c), s))
                if limit is not None and len(out) >= limit:
                    return out
        return out


def overrides_for(z: dict[str, float], base: dict[str, Any]) -> dict[str, Any]:
    """Algorithm 1 overrides for Z over ``base`` (which holds the 6-vectors Z does not set)."""
    out = dict(base)
    for name, value in z.items():
        if name not in KNOWN_PARAMETERS:
            raise ValueError(f"{name}: unknown parameter (known: {', '.join(KNOWN_PARAMETERS)})")
        key, idx, _, _ = KNOWN_PARAMETERS[name]
        vec = [float(v) for v in out[key]]
        for i in idx:
            vec[i] = float(value)
        out[key] = vec
    return out


def keys_set_by(names: Iterable[str]) -> dict[str, list[str]]:
    """Algorithm 1 key -> the parameters among ``names`` that set every entry of it in every trial (a key
    of which they set only some entries keeps the others from the overrides, so it is not listed)."""
    entries: dict[str, set[int]] = {}
    for key, idx, _, _ in KNOWN_PARAMETERS.values():
        entries.setdefault(key, set()).update(idx)
    setters: dict[str, list[str]] = {}
    covered: dict[str, set[int]] = {}
    for name in names:
        key, idx, _, _ = KNOWN_PARAMETERS[name]
        setters.setdefault(key, []).append(name)
        covered.setdefault(key, set()).update(idx)
    return {key: setters[key] for key in setters if covered[key] == entries[key]}


def check_not_set_by_z(where: str, keys: Iterable[str], names: Iterable[str]) -> None:
    """ValueError naming each of ``keys`` (overrides given at ``where``, e.g. ``--set ``) whose every entry
    the campaign parameters ``names`` set per trial: Z would replace the whole value, silently."""
    set_by = keys_set_by(names)
    clashes = [
        f"{where}{k}: set per trial by the campaign parameters {', '.join(set_by[k])}"
        for k in keys
        if k in set_by
    ]
    if clashes:
        raise ValueError(
            "; ".join(clashes) + " (Z replaces the value: leave it out, or take those parameters out of "
            "the campaign)"
        )
