"""``eda-ros demo``: the main demo - Algorithm 1 on the square, hexagonal and circular pegs at zero offset.

Runs the three in-process trials in parallel, prints a summary table and writes, per shape, a scene
snapshot PNG (PyBullet TinyRenderer), a force/depth-vs-time plot and a rosbag2 bag into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from eda_ros.controller.eda_controller import ControllerOutput, EdaController
from eda_ros.sequencer import Command, SequenceMachine
from eda_ros.trial import TrialSpec
from sim_bridge.world import SimWorld

SHAPES = ("square", "hexagon", "circle")
SAMPLE_EVERY = 10  # steps between samples of the plotted series


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Demo options."""
    parser.add_argument("--out", type=Path, default=Path("eda_ros_demo"), help="output directory")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="parallel trials")
    parser.add_argument(
        "--force", action="store_true", help="replace an earlier demo's bags, results and plots in --out"
    )


def _trial(job: tuple[str, str]) -> dict[str, Any]:
    shape, out = job
    series: list[tuple[float, float, float, str]] = []
    count = [0]
    snap: dict[str, Any] = {}

    def on_step(
        t: float,
        world: SimWorld,
        ctrl: EdaController,
        seq: SequenceMachine,
        wrench: np.ndarray,
        step: ControllerOutput,
        cmds: list[Command],
    ) -> None:
        count[0] += 1
        if count[0] % SAMPLE_EVERY == 0:
            series.append(
                (t, float(np.linalg.norm(wrench[:3])), 1e3 * world.insertion_depth(), seq.state.value)
            )
        if seq.done and "png" not in snap:
            path = Path(out) / f"{shape}_scene.png"
            world.save_png(path, 640, 480)
            snap["png"] = str(path)

    from eda_ros.nodes.trial_bag import record_trial

    r = record_trial(TrialSpec(shape), Path(out) / "bags" / f"demo_{shape}", on_step=on_step)
    return {
        "result": r.to_dict(),
        "series": series,
        "snapshot": snap.get("png", ""),
        "bag": str(Path(out) / "bags" / f"demo_{shape}"),
    }


def _plot(shape: str, series: list[tuple[float, float, float, str]], threshold: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([s[0] for s in series])
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1.plot(t, [s[1] for s in series], lw=1)
    a1.axhline(threshold, color="r", ls="--", lw=1, label=f"force condition {threshold:g} N")
    a1.set_ylabel("|F| estimated [N]")
    a1.legend(loc="upper left")
    a2.plot(t, [s[2] for s in series], lw=1)
    a2.set_ylabel("insertion depth [mm]")
    a2.set_xlabel("sim time [s]")
    changes = [(s[0], s[3]) for i, s in enumerate(series) if i == 0 or series[i - 1][3] != s[3]]
    for tc, name in changes:
        for ax in (a1, a2):
            ax.axvline(tc, color="0.7", lw=0.8)
        a2.text(tc, a2.get_ylim()[1], name, fontsize=7, rotation=90, va="top")
    fig.suptitle(f"Algorithm 1, {shape} peg")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run the demo; exit 0 if all three shapes inserted."""
    if args.workers < 1:
        raise ValueError(f"--workers: must be >= 1, got {args.workers}")
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} is not a directory")
    old_bags = [out / "bags" / f"demo_{s}" for s in SHAPES if (out / "bags" / f"demo_{s}").exists()]
    old_files = [out / f"{s}{suffix}" for s in SHAPES for suffix in ("_result.json", "_force_depth.png",
                                                                     "_scene.png")]
    earlier = old_bags + [p for p in old_files if p.exists()]
    if earlier and not args.force:
        raise ValueError(f"--out: {earlier[0]} exists from an earlier demo (use --force to replace)")
    out.mkdir(parents=True, exist_ok=True)
    for path in old_bags:
        shutil.rmtree(path)
    print(f"Algorithm 1 (peg-in-hole, no vision) on {', '.join(SHAPES)} at zero offset; output in {out}/")
    with mp.get_context("spawn").Pool(min(args.workers, len(SHAPES))) as pool:
        runs = pool.map(_trial, [(s, str(out)) for s in SHAPES])
    header = f"{'shape':8} {'result':8} {'depth [mm]':>10} {'max |F| [N]':>11} {'sim [s]':>8} {'wall [s]':>8}"
    print(f"\n{header}  reason")
    ok = True
    for shape, res in zip(SHAPES, runs, strict=True):
        r = res["result"]
        ok &= r["success"]
        verdict = "SUCCESS" if r["success"] else "FAILURE"
        print(
            f"{shape:8} {verdict:8} {r['true_depth_mm']:10.1f} {r['max_force_n']:11.1f} "
            f"{r['sim_time_s']:8.2f} {r['wall_time_s']:8.2f}  {r['reason']}"
        )
        plot_path = out / f"{shape}_force_depth.png"
        _plot(shape, res["series"], r["parameters"]["force_threshold"], plot_path)
        (out / f"{shape}_result.json").write_text(json.dumps(r, indent=1))
        print(f"{'':8} scene {res['snapshot']}, plot {plot_path}, bag {res['bag']}")
    return 0 if ok else 1
