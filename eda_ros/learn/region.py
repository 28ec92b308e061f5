"""The feasible region of a success model: the largest axis-aligned box it predicts feasible.

Greedy box growth on a per-parameter tick grid over the bins' full range: start at the most probable
of a seeded random sample of Z, then push the faces outward in turn (each face with its own step,
coarse first, halved when it fails) while every point of the new slab — its ticks along the grown axis times
``probe`` points (low/middle/high) along every other axis of the box — has P(success) >= threshold.
The final box is checked on a probe grid with random interior points and the minimum reported.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from eda_ros.learn.model import SuccessModel


@dataclass
class Region:
    names: list[str]
    box: list[tuple[float, float]] | None  # per parameter, None if nothing is feasible
    centre: list[float] | None
    min_probability: float
    slice_intervals: dict[str, list[tuple[float, float]]]
    threshold: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "threshold": self.threshold,
            "box": None if self.box is None else dict(zip(self.names, self.box, strict=True)),
            "centre": None if self.centre is None else dict(zip(self.names, self.centre, strict=True)),
            "min_probability_in_box": self.min_probability,
            "slice_intervals_through_centre": self.slice_intervals,
        }


def _ranges(model: SuccessModel) -> tuple[np.ndarray, np.ndarray]:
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


def find_region(
    model: SuccessModel, threshold: float = 0.5, n_ticks: int = 41, probe: int = 3, seed: int = 0
) -> Region:
    """Greedy largest feasible box, its minimum P on a check grid, 1-D feasible runs through its centre."""
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"--threshold: must be in (0, 1), got {threshold:g}")
    d = len(model.names)
    lo, hi = _ranges(model)
    ticks = [np.linspace(lo[i], hi[i], n_ticks) for i in range(d)]
    rng = np.random.default_rng(seed)
    cand = rng.uniform(lo, hi, size=(20000, d))
    p = model.predict(cand)
    best = int(np.argmax(p))
    if p[best] < threshold:
        return Region(model.names, None, None, float(p[best]), {}, threshold)
    start = np.array([int(np.argmin(np.abs(ticks[i] - cand[best, i]))) for i in range(d)])
    if model.predict(np.array([[ticks[i][start[i]] for i in range(d)]]))[0] < threshold:
        start_pt = cand[best]  # the snapped tick fell outside; search ticks near the sample point
        start = np.array([int(np.searchsorted(ticks[i], start_pt[i]).clip(0, n_ticks - 1)) for i in range(d)])
    lo_i, hi_i = start.copy(), start.copy()
    # one step size per face: every face tries its own step each round, halved when it fails, so a
    # narrow parameter grows tick by tick while wide ones take big strides (no axis starves)
    steps = np.full((d, 2), max(1, n_ticks // 4), dtype=int)
    while steps.max() >= 1:
        for dim in range(d):
            for k, side in enumerate((-1, 1)):
                if steps[dim, k] < 1:
                    continue
                edge = lo_i[dim] if side < 0 else hi_i[dim]
                new = int(np.clip(edge + side * steps[dim, k], 0, n_ticks - 1))
                if new == edge:
                    steps[dim, k] = 0
                    continue
                axes = _probe_points(ticks, lo_i, hi_i, probe)
                span = range(new, edge) if side < 0 else range(edge + 1, new + 1)
                axes[dim] = ticks[dim][list(span)]
                if model.predict(_grid(axes)).min() >= threshold:
                    if side < 0:
                        lo_i[dim] = new
                    else:
                        hi_i[dim] = new
                else:
                    steps[dim, k] //= 2
    box = [(float(ticks[i][lo_i[i]]), float(ticks[i][hi_i[i]])) for i in range(d)]
    blo, bhi = np.array([b[0] for b in box]), np.array([b[1] for b in box])
    check = np.vstack([_grid(_probe_points(ticks, lo_i, hi_i, probe)), rng.uniform(blo, bhi, size=(4000, d))])
    pmin = float(model.predict(check).min())
    centre = (0.5 * (blo + bhi)).tolist()
    slices: dict[str, list[tuple[float, float]]] = {}
    for i, n in enumerate(model.names):
        vals = np.linspace(lo[i], hi[i], 201)
        pts = np.tile(centre, (len(vals), 1))
        pts[:, i] = vals
        slices[n] = _intervals(vals, model.predict(pts) >= threshold)
    return Region(model.names, box, centre, pmin, slices, threshold)


def slice_map(model: SuccessModel, region: Region, a: str, b: str, path: Any, resolution: int = 80) -> None:
    """PNG of P(success) over parameters a x b, the others at the box centre, box and contour drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = _ranges(model)
    ia, ib = model.names.index(a), model.names.index(b)
    centre = region.centre if region.centre is not None else (0.5 * (lo + hi)).tolist()
    va = np.linspace(lo[ia], hi[ia], resolution)
    vb = np.linspace(lo[ib], hi[ib], resolution)
    A, B = np.meshgrid(va, vb)
    pts = np.tile(centre, (A.size, 1))
    pts[:, ia] = A.ravel()
    pts[:, ib] = B.ravel()
    P = model.predict(pts).reshape(A.shape)
    fig, ax = plt.subplots(figsize=(4.8, 4.0))
    mesh = ax.pcolormesh(A, B, P, vmin=0.0, vmax=1.0, cmap="viridis", shading="auto")
    ax.contour(A, B, P, levels=[region.threshold], colors="w", linewidths=1.0)
    if region.box is not None:
        (a0, a1), (b0, b1) = region.box[ia], region.box[ib]
        ax.add_patch(plt.Rectangle((a0, b0), a1 - a0, b1 - b0, fill=False, ec="r", lw=1.5))
    fig.colorbar(mesh, ax=ax, label="P(success)")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.set_title(f"{a} x {b}, others at the box centre", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
