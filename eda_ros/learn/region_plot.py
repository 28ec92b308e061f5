"""Figures of a feasible region: 2-D slices of P(success) with the feasible boundary, the box and the trials.

Each slice varies two parameters over the model's range with the others at the box centre (the middle of
the range when there is no box). Drawn per slice: P(success) (red = fails, green = succeeds, one colour
scale for every panel), the boundary P = threshold (black line), the largest feasible box (blue dashed)
and the trials as points projected onto the slice (green dot = success, orange triangle = partial
success, magenta cross = failure). Matplotlib with the Agg backend: no display needed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.learn.data import Dataset
from eda_ros.learn.model import SuccessModel
from eda_ros.learn.region import Region, parameter_ranges
from eda_ros.learn.space import KNOWN_PARAMETERS

CMAP = "RdYlGn"
RESOLUTION = 80  # grid points per axis of a slice
FAILURE_COLOUR = "#ff40ff"  # magenta: seen on the red and on the green of CMAP


def axis_label(name: str) -> str:
    """``name [unit]`` for the parameters of ``KNOWN_PARAMETERS`` (damping ratios have none)."""
    unit = KNOWN_PARAMETERS[name][2] if name in KNOWN_PARAMETERS else ""
    return f"{name} [{unit}]" if unit else f"{name} [-]" if name.startswith("damp") else name


def slice_grid(model: SuccessModel, region: Region, a: str, b: str, resolution: int = RESOLUTION) -> tuple[
        NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(A, B, P): the meshgrid of parameters ``a`` x ``b`` over the model's ranges and P(success) on it,
    the other parameters at the box centre."""
    lo, hi = parameter_ranges(model)
    ia, ib = model.names.index(a), model.names.index(b)
    centre = region.centre if region.centre is not None else (0.5 * (lo + hi)).tolist()
    A, B = np.meshgrid(np.linspace(lo[ia], hi[ia], resolution), np.linspace(lo[ib], hi[ib], resolution))
    pts = np.tile(centre, (A.size, 1))
    pts[:, ia], pts[:, ib] = A.ravel(), B.ravel()
    return A, B, model.predict(pts).reshape(A.shape)


def trial_points(model: SuccessModel, trials: Dataset) -> tuple[NDArray[np.float64], NDArray[np.int64],
                                                                 NDArray[np.int64]]:
    """(Z in the model's column order, success, partial) of labelled ``trials``; ValueError if their
    parameters are not the model's or they carry no labels."""
    model.check_names(trials.names, "--trials")
    if trials.y is None:
        raise ValueError(f"--trials: {trials.source} has no success labels")
    partial = trials.partial if trials.partial is not None else np.zeros(len(trials), dtype=np.int64)
    return model.columns(trials.names, trials.X), np.asarray(trials.y), np.asarray(partial)


def draw_slice(ax: Any, model: SuccessModel, region: Region, a: str, b: str,
               points: tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]] | None) -> Any:
    """One slice into the matplotlib axes ``ax``; returns the colour mesh (for a colour bar)."""
    import matplotlib.pyplot as plt

    A, B, P = slice_grid(model, region, a, b)
    mesh = ax.pcolormesh(A, B, P, vmin=0.0, vmax=1.0, cmap=CMAP, shading="auto")
    if P.min() < region.threshold < P.max():
        ax.contour(A, B, P, levels=[region.threshold], colors="k", linewidths=1.2)
    ia, ib = model.names.index(a), model.names.index(b)
    if region.box is not None:
        (a0, a1), (b0, b1) = region.box[ia], region.box[ib]
        ax.add_patch(plt.Rectangle((a0, b0), a1 - a0, b1 - b0, fill=False, ec="#1f4fd1", lw=1.8, ls="--"))
    if points is not None:
        Z, ok, part = points
        fail = (ok == 0) & (part == 0)
        partial = (ok == 0) & (part == 1)
        ax.scatter(Z[fail, ia], Z[fail, ib], marker="X", s=22, c=FAILURE_COLOUR, ec="k", lw=0.4,
                   label="failure")
        ax.scatter(Z[partial, ia], Z[partial, ib], marker="^", s=16, c="#ff9a00", ec="k", lw=0.4,
                   label="partial")
        ax.scatter(Z[ok == 1, ia], Z[ok == 1, ib], marker="o", s=16, c="#00a000", ec="k", lw=0.4,
                   label="success")
    ax.set_xlabel(axis_label(a))
    ax.set_ylabel(axis_label(b))
    return mesh


def slice_figure(model: SuccessModel, region: Region, a: str, b: str, path: Path,
                 trials: Dataset | None = None) -> None:
    """One slice ``a`` x ``b`` as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 4.2))
    mesh = draw_slice(ax, model, region, a, b, None if trials is None else trial_points(model, trials))
    fig.colorbar(mesh, ax=ax, label="P(success)")
    ax.set_title(f"{a} x {b}, others at the box centre", fontsize=9)
    if trials is not None:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def overview_figure(model: SuccessModel, region: Region, pairs: list[tuple[str, str]], path: Path,
                    trials: Dataset | None = None, title: str = "") -> None:
    """Every slice of ``pairs`` in one PNG at ``path`` (a grid of panels, one colour scale, one legend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    if not pairs:
        raise ValueError("pairs: at least one parameter pair to draw")
    points = None if trials is None else trial_points(model, trials)
    cols = min(4, len(pairs))
    rows = math.ceil(len(pairs) / cols)
    width, height = 3.4 * cols + 1.0, 3.0 * rows + 1.2  # [in]
    fig, axes = plt.subplots(rows, cols, figsize=(width, height), squeeze=False)
    fig.subplots_adjust(left=0.8 / width, right=1.0 - 1.0 / width, top=1.0 - 0.55 / height,
                        bottom=0.95 / height, hspace=0.45, wspace=0.42)
    meshes = [draw_slice(ax, model, region, a, b, points) for ax, (a, b) in zip(axes.ravel(), pairs,
                                                                                  strict=False)]
    for ax in axes.ravel()[len(pairs):]:
        ax.set_visible(False)
    cax = fig.add_axes((1.0 - 0.8 / width, 0.95 / height, 0.12 / width, 1.0 - 1.5 / height))
    fig.colorbar(meshes[0], cax=cax, label="P(success)")
    handles = [Line2D([], [], color="k", lw=1.2, label=f"P = {region.threshold:g}"),
               Line2D([], [], color="#1f4fd1", lw=1.8, ls="--", label="largest feasible box")]
    if points is not None:
        handles += [Line2D([], [], marker="o", ls="", mfc="#00a000", mec="k", label="success"),
                    Line2D([], [], marker="^", ls="", mfc="#ff9a00", mec="k", label="partial"),
                    Line2D([], [], marker="X", ls="", mfc=FAILURE_COLOUR, mec="k", label="failure")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    n = "" if points is None else f"; {len(points[0])} trials ({int(points[1].sum())} successes) projected"
    fig.suptitle(f"{title}P(success) with the others at the box centre{n}", fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)
