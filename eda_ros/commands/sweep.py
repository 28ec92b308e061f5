"""``eda-ros sweep``: success over a grid of hole displacements (the paper's Fig. 3), PNG + JSON.

Trials run in parallel worker processes (one PyBullet instance each), same code as ``eda-ros trial``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from eda_ros.commands._trial_args import (
    add_shape_and_overrides,
    add_sim_settings,
    parse_overrides,
    sim_config,
)
from eda_ros.core.validation import positive
from eda_ros.progress import ProgressBar
from eda_ros.trial import TrialSpec, run_trial
from eda_ros.trial.runner import MAX_HOLE_OFFSET


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Grid options."""
    add_shape_and_overrides(parser)
    add_sim_settings(parser)
    parser.add_argument("--range-mm", type=float, default=3.0, help="grid half width [mm] (default 3)")
    parser.add_argument("--step-mm", type=float, default=1.0, help="grid step [mm] (default 1)")
    parser.add_argument("--out", type=Path, default=Path("sweep"), help="output directory (default ./sweep)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="parallel trials")
    parser.add_argument("--force", action="store_true", help="overwrite an existing result in --out")


def grid(range_mm: float, step_mm: float) -> list[tuple[float, float]]:
    """(dx, dy) [mm] points of the square grid, row by row."""
    n = int(round(range_mm / step_mm))
    if abs(n * step_mm - range_mm) > 1e-9:
        raise ValueError(f"--range-mm: must be a multiple of --step-mm ({step_mm:g}), got {range_mm:g}")
    ticks = [round(k * step_mm, 9) for k in range(-n, n + 1)]  # 3 * 0.1 is 0.30000000000000004
    return [(dx, dy) for dy in ticks for dx in ticks]


_WORLD: Any = None  # one world per worker process, built with the sweep's simulator settings


def sweep_point(job: tuple[str, float, float, dict[str, Any], str, Any]) -> dict[str, Any]:
    """One trial of a sweep: (shape, dx [mm], dy [mm], overrides, sequence, SimConfig) on the worker's
    world, built with that SimConfig on the first call; its result as a JSON-ready dict."""
    global _WORLD
    shape, dx, dy, overrides, sequence, sim = job
    if _WORLD is None:
        from sim_bridge.world import SimWorld

        _WORLD = SimWorld(sim)
    spec = TrialSpec(shape, dx * 1e-3, dy * 1e-3, overrides=overrides, sequence=sequence)
    r = run_trial(spec, world=_WORLD)
    return {
        "dx_mm": dx,
        "dy_mm": dy,
        "success": r.success,
        "partial_success": r.partial_success,
        "reason": r.reason,
        "final_depth_mm": r.final_depth_mm,
        "max_force_n": r.max_force_n,
        "sim_time_s": r.sim_time_s,
        "wall_time_s": r.wall_time_s,
    }


def plot(results: list[dict[str, Any]], shape: str, path: Path) -> None:
    """Success map: green = success, orange = partial, red = failure, at each (dx, dy)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    for r in results:
        color = "tab:green" if r["success"] else ("tab:orange" if r["partial_success"] else "tab:red")
        ax.scatter(r["dx_mm"], r["dy_mm"], s=180, c=color, marker="s", edgecolors="k", linewidths=0.5)
    n_ok = sum(r["success"] for r in results)
    ax.set_title(f"{shape}: {n_ok}/{len(results)} succeeded")
    ax.set_xlabel("hole dx [mm]")
    ax.set_ylabel("hole dy [mm]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run the grid; exit 0 if every point succeeded, 1 otherwise."""
    overrides = parse_overrides(args.overrides, args.sequence, args.params_file)
    sim = sim_config(args.sim_settings, args.calibrated)
    step = positive("--step-mm", args.step_mm)
    rng = args.range_mm
    if not 0.0 <= rng <= 1e3 * MAX_HOLE_OFFSET:
        raise ValueError(f"--range-mm: must be in [0, {1e3 * MAX_HOLE_OFFSET:g}], got {rng:g}")
    if args.workers < 1:
        raise ValueError(f"--workers: must be >= 1, got {args.workers}")
    points = grid(rng, step)
    # what a trial would refuse, before any runs
    TrialSpec(args.shape, overrides=overrides, sequence=args.sequence).validate()
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} is not a directory")
    result_json = out / f"sweep_{args.shape}.json"
    for target in (result_json, out / f"sweep_{args.shape}.png"):
        if target.exists() and not args.force:
            raise ValueError(f"--out: {target} exists (use --force to overwrite)")
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(args.shape, dx, dy, overrides, args.sequence, sim) for dx, dy in points]
    results: list[dict[str, Any]] = []
    t0 = time.monotonic()
    workers = min(args.workers, len(jobs))
    bar = ProgressBar(len(jobs), workers)
    with mp.get_context("spawn").Pool(workers) as pool:
        for res in pool.imap_unordered(sweep_point, jobs):
            results.append(res)
            bar.update(len(results), sum(r["success"] for r in results))
    bar.close()
    results.sort(key=lambda r: (r["dy_mm"], r["dx_mm"]))
    n_ok = sum(r["success"] for r in results)
    summary = {
        "shape": args.shape,
        "range_mm": rng,
        "step_mm": step,
        "sequence": args.sequence,
        "overrides": overrides,
        "calibrated": args.calibrated,
        "simulator": args.sim_settings,
        "succeeded": n_ok,
        "trials": len(results),
        "wall_time_s": round(time.monotonic() - t0, 1),
        "results": results,
    }
    result_json.write_text(json.dumps(summary, indent=1))
    plot(results, args.shape, out / f"sweep_{args.shape}.png")
    print(
        f"{args.shape}: {n_ok}/{len(results)} succeeded -> {result_json}, {out / f'sweep_{args.shape}.png'}"
    )
    failed = [r for r in results if not r["success"]]
    for r in failed:
        print(f"  ({r['dx_mm']:+.1f}, {r['dy_mm']:+.1f}) mm: {r['reason']}")
    return 0 if not failed and np.isfinite(n_ok) else 1
