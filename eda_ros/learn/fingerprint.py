"""The fingerprint of a campaign: success rate per bin of every parameter of Z, and its distance to a
reference (e.g. the real robot's published campaign, ``config/fingerprint_square_real.yaml``).

A trial's bin of a parameter is the bin its value lies in (bin i holds ``lo_i <= v < lo_{i+1}``, the last
bin up to its high edge): every value a campaign draws lies inside its cell's bin, so this is the cell's
bin; a real-robot log is binned the same way. Rates are in percent; a bin without trials has rate nan.
Partial successes are counted as "partial only": partial success without full success.

Distance to a reference: the mean absolute difference of the bin rates both define (3 bins x 8 parameters
= 24 for the paper's campaign), in percentage points; and per parameter its trend, the high bin's rate
minus the low bin's: a *strong trend* when ``|high - low| >= trend_threshold`` points (rising or
falling), else flat. A parameter's trends agree when both are rising, both falling or both flat. Where
both give partial-only rates per bin, their mean absolute difference is reported beside it: where the
failures end (short of the partial depth, or past it) tells mechanisms apart that fail as often.
ROS-free and simulator-free.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from eda_ros import yaml_numbers
from eda_ros.learn.data import Dataset, load_dataset
from eda_ros.learn.space import KNOWN_PARAMETERS, CampaignConfig
from eda_ros.learn.store import is_store, read_store_config

Bins = tuple[tuple[float, float], ...]
DEFAULT_TREND_THRESHOLD = 10.0  # percentage points of |high bin - low bin| that make a trend strong
OVERALL_TOLERANCE = 0.5  # points: a reference's overall rate vs the trial-weighted mean of its bin rates


@dataclass(frozen=True)
class ParameterRates:
    """One parameter's bins, success rate per bin [%] (nan: no trials), trials per bin (None: not
    known) and partial-only rate per bin [%] (None: not known)."""

    name: str
    bins: Bins
    success_pct: tuple[float, ...]
    trials: tuple[int, ...] | None = None
    partial_pct: tuple[float, ...] | None = None

    @property
    def trend(self) -> float:
        """High bin's rate minus low bin's [points] (nan if either has no trials)."""
        return self.success_pct[-1] - self.success_pct[0]


def trend_label(trend: float, threshold: float) -> str:
    """``rising``/``falling`` for a strong trend (|trend| >= threshold), ``flat``, or ``unknown`` (nan)."""
    if math.isnan(trend):
        return "unknown"
    if trend >= threshold:
        return "rising"
    if trend <= -threshold:
        return "falling"
    return "flat"


@dataclass(frozen=True)
class TrendCheck:
    name: str
    trend: float  # this fingerprint's high - low [points]
    reference_trend: float
    label: str
    reference_label: str

    @property
    def agree(self) -> bool:
        return self.label == self.reference_label and self.label != "unknown"


@dataclass(frozen=True)
class Comparison:
    """A fingerprint against a reference: per-bin differences [points], their mean absolute value, the
    trend of every common parameter, the parameters only one of them has."""

    differences: dict[str, tuple[float, ...]]  # this - reference, nan where a bin has no trials
    mean_abs_diff: float  # points, over the bins both define
    bins_compared: int
    trends: list[TrendCheck]
    trend_threshold: float
    only_here: list[str]
    only_reference: list[str]
    #: partial-only rates, this - reference [points], of the parameters both give them for
    partial_differences: dict[str, tuple[float, ...]] = field(default_factory=dict)
    partial_mean_abs_diff: float = math.nan  # points, over the bins both define (nan: none)
    partial_bins_compared: int = 0

    @property
    def agreeing(self) -> list[str]:
        return [t.name for t in self.trends if t.agree]

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean_abs_diff_points": _num(self.mean_abs_diff),
            "bins_compared": self.bins_compared,
            "differences_points": {n: [_num(d) for d in v] for n, v in self.differences.items()},
            "trend_threshold_points": self.trend_threshold,
            "trends": [
                {
                    "parameter": t.name,
                    "trend_points": _num(t.trend),
                    "reference_trend_points": _num(t.reference_trend),
                    "trend": t.label,
                    "reference_trend": t.reference_label,
                    "agree": t.agree,
                }
                for t in self.trends
            ],
            "trends_agree": f"{len(self.agreeing)} of {len(self.trends)}",
            "only_in_store": self.only_here,
            "only_in_reference": self.only_reference,
            "partial_mean_abs_diff_points": _num(self.partial_mean_abs_diff),
            "partial_bins_compared": self.partial_bins_compared,
            "partial_differences_points": {
                n: [_num(d) for d in v] for n, v in self.partial_differences.items()
            },
        }


def _num(x: float) -> float | None:
    """JSON has no nan: None."""
    return None if math.isnan(x) else round(float(x), 3)


@dataclass(frozen=True)
class Fingerprint:
    """Success per bin of each parameter (``parameters`` in Z's order), the overall rate [%], and the
    number of trials and the partial-only rate when known."""

    source: str  # the store or file it was read from
    parameters: tuple[ParameterRates, ...]
    success_pct: float
    trials: int | None = None
    partial_pct: float | None = None
    shape: str | None = None
    provenance: str = ""  # a reference's source: where its numbers come from

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    def __getitem__(self, name: str) -> ParameterRates:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def distance(
        self, reference: Fingerprint, trend_threshold: float = DEFAULT_TREND_THRESHOLD
    ) -> Comparison:
        """This fingerprint against ``reference`` over their common parameters. ValueError if they
        share none, or a common parameter's bins differ (its rates would measure different things)."""
        if not (math.isfinite(trend_threshold) and trend_threshold > 0.0):
            raise ValueError(f"trend threshold: must be finite and > 0, got {trend_threshold:g}")
        common = [n for n in self.names if n in reference.names]
        if not common:
            raise ValueError(
                f"{self.source} ({', '.join(self.names)}) and the reference {reference.source} "
                f"({', '.join(reference.names)}) share no parameter"
            )
        diffs: dict[str, tuple[float, ...]] = {}
        partial: dict[str, tuple[float, ...]] = {}
        trends: list[TrendCheck] = []
        for n in common:
            mine, ref = self[n], reference[n]
            if not _same_bins(mine.bins, ref.bins):
                raise ValueError(
                    f"{n}: the bins differ ({_bins_text(mine.bins)} in {self.source}, "
                    f"{_bins_text(ref.bins)} in the reference {reference.source})"
                )
            diffs[n] = tuple(a - b for a, b in zip(mine.success_pct, ref.success_pct, strict=True))
            if mine.partial_pct is not None and ref.partial_pct is not None:
                partial[n] = tuple(a - b for a, b in zip(mine.partial_pct, ref.partial_pct, strict=True))
            trends.append(
                TrendCheck(
                    n,
                    mine.trend,
                    ref.trend,
                    trend_label(mine.trend, trend_threshold),
                    trend_label(ref.trend, trend_threshold),
                )
            )
        flat = [d for v in diffs.values() for d in v if not math.isnan(d)]
        flat_partial = [d for v in partial.values() for d in v if not math.isnan(d)]
        return Comparison(
            diffs,
            float(np.mean(np.abs(flat))) if flat else math.nan,
            len(flat),
            trends,
            trend_threshold,
            [n for n in self.names if n not in reference.names],
            [n for n in reference.names if n not in self.names],
            partial,
            float(np.mean(np.abs(flat_partial))) if flat_partial else math.nan,
            len(flat_partial),
        )

    def to_dict(self) -> dict[str, Any]:
        """The reference-file form (``fingerprint: {...}``); nan rates as None."""
        params: dict[str, Any] = {}
        for p in self.parameters:
            entry: dict[str, Any] = {
                "bins": [list(b) for b in p.bins],
                "success_pct": [_num(r) for r in p.success_pct],
            }
            if p.trials is not None:
                entry["trials"] = list(p.trials)
            if p.partial_pct is not None:
                entry["partial_pct"] = [_num(r) for r in p.partial_pct]
            params[p.name] = entry
        out: dict[str, Any] = {"source": self.provenance or self.source}
        if self.shape is not None:
            out["shape"] = self.shape
        out["success_pct"] = _num(self.success_pct)
        if self.trials is not None:
            out["trials"] = self.trials
        if self.partial_pct is not None:
            out["partial_pct"] = _num(self.partial_pct)
        out["parameters"] = params
        return {"fingerprint": out}


def _same_bins(a: Bins, b: Bins) -> bool:
    return len(a) == len(b) and all(
        math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-12)
        for ba, bb in zip(a, b, strict=True)
        for x, y in zip(ba, bb, strict=True)
    )


def _bins_text(bins: Bins) -> str:
    return " | ".join(f"{lo:g}-{hi:g}" for lo, hi in bins)


def _pct(k: int, n: int) -> float:
    return 100.0 * k / n if n else math.nan


def bin_index(name: str, bins: Bins, values: np.ndarray) -> np.ndarray:
    """Bin of each value (bin i: lo_i <= v < lo_{i+1}; the last bin up to its high edge); ValueError
    naming the parameter for a value outside [first low, last high]."""
    lows = np.array([lo for lo, _ in bins])
    outside = (values < bins[0][0]) | (values > bins[-1][1]) | ~np.isfinite(values)
    if outside.any():
        v = float(values[np.argmax(outside)])
        raise ValueError(
            f"{name}: {int(outside.sum())} value(s) outside its bins {_bins_text(bins)} (e.g. {v:g})"
        )
    return np.searchsorted(lows, values, side="right") - 1


def from_dataset(
    data: Dataset, bins: Mapping[str, Sequence[Sequence[float]]], shape: str | None = None
) -> Fingerprint:
    """The fingerprint of labelled ``data`` with ``bins`` per parameter (every parameter of the data
    needs its bins). ValueError if the data is empty or unlabelled."""
    if data.y is None:
        raise ValueError(f"{data.source}: no success column")
    n = len(data)
    if n == 0:
        raise ValueError(f"{data.source}: no trials")
    y = np.asarray(data.y, dtype=bool)
    partial = None if data.partial is None else np.asarray(data.partial, dtype=bool) & ~y
    params = []
    for name in KNOWN_PARAMETERS:  # Z's order, whatever the data's
        if name not in data.names:
            continue
        if name not in bins:
            raise ValueError(f"{name}: no bins for this parameter")
        b: Bins = tuple((float(lo), float(hi)) for lo, hi in bins[name])
        idx = bin_index(name, b, data.X[:, data.names.index(name)])
        counts = tuple(int((idx == i).sum()) for i in range(len(b)))
        ok = [int(y[idx == i].sum()) for i in range(len(b))]
        part = None
        if partial is not None:
            part = tuple(_pct(int(partial[idx == i].sum()), c) for i, c in enumerate(counts))
        params.append(ParameterRates(name, b, tuple(map(_pct, ok, counts)), counts, part))
    return Fingerprint(
        data.source,
        tuple(params),
        _pct(int(y.sum()), n),
        n,
        None if partial is None else _pct(int(partial.sum()), n),
        shape,
    )


def _data_and_bins(
    source: str | Path | Dataset, bins: Mapping[str, Sequence[Sequence[float]]] | None
) -> tuple[Dataset, Mapping[str, Sequence[Sequence[float]]], str | None]:
    """The trials of ``source``, the bins (``bins``, else a store's own, else the packaged campaign's)
    and the store's shape (None if not a store)."""
    data = source if isinstance(source, Dataset) else load_dataset(Path(source))
    shape = None
    if not isinstance(source, Dataset):
        path = Path(source)
        file = path / "campaign.sqlite" if path.is_dir() else path
        if is_store(file):
            stored = read_store_config(file)
            shape = stored.get("shape")
            if bins is None:
                bins = {n: spec["bins"] for n, spec in stored["parameters"].items()}
    if bins is None:
        bins = {p.name: p.bins for p in CampaignConfig.from_yaml().parameters}
    return data, bins, shape


def fingerprint(
    source: str | Path | Dataset, bins: Mapping[str, Sequence[Sequence[float]]] | None = None
) -> Fingerprint:
    """The fingerprint of a campaign store (``campaign.sqlite`` or its directory), a real-robot TSV or a
    :class:`Dataset`. Bins: ``bins`` if given, else a store's own, else the packaged campaign's
    (``config/campaign.yaml``). Trials that raised are left out. ValueError names what is wrong (no such
    path, no trials, a value outside its bins)."""
    return from_dataset(*_data_and_bins(source, bins))


@dataclass(frozen=True)
class PairRates:
    """Success [%] per pair of bins of two parameters: ``success_pct[i][j]`` over ``trials[i][j]``
    trials, bin i of ``rows`` and bin j of ``columns`` (nan: no trial)."""

    source: str
    rows: ParameterRates
    columns: ParameterRates
    success_pct: tuple[tuple[float, ...], ...]
    trials: tuple[tuple[int, ...], ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "rows": {"name": self.rows.name, "bins": [list(b) for b in self.rows.bins]},
            "columns": {"name": self.columns.name, "bins": [list(b) for b in self.columns.bins]},
            "success_pct": [[_num(x) for x in row] for row in self.success_pct],
            "trials": [list(row) for row in self.trials],
        }


def pair_rates(
    source: str | Path | Dataset, rows: str, columns: str,
    bins: Mapping[str, Sequence[Sequence[float]]] | None = None,
) -> PairRates:
    """Success per pair of bins of the parameters ``rows`` and ``columns`` of ``source`` (as
    :func:`fingerprint` reads it): where one parameter's trend comes from in the other's bins.
    ValueError naming a parameter the source does not have."""
    data, bins, _ = _data_and_bins(source, bins)
    fp = from_dataset(data, bins)
    for flag, name in (("rows", rows), ("columns", columns)):
        if name not in data.names:
            known = ", ".join(data.names)
            raise ValueError(f"{flag}: {name!r} is not a parameter of {data.source} ({known})")
    if rows == columns:
        raise ValueError(f"columns: {columns!r} is the rows' parameter too; name two parameters")
    y = np.asarray(data.y, dtype=bool)
    a, b = fp[rows], fp[columns]
    ia = bin_index(rows, a.bins, data.X[:, data.names.index(rows)])
    ib = bin_index(columns, b.bins, data.X[:, data.names.index(columns)])
    counts = [[int(((ia == i) & (ib == j)).sum()) for j in range(len(b.bins))] for i in range(len(a.bins))]
    rates = [[_pct(int(y[(ia == i) & (ib == j)].sum()), counts[i][j]) for j in range(len(b.bins))]
             for i in range(len(a.bins))]
    return PairRates(data.source, a, b, tuple(map(tuple, rates)), tuple(map(tuple, counts)))


# ---------------------------------------------------------------- reference files

_TOP_KEYS = {"source", "shape", "success_pct", "trials", "partial_pct", "parameters"}
_PARAM_KEYS = {"bins", "success_pct", "trials", "partial_pct"}


def _rate(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise ValueError(f"{where}: need a number in [0, 100] (percent), got {v!r}")
    if not 0.0 <= float(v) <= 100.0:
        raise ValueError(f"{where}: {v!r} outside [0, 100] (percent)")
    return float(v)


def _count(where: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ValueError(f"{where}: need an integer >= 1, got {v!r}")
    return v


def _rates(where: str, raw: Any, n: int) -> tuple[float, ...]:
    if not isinstance(raw, list) or len(raw) != n:
        got = f"{len(raw)} values" if isinstance(raw, list) else repr(raw)
        raise ValueError(f"{where}: need a list of {n} rates (one per bin), got {got}")
    return tuple(_rate(f"{where}[{i}]", v) for i, v in enumerate(raw))


def _check_keys(where: str, spec: dict[Any, Any], known: set[str], required: tuple[str, ...]) -> None:
    """ValueError naming an unknown key of ``spec`` or a missing required one."""
    extra = sorted(str(k) for k in set(spec) - known)
    if extra:
        raise ValueError(f"{where}: unknown keys {', '.join(extra)} (known: {', '.join(sorted(known))})")
    for key in required:
        if key not in spec:
            raise ValueError(f"{where}.{key}: missing")


def reference_from_dict(data: Any, source: str) -> Fingerprint:
    """A validated reference fingerprint (the ``fingerprint:`` mapping of a reference file); ValueError
    names the field: unknown keys or parameters, bins (as in a campaign config), one rate per bin in
    [0, 100], trial counts >= 1, an overall rate that the bin rates and counts contradict."""
    if not isinstance(data, dict) or set(data) != {"fingerprint"}:
        raise ValueError("need one top-level key fingerprint")
    fp = data["fingerprint"]
    if not isinstance(fp, dict):
        raise ValueError(f"fingerprint: need a mapping, got {fp!r}")
    _check_keys("fingerprint", fp, _TOP_KEYS, ("source", "success_pct"))
    for key in ("source", "shape"):
        if key in fp and not (isinstance(fp[key], str) and fp[key].strip()):
            raise ValueError(f"fingerprint.{key}: need text, got {fp[key]!r}")
    overall = _rate("fingerprint.success_pct", fp["success_pct"])
    trials = None if fp.get("trials") is None else _count("fingerprint.trials", fp["trials"])
    partial = None if fp.get("partial_pct") is None else _rate("fingerprint.partial_pct", fp["partial_pct"])
    raw = fp.get("parameters")
    if not isinstance(raw, dict) or not raw:
        raise ValueError("fingerprint.parameters: need a non-empty mapping name -> {bins, success_pct}")
    unknown = [str(n) for n in raw if n not in KNOWN_PARAMETERS]
    if unknown:
        raise ValueError(
            f"fingerprint.parameters: unknown parameter {', '.join(unknown)} "
            f"(known: {', '.join(KNOWN_PARAMETERS)})"
        )
    params = []
    for name in KNOWN_PARAMETERS:
        if name not in raw:
            continue
        where = f"fingerprint.parameters.{name}"
        spec = raw[name]
        if not isinstance(spec, dict):
            raise ValueError(f"{where}: need a mapping with bins and success_pct, got {spec!r}")
        _check_keys(where, spec, _PARAM_KEYS, ("bins", "success_pct"))
        try:  # the campaign config's bin rules, one implementation
            bins = CampaignConfig.from_dict({"parameters": {name: {"bins": spec["bins"]}}}).parameters[0].bins
        except ValueError as exc:
            raise ValueError(f"fingerprint.{exc}") from None
        if [list(b) for b in bins] != [[float(v) for v in b] for b in spec["bins"]]:
            raise ValueError(f"{where}.bins: need the bins in increasing order")
        rates = _rates(f"{where}.success_pct", spec["success_pct"], len(bins))
        counts = None
        if spec.get("trials") is not None:
            t = spec["trials"]
            if not isinstance(t, list) or len(t) != len(bins):
                raise ValueError(
                    f"{where}.trials: need a list of {len(bins)} counts (one per bin), got {t!r}"
                )
            counts = tuple(_count(f"{where}.trials[{i}]", v) for i, v in enumerate(t))
            if trials is not None and sum(counts) != trials:
                raise ValueError(f"{where}.trials: sum {sum(counts)} is not fingerprint.trials {trials}")
            mean = sum(r * c for r, c in zip(rates, counts, strict=True)) / sum(counts)
            if abs(mean - overall) > OVERALL_TOLERANCE:
                raise ValueError(
                    f"{where}.success_pct: its trial-weighted mean {mean:.2f} % contradicts "
                    f"fingerprint.success_pct {overall:g} % (tolerance {OVERALL_TOLERANCE:g} points)"
                )
        part = None
        if spec.get("partial_pct") is not None:
            part = _rates(f"{where}.partial_pct", spec["partial_pct"], len(bins))
            if counts is not None and partial is not None:
                mean = sum(r * c for r, c in zip(part, counts, strict=True)) / sum(counts)
                if abs(mean - partial) > OVERALL_TOLERANCE:
                    raise ValueError(
                        f"{where}.partial_pct: its trial-weighted mean {mean:.2f} % contradicts "
                        f"fingerprint.partial_pct {partial:g} % (tolerance {OVERALL_TOLERANCE:g} points)"
                    )
        params.append(ParameterRates(name, bins, rates, counts, part))
    return Fingerprint(source, tuple(params), overall, trials, partial, fp.get("shape"), fp["source"].strip())


def load_reference(path: str | Path) -> Fingerprint:
    """A reference fingerprint file (YAML, see ``config/fingerprint_square_real.yaml``); ValueError
    names the file and the field."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{file}: cannot read the reference: {exc.strerror}") from None
    try:
        data = yaml_numbers.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{file}: not YAML: {exc}") from None
    try:
        return reference_from_dict(data, str(file))
    except ValueError as exc:
        raise ValueError(f"{file}: {exc}") from None
