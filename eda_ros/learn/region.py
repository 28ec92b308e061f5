"""The feasible region of a success model: the largest axis-aligned box it predicts feasible.

On a per-parameter tick grid over the bins' full range: start at the most probable tick point of a
seeded random sample of Z snapped to the grid; take per axis the feasible run of ticks through the
centre (others at the centre), re-centred a few times while the new centre is feasible; shrink faces one
tick at a time until every point of the box's probe grid (``probe`` points low/middle/high per axis) has
P >= threshold; then grow greedily: move out, one tick at a time, the face whose new slab (probe grid)
has the highest minimum P, while that is >= threshold. The final box is checked on its probe grid and
random interior points; faces move in (never past the feasible centre) until every check point has
P >= threshold, so the reported minimum is never below it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


class Classifier(Protocol):
    """What a feasible region is searched on: P(success) over named parameters and their bins (a
    :class:`eda_ros.learn.model.SuccessModel`, or the robot model of :mod:`eda_ros.learn.recommend`)."""

    @property
    def names(self) -> list[str]: ...

    @property
    def bins(self) -> dict[str, list[list[float]]]: ...

    def predict(self, X: np.ndarray) -> np.ndarray: ...


@dataclass
class Region:
    names: list[str]
    box: list[tuple[float, float]] | None  # per parameter, None if nothing is feasible
    centre: list[float] | None
    min_probability: float
    slice_intervals: dict[str, list[tuple[float, float]]]
    threshold: float
    # the highest P of the random sample of Z (off the tick grid): >= threshold with box None means the
    # feasible part lies between the ticks
    best_sampled: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {
            "threshold": self.threshold,
            "box": None if self.box is None else dict(zip(self.names, self.box, strict=True)),
            "centre": None if self.centre is None else dict(zip(self.names, self.centre, strict=True)),
            "min_probability_in_box": self.min_probability,
            "best_sampled_probability": self.best_sampled,
            "slice_intervals_through_centre": self.slice_intervals,
        }


def parameter_ranges(model: Classifier) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of every parameter over the model's bins, in the model's order."""
    lo = np.array([min(b[0] for b in model.bins[n]) for n in model.names])
    hi = np.array([max(b[1] for b in model.bins[n]) for n in model.names])
    return lo, hi


def _probe_points(
    ticks: list[np.ndarray], lo_i: np.ndarray, hi_i: np.ndarray, probe: int
) -> list[np.ndarray]:
    out = []
    for d, t in enumerate(ticks):
        idx = np.unique(np.round(np.linspace(lo_i[d], hi_i[d], probe)).astype(int))
        out.append(t[idx])
    return out


def _grid(axes: list[np.ndarray]) -> np.ndarray:
    return np.array(list(itertools.product(*axes)), dtype=np.float64)


def _intervals(values: np.ndarray, ok: np.ndarray) -> list[tuple[float, float]]:
    """Runs of ``ok`` along sorted ``values`` as (first, last) value pairs."""
    runs: list[tuple[float, float]] = []
    start = None
    for i, flag in enumerate(ok):
        if flag and start is None:
            start = i
        if (not flag or i == len(ok) - 1) and start is not None:
            end = i if flag else i - 1
            runs.append((float(values[start]), float(values[end])))
            start = None
    return runs


def _cross(
    model: Classifier, ticks: list[np.ndarray], start: np.ndarray, threshold: float, rounds: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per axis the run of feasible ticks through the centre (others at the centre), re-centred on the
    runs' middles while that point is feasible; (lo, hi, centre) tick indices. ``start`` must be
    feasible; so is the centre returned, which every run contains."""
    d = len(ticks)
    centre = start.copy()
    lo_i, hi_i = start.copy(), start.copy()
    for _ in range(rounds):
        point = np.array([ticks[i][centre[i]] for i in range(d)])
        for i in range(d):
            pts = np.tile(point, (len(ticks[i]), 1))
            pts[:, i] = ticks[i]
            ok = model.predict(pts) >= threshold
            lo, hi = centre[i], centre[i]
            while lo > 0 and ok[lo - 1]:
                lo -= 1
            while hi < len(ok) - 1 and ok[hi + 1]:
                hi += 1
            lo_i[i], hi_i[i] = lo, hi
        new_centre = (lo_i + hi_i) // 2
        if np.array_equal(new_centre, centre):
            break
        # the middles of runs through one point need not be feasible together (a feasible set that is
        # not a box); re-centring there would collapse every run to that infeasible point
        new_point = np.array([[ticks[i][new_centre[i]] for i in range(d)]])
        if model.predict(new_point)[0] < threshold:
            break
        centre = new_centre
    return lo_i, hi_i, centre


def _shrink(
    model: Classifier,
    ticks: list[np.ndarray],
    lo_i: np.ndarray,
    hi_i: np.ndarray,
    threshold: float,
    probe: int,
    keep: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Move faces in, one tick at a time, until P >= threshold on the box's probe grid: at the worst probe
    point, of the faces it lies on whose move raises P there by >= 0.01, move the widest (least volume).
    No face moves past the tick point ``keep`` (indices)."""
    lo_i, hi_i = lo_i.copy(), hi_i.copy()
    while True:
        pts = _grid(_probe_points(ticks, lo_i, hi_i, probe))
        p = model.predict(pts)
        w = int(np.argmin(p))
        if p[w] >= threshold or np.array_equal(lo_i, hi_i):
            return lo_i, hi_i
        moves = []
        for i in range(len(ticks)):
            if lo_i[i] == hi_i[i]:
                continue
            for side, edge in ((1, lo_i[i]), (-1, hi_i[i])):
                if edge == keep[i]:
                    continue
                if np.isclose(pts[w, i], ticks[i][edge]):
                    q = pts[w].copy()
                    q[i] = ticks[i][edge + side]
                    moves.append((i, side, q))
        if not moves:
            return lo_i, hi_i
        pm = model.predict(np.array([m[2] for m in moves]))
        # the move that costs the least volume (widest axis) among those that raise P noticeably
        helps = [k for k in range(len(moves)) if pm[k] - p[w] >= 0.01]
        if helps:
            k = max(helps, key=lambda k: (hi_i[moves[k][0]] - lo_i[moves[k][0]], pm[k]))
        else:
            k = int(np.argmax(pm))
        i, side, _ = moves[k]
        if side > 0:
            lo_i[i] += 1
        else:
            hi_i[i] -= 1


def _check(
    model: Classifier,
    ticks: list[np.ndarray],
    lo_i: np.ndarray,
    hi_i: np.ndarray,
    keep: np.ndarray,
    threshold: float,
    probe: int,
    rng: np.random.Generator,
    n_random: int = 4000,
) -> tuple[np.ndarray, np.ndarray, float]:
    """(lo, hi, min P) once P >= threshold on the box's probe grid and ``n_random`` random interior
    points (drawn anew per round): while some point is below, the face nearest to the worst one (in
    ticks) on an axis where it differs from the feasible tick point ``keep`` moves in one tick."""
    lo_i, hi_i = lo_i.copy(), hi_i.copy()
    d = len(ticks)
    step = np.array([t[1] - t[0] for t in ticks])
    while True:
        blo = np.array([ticks[i][lo_i[i]] for i in range(d)])
        bhi = np.array([ticks[i][hi_i[i]] for i in range(d)])
        inside = rng.uniform(blo, bhi, size=(n_random, d))
        pts = np.vstack([_grid(_probe_points(ticks, lo_i, hi_i, probe)), inside])
        p = model.predict(pts)
        w = int(np.argmin(p))
        if p[w] >= threshold:
            return lo_i, hi_i, float(p[w])
        q = pts[w]
        at = np.array([ticks[i][keep[i]] for i in range(d)])
        moves = [((bhi[i] - q[i]) / step[i], i, -1) for i in range(d) if q[i] > at[i]]
        moves += [((q[i] - blo[i]) / step[i], i, 1) for i in range(d) if q[i] < at[i]]
        if not moves:  # the worst point is ``keep`` itself: not feasible after all
            return keep.copy(), keep.copy(), float(p[w])
        _, i, side = min(moves)
        if side > 0:
            lo_i[i] += 1
        else:
            hi_i[i] -= 1


def find_region(
    model: Classifier,
    threshold: float = 0.5,
    n_ticks: int = 41,
    probe: int = 3,
    seed: int = 0,
) -> Region:
    """Greedy largest feasible box, its minimum P on a check grid, 1-D feasible runs through its centre."""
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"--threshold: must be in (0, 1), got {threshold:g}")
    d = len(model.names)
    lo, hi = parameter_ranges(model)
    ticks = [np.linspace(lo[i], hi[i], n_ticks) for i in range(d)]
    rng = np.random.default_rng(seed)
    cand = rng.uniform(lo, hi, size=(20000, d))
    best_sampled = float(model.predict(cand).max())
    # the sample snapped to the tick grid: the start is a feasible tick point, or there is none
    span = np.where(hi > lo, hi - lo, 1.0)
    snapped = np.rint((cand - lo) / span * (n_ticks - 1)).astype(int).clip(0, n_ticks - 1)
    p = model.predict(np.column_stack([ticks[i][snapped[:, i]] for i in range(d)]))
    best = int(np.argmax(p))
    if p[best] < threshold:
        return Region(model.names, None, None, float(p[best]), {}, threshold, best_sampled)
    lo_i, hi_i, centre_i = _cross(model, ticks, snapped[best], threshold)
    lo_i, hi_i = _shrink(model, ticks, lo_i, hi_i, threshold, probe, centre_i)
    # best first: of every face moved out by one tick, take the one whose new slab has the highest
    # minimum P (>= threshold); parameters the model is indifferent to grow before the ones near a
    # boundary, so the box does not trade whole axes for a sliver more of a boundary
    while True:
        cands: list[tuple[int, int, np.ndarray]] = []
        for dim in range(d):
            for side in (-1, 1):
                edge = lo_i[dim] if side < 0 else hi_i[dim]
                new = edge + side
                if not 0 <= new < n_ticks:
                    continue
                axes = _probe_points(ticks, lo_i, hi_i, probe)
                axes[dim] = ticks[dim][[new]]
                cands.append((dim, side, _grid(axes)))
        if not cands:
            break
        p_all = model.predict(np.vstack([c[2] for c in cands]))
        mins, at = [], 0
        for c in cands:
            mins.append(float(p_all[at : at + len(c[2])].min()))
            at += len(c[2])
        k = int(np.argmax(mins))
        if mins[k] < threshold:
            break
        dim, side, _ = cands[k]
        if side < 0:
            lo_i[dim] -= 1
        else:
            hi_i[dim] += 1
    lo_i, hi_i, pmin = _check(model, ticks, lo_i, hi_i, centre_i, threshold, probe, rng)
    if pmin < threshold:
        return Region(model.names, None, None, pmin, {}, threshold, best_sampled)
    box = [(float(ticks[i][lo_i[i]]), float(ticks[i][hi_i[i]])) for i in range(d)]
    blo, bhi = np.array([b[0] for b in box]), np.array([b[1] for b in box])
    centre = (0.5 * (blo + bhi)).tolist()
    slices: dict[str, list[tuple[float, float]]] = {}
    for i, n in enumerate(model.names):
        vals = np.linspace(lo[i], hi[i], 201)
        pts = np.tile(centre, (len(vals), 1))
        pts[:, i] = vals
        slices[n] = _intervals(vals, model.predict(pts) >= threshold)
    return Region(model.names, box, centre, pmin, slices, threshold, best_sampled)
