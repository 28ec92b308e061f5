"""Benchmark: real-time factor (sim time / wall time) of the in-process lockstep trial, per workpiece.

Run: python bench/trial_speed.py [--shapes square hexagon ...] [--no-breakdown]
     [--sequence algorithm1 protocol] [--set KEY=VALUE ...] [--calibrated] [--sim KEY=VALUE ...]
Each shape runs ``run_trial(TrialSpec(shape))`` once per sequence (``--sequence``: one or more, Algorithm 1
by default; ``--set``:
the sequence's parameters, defaults otherwise; ``--calibrated``: the campaign's drive and peg friction,
to measure what it costs; ``--sim``: other simulator settings), on one SimWorld kept for all shapes (as a
campaign worker does) after a 10 ms warm-up trial (compiled kernels loaded, URDF built). The per-step
breakdown wraps the runner's calls (physics step, joint-state read, estimator, controller, sequencer)
with perf_counter in this process only; the wrappers themselves cost well under 1 us per call, and
``--no-breakdown`` runs without them. ``trial/physics`` is the trial's wall time per step over the
physics step's: what the controller, estimator, sequencer and loop add to the simulator. The machine
may be shared: the load average is printed with the figures, and the column ``stolen`` is the share of
the run's CPU time the hypervisor gave to other guests (``steal`` of /proc/stat, on the cores this
process may use); ratios are only comparable within one run.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import eda_ros.trial.runner as runner
from eda_ros.commands import add_overrides, add_sim_settings, parse_overrides, sim_config
from eda_ros.controller.eda_controller import EdaController
from eda_ros.core.wrench_estimator import ExternalWrenchEstimator
from eda_ros.sequencer import SEQUENCES, SequenceMachine
from eda_ros.trial.runner import SHAPES, TrialSpec, run_trial
from sim_bridge.world import SimWorld

# (label, owner, attribute): the calls the runner makes once per step
PARTS: tuple[tuple[str, Any, str], ...] = (
    ("physics", SimWorld, "step"),
    ("joint_state", SimWorld, "joint_state"),
    ("estimator", ExternalWrenchEstimator, "update_from_state"),
    ("controller", EdaController, "step"),
    ("sequencer", SequenceMachine, "update"),
    ("commands", runner, "apply_commands"),
)


def cpu_jiffies() -> tuple[int, int]:
    """(stolen, total) jiffies of /proc/stat summed over the cores this process may run on; (0, 0) where
    there is no /proc/stat."""
    cores = {f"cpu{c}" for c in os.sched_getaffinity(0)}
    stolen = total = 0
    try:
        with open("/proc/stat", encoding="ascii") as f:
            for line in f:
                name, *fields = line.split()
                if name in cores:
                    values = [int(x) for x in fields[:8]]  # user nice system idle iowait irq softirq steal
                    stolen += values[7]
                    total += sum(values)
    except OSError:
        return 0, 0
    return stolen, total


@contextmanager
def timed_parts(totals: dict[str, float]) -> Iterator[None]:
    """Wrap every entry of PARTS so that its cumulative wall time [s] lands in ``totals``."""
    saved = [(owner, attr, getattr(owner, attr)) for _, owner, attr in PARTS]

    def wrap(label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                totals[label] += time.perf_counter() - t0

        return timed

    for label, owner, attr in PARTS:
        totals[label] = 0.0
        setattr(owner, attr, wrap(label, getattr(owner, attr)))
    try:
        yield
    finally:
        for owner, attr, fn in saved:
            setattr(owner, attr, fn)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=SHAPES)
    parser.add_argument("--no-breakdown", action="store_true", help="run without the per-call timers")
    parser.add_argument("--sequence", nargs="+", choices=tuple(SEQUENCES), default=["algorithm1"])
    add_overrides(parser)
    add_sim_settings(parser)
    args = parser.parse_args()
    print(f"load average before (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows = []
    config = sim_config(args.sim_settings, args.calibrated)
    print(f"sequences {' '.join(args.sequence)}; drive friction {list(config.joint_coulomb_friction)} Nm")
    world = SimWorld(config)  # one world for all trials, as a campaign worker keeps it
    for sequence, shape in ((q, s) for q in args.sequence for s in args.shapes):
        overrides = parse_overrides(args.overrides, sequence, args.params_file)
        spec = TrialSpec(shape, sequence=sequence, overrides=overrides)
        warm = TrialSpec(shape, sequence=sequence, overrides=overrides, max_sim_time=0.01)
        run_trial(warm, world=world)  # warm-up: load kernels, build URDF
        totals: dict[str, float] = {}
        cpu0 = cpu_jiffies()
        t0 = time.perf_counter()
        if args.no_breakdown:
            res = run_trial(spec, world=world)
        else:
            with timed_parts(totals):
                res = run_trial(spec, world=world)
        wall = time.perf_counter() - t0
        cpu1 = cpu_jiffies()
        stolen = (cpu1[0] - cpu0[0]) / max(1, cpu1[1] - cpu0[1])
        rows.append((f"{shape} {sequence[:5]}", res, wall, totals, stolen))
    print()
    header = f"{'trial':16} {'sim_time_s':>10} {'wall_time_s':>11} {'ratio':>7} {'steps':>7} {'us/step':>8}"
    print(header + f" {'stolen':>7}  outcome")
    for shape, res, wall, _, stolen in rows:
        steps = max(1, round(res.sim_time_s * 1000.0))
        outcome = f"{'success' if res.success else 'failure'}, depth {res.final_depth_mm:.3f} mm"
        print(
            f"{shape:16} {res.sim_time_s:10.3f} {wall:11.3f} {res.sim_time_s / wall:7.2f} {steps:7d} "
            f"{1e6 * wall / steps:8.1f} {100.0 * stolen:6.1f}%  {outcome}"
        )
    if not args.no_breakdown:
        labels = [label for label, _, _ in PARTS] + ["other"]
        print()
        print("per-step breakdown [us/step] ('other': the runner's own loop and the world reset):")
        print(f"{'trial':16} " + " ".join(f"{label:>11}" for label in labels) + "  trial/physics")
        for shape, res, wall, totals, _ in rows:
            steps = max(1, round(res.sim_time_s * 1000.0))
            other = wall - sum(totals.values())
            vals = [totals[label] for label, _, _ in PARTS] + [other]
            ratio = wall / max(totals["physics"], 1e-12)
            print(f"{shape:16} " + " ".join(f"{1e6 * v / steps:11.1f}" for v in vals) + f"  {ratio:13.2f}")
    print()
    print(f"load average after (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("goal: ratio >= 10 for square and hexagon, >= 4 for circle")


if __name__ == "__main__":
    main()
