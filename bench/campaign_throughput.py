"""Benchmark: campaign throughput through the real campaign code (driver, backend, store, trials).

Run: python bench/campaign_throughput.py [--trials 8] [--shapes square ...] [--workers N] [--backend ray]
Per shape, the first ``--trials`` keys of the default grid (config/campaign.yaml, its sequence) run with
``--workers`` (default: every core) into a temporary store; trials/hour and the projected wall time
of the full 3^8 = 6561-trial campaign are printed three ways: from the run's wall time (start-up included),
from the trials' mean wall time per worker (steady state), and from their mean CPU time per worker
(what the workers would do with the cores to themselves: on a shared machine the difference is the
time a worker waited for a core). The first shape runs again with one
worker for the scaling. The machine may be shared: the load average is printed with the figures, and
ratios are only comparable within one run.

``--vs DIR`` compares with another checkout (its ``.venv``, else the python on PATH): the same keys,
shapes and workers, this checkout and DIR in turns (``--pairs`` times each, each run a process of its
own: ``bench/campaign_throughput.py --no-scaling`` of either), and prints per shape the run times' min,
median and max of both, and the ratio DIR / this per pair (min, median, max): above 1, this checkout is
faster.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from eda_ros.campaign.backends import SIMULATION_BACKENDS, make_backend
from eda_ros.campaign.driver import run_campaign
from eda_ros.campaign.strategy import GridStrategy
from eda_ros.commands import parse_overrides
from eda_ros.commands.campaign import effective_config
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import CampaignStore
from eda_ros.trial.runner import SHAPES


def measure(
    shape: str, n: int, workers: int, backend_name: str, overrides: dict[str, object]
) -> dict[str, float]:
    """Wall times [s] of ``n`` trials on ``workers`` workers: start-up, run, mean trial; successes."""
    cfg = effective_config(CampaignConfig.from_yaml(), overrides, "grid")
    base = dict(cfg.overrides)
    with tempfile.TemporaryDirectory() as tmp:
        store = CampaignStore(Path(tmp) / "campaign.sqlite", cfg, shape)
        t0 = time.perf_counter()
        backend = make_backend(backend_name, workers)
        startup = time.perf_counter() - t0
        try:
            t1 = time.perf_counter()
            summary = run_campaign(cfg, shape, base, store, GridStrategy(cfg, n), backend, progress=False)
            run = time.perf_counter() - t1
        finally:
            backend.close()
        rows = store.db.execute("SELECT wall_time_s, cpu_time_s FROM trials").fetchall()
        store.close()
    return {
        "startup": startup,
        "run": run,
        "trial_mean": sum(w for w, _ in rows) / len(rows),
        "cpu_mean": sum(c for _, c in rows) / len(rows),
        "succeeded": summary.succeeded,
    }


def report(label: str, n: int, workers: int, m: dict[str, float], full: int) -> float:
    """Print one line; returns the trials/hour of the run (start-up included)."""
    rate = 3600.0 * n / (m["startup"] + m["run"])
    steady = 3600.0 * workers / m["trial_mean"]
    own = 3600.0 * workers / m["cpu_mean"]
    print(
        f"{label}: {n} trials, {workers} workers: start-up {m['startup']:.1f} s, run {m['run']:.1f} s, "
        f"{m['succeeded']:.0f} succeeded, mean trial {m['trial_mean']:.2f} s wall, "
        f"{m['cpu_mean']:.2f} s CPU "
        f"-> {rate:.0f} trials/h (steady {steady:.0f}/h, cores to ourselves {own:.0f}/h); "
        f"full {full}-trial campaign {full / rate:.1f} h (steady {full / steady:.1f} h, "
        f"cores to ourselves {full / own:.1f} h)"
    )
    return rate


RUN_TIME = re.compile(r"^(\w+): (\d+) trials, \d+ workers: start-up ([\d.]+) s, run ([\d.]+) s", re.M)


def python_of(checkout: Path) -> str:
    """The interpreter of ``checkout``: its .venv's python, else this one."""
    venv = checkout / ".venv" / "bin" / "python"
    return str(venv) if venv.exists() else sys.executable


def run_times(checkout: Path, args: list[str]) -> dict[str, float]:
    """Start-up + run time [s] per shape of one process of ``checkout``'s bench/campaign_throughput.py."""
    cmd = [python_of(checkout), str(checkout / "bench" / "campaign_throughput.py"), *args, "--no-scaling"]
    proc = subprocess.run(cmd, cwd=checkout, capture_output=True, text=True, check=False)
    found = {m[1]: float(m[3]) + float(m[4]) for m in RUN_TIME.finditer(proc.stdout)}
    if proc.returncode != 0 or not found:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}{proc.stderr}")
    return found


def compare(other: Path, pairs: int, args: list[str], shapes: list[str]) -> None:
    """``pairs`` runs of this checkout and of ``other`` in turns; per shape min / median / max of both and
    of the ratio other / this per pair."""
    here = Path(__file__).resolve().parent.parent
    ours: dict[str, list[float]] = {s: [] for s in shapes}
    theirs: dict[str, list[float]] = {s: [] for s in shapes}
    for k in range(pairs):
        order = ((here, ours), (other, theirs)) if k % 2 == 0 else ((other, theirs), (here, ours))
        for checkout, into in order:
            for shape, v in run_times(checkout, args).items():
                into[shape].append(v)
        done = (f"{s} {ours[s][-1]:.1f} s vs {theirs[s][-1]:.1f} s" for s in shapes)
        print(f"pair {k + 1}: " + ", ".join(done), flush=True)

    def mmm(v: list[float], fmt: str) -> str:
        return f"min {min(v):{fmt}}, median {statistics.median(v):{fmt}}, max {max(v):{fmt}}"

    for s in shapes:
        ratios = [b / a for a, b in zip(ours[s], theirs[s], strict=True)]
        print(f"{s}: this checkout {mmm(ours[s], '.1f')} s; {other}: {mmm(theirs[s], '.1f')} s; "
              f"ratio {other.name} / this {mmm(ratios, '.2f')} ({pairs} pairs)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=8, help="trials per measurement (default 8)")
    ap.add_argument("--shapes", nargs="+", choices=SHAPES, default=list(SHAPES))
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="default: every core")
    ap.add_argument("--backend", choices=SIMULATION_BACKENDS, default="local")
    ap.add_argument("--no-scaling", action="store_true", help="skip the one-worker run")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--vs", type=Path, metavar="DIR", help="another checkout to compare with, in turns")
    ap.add_argument("--pairs", type=int, default=5, help="runs of each checkout with --vs (default 5)")
    args = ap.parse_args()
    if args.vs is not None:
        if args.pairs < 1:
            ap.error(f"--pairs: at least 1, got {args.pairs}")
        if not (args.vs / "bench" / "campaign_throughput.py").exists():
            ap.error(f"--vs: {args.vs} has no bench/campaign_throughput.py")
        passed = ["--trials", str(args.trials), "--workers", str(args.workers), "--backend", args.backend,
                  "--shapes", *args.shapes, *(f"--set={o}" for o in args.overrides)]
        print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores")
        compare(args.vs.resolve(), args.pairs, passed, args.shapes)
        print(f"load average {os.getloadavg()[0]:.2f} at the end")
        return
    overrides = parse_overrides(args.overrides, CampaignConfig.from_yaml().sequence)
    full = CampaignConfig.from_yaml().n_trials
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores, backend {args.backend}")
    rates = {}
    for shape in args.shapes:
        m = measure(shape, args.trials, args.workers, args.backend, overrides)
        rates[shape] = report(shape, args.trials, args.workers, m, full)
    if not args.no_scaling and args.workers > 1:
        shape = args.shapes[0]
        m = measure(shape, args.trials, 1, args.backend, overrides)
        one = report(f"{shape} (1 worker)", args.trials, 1, m, full)
        print(f"scaling {shape}: {args.workers} workers / 1 worker = {rates[shape] / one:.2f}x trials/h")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
