"""Benchmark: how many trials active learning needs to reach the held-out ROC AUC of the model trained
on the full grid, as a fraction of the grid.

Run: python bench/active_learning.py STORE            (a campaign store or its directory, or a TSV)
     python bench/active_learning.py --synthetic      (the default 3^8 grid, a known feasible box)
     ... --seed 0 1 2                                 (one split per seed, then the shares side by side)
Offline: the stored trials are the pool, a label is revealed when the learner queries its trial.
A seeded stratified split holds out ``--test-fraction`` of the trials; the full-grid model is fitted on
the rest (the training grid) as ``eda-ros train`` fits it (:func:`eda_ros.learn.model.train`: the
penalty of ALPHA_GRID with the best cross-validated AUC), so a refit penalty that suits small data cannot
lower the target. Active learning starts from ``--initial`` random training trials and
adds batches of ``--batch`` picked by :mod:`eda_ros.learn.active` (the campaign's own code; both
default to what ``eda-ros campaign --strategy active`` uses on this machine: ``initial_trials`` and
CPU count x ``batch_per_worker`` of the default campaign config), refitting
with :func:`eda_ros.learn.model.fit` after each; random sampling with the same batches is the baseline.
``--hole-check`` (a store only) also fits the full training grid with each trial's hole displacement
(dx, dy, yaw: known in simulation, not recorded on a real robot) as three more inputs and prints its
held-out AUC: how much of the label noise the random hole displacement explains.
The machine may be shared: the load average is printed, and ratios are only comparable within one run.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from sklearn.model_selection import train_test_split

from eda_ros.learn.active import refit, select_batch, to_unit
from eda_ros.learn.data import Dataset, load_dataset
from eda_ros.learn.model import SuccessModel, TrainOptions, scores
from eda_ros.learn.model import train as train_model  # ``train`` names the training indices below
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import HOLE_COLUMNS

GOAL = 20.0  # [%] the goal for active learning, a share of the grid


def synthetic() -> Dataset:
    """One stratified Z per cell of the default 3^8 grid; feasible iff K_A <= 30 Nm/rad,
    0.3 <= xi_r <= 0.8 and K_x <= 700 N/m (about 9 % succeed, noise free)."""
    cfg = CampaignConfig.from_yaml()
    X = np.array([[cfg.sample(c, s)[0][n] for n in cfg.names] for c, s in cfg.keys()])
    col = {n: X[:, i] for i, n in enumerate(cfg.names)}
    y = (
        (col["k_A"] <= 30.0) & (col["damp_r"] >= 0.3) & (col["damp_r"] <= 0.8) & (col["k_x"] <= 700.0)
    ).astype(np.int64)
    return Dataset(cfg.names, X, y, None, "synthetic 3^8 grid")


def auc_of(model: SuccessModel | None, X: np.ndarray, y: np.ndarray) -> float:
    """Held-out ROC AUC (nan without a model)."""
    return float("nan") if model is None else scores(y, model.predict(X))["roc_auc"]


def learning_curve(
    data: Dataset,
    train: np.ndarray,
    test: np.ndarray,
    n0: int,
    batch: int,
    budget: int,
    target: float,
    active: bool,
    opts: TrainOptions,
) -> list[tuple[int, float]]:
    """(labelled trials, held-out AUC) after each refit, until ``target`` is reached or ``budget`` spent."""
    y = np.asarray(data.y)
    rng = np.random.default_rng(opts.seed)
    lo, hi = data.X.min(axis=0), data.X.max(axis=0)
    labelled = list(rng.choice(train, size=min(n0, len(train)), replace=False))
    curve: list[tuple[int, float]] = []
    while True:
        left = np.setdiff1d(train, labelled)
        model = refit(data.names, data.X[labelled], y[labelled], opts)
        auc = auc_of(model, data.X[test], y[test])
        curve.append((len(labelled), auc))
        if auc >= target or len(labelled) >= budget or len(left) == 0:
            return curve
        n = min(batch, len(left), budget - len(labelled))
        if active and model is not None:
            p = model.predict(data.X[left])
            picks = select_batch(p, to_unit(data.X[left], lo, hi), to_unit(data.X[labelled], lo, hi), n)
            labelled += [int(left[j]) for j in picks]
        else:
            labelled += [int(i) for i in rng.choice(left, size=n, replace=False)]


def hole_check(data: Dataset, train: np.ndarray, test: np.ndarray, opts: TrainOptions) -> None:
    """Held-out AUC of the full-grid model given the hole displacement too (same split, same training)."""
    assert data.hole is not None and data.y is not None
    names = [*data.names, *HOLE_COLUMNS]
    X = np.column_stack([data.X, data.hole])
    t0 = time.perf_counter()
    model = train_model(Dataset(names, X[train], data.y[train], None, data.source), opts)
    print(
        f"with the hole displacement (dx, dy, yaw) as inputs too: penalty {model.metrics['alpha']:g} by CV "
        f"-> held-out AUC {auc_of(model, X[test], data.y[test]):.4f} ({time.perf_counter() - t0:.1f} s)"
    )


def share(n: int | None, of: int) -> float | None:
    """``n`` as a percentage of ``of`` (None stays None)."""
    return None if n is None else 100.0 * n / of


def first_reaching(curve: list[tuple[int, float]], level: float) -> int | None:
    return next((n for n, auc in curve if auc >= level), None)


def run_seed(data: Dataset, args: argparse.Namespace, seed: int) -> tuple[int, dict[str, int | None]]:
    """One seeded split: the target, then active and random learning curves. Returns the size of the
    training grid and the trials each strategy needed for the full-grid AUC (None: not within budget)."""
    assert data.y is not None
    idx = np.arange(len(data))
    train, test = train_test_split(idx, test_size=args.test_fraction, stratify=data.y, random_state=seed)
    opts = TrainOptions(seed=seed)
    print(f"seed {seed}:")
    t0 = time.perf_counter()
    full = train_model(Dataset(data.names, data.X[train], data.y[train], None, data.source), opts)
    target = auc_of(full, data.X[test], data.y[test])
    print(
        f"full training grid: {len(train)} trials, penalty {full.metrics['alpha']:g} by CV -> held-out AUC "
        f"{target:.4f} on {len(test)} ({time.perf_counter() - t0:.1f} s)"
    )
    if args.hole_check:
        hole_check(data, train, test, opts)
    budget = max(args.initial, int(args.budget * len(train)))
    needed: dict[str, int | None] = {}
    for name, active in (("active", True), ("random", False)):
        t0 = time.perf_counter()
        curve = learning_curve(data, train, test, args.initial, args.batch, budget, target, active, opts)
        took = time.perf_counter() - t0
        print(f"{name}: " + ", ".join(f"{n}:{auc:.3f}" for n, auc in curve) + f"  ({took:.0f} s)")
        for level, label in ((target, "the full-grid AUC"), (target - 0.01, "full-grid AUC - 0.01")):
            n = first_reaching(curve, level)
            if level == target:
                needed[name] = n
            if n is None:
                print(f"  {name} did not reach {label} ({level:.4f}) within {budget} trials")
            else:
                print(
                    f"  {name} reached {label} ({level:.4f}) with {n} trials = {share(n, len(train)):.1f} % "
                    f"of the training grid ({share(n, len(data)):.1f} % of all {len(data)})"
                )
    return len(train), needed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", type=Path, nargs="?", help="campaign store (or its directory) or real-robot TSV")
    ap.add_argument("--synthetic", action="store_true", help="the default grid with a known feasible box")
    ap.add_argument("--test-fraction", type=float, default=0.3, help="held-out share (default 0.3)")
    active = CampaignConfig.from_yaml().active
    batch = (os.cpu_count() or 1) * active.batch_per_worker  # what `eda-ros campaign` uses here
    ap.add_argument(
        "--initial",
        type=int,
        default=active.initial_trials,
        help=f"random first batch (default {active.initial_trials}: the campaign's initial_trials)",
    )
    ap.add_argument(
        "--batch",
        type=int,
        default=batch,
        help=f"queries per refit (default {batch}: the campaign's default workers x batch_per_worker here)",
    )
    ap.add_argument("--budget", type=float, default=0.4, help="stop at this share of the training grid")
    ap.add_argument("--seed", type=int, nargs="+", default=[0], help="one split per seed (default 0)")
    ap.add_argument("--hole-check", action="store_true", help="also fit with the hole displacement as input")
    args = ap.parse_args()
    if args.synthetic == (args.data is not None):
        ap.error("give a STORE or --synthetic")
    for flag, value in (("--initial", args.initial), ("--batch", args.batch)):
        if value < 1:
            ap.error(f"{flag}: must be >= 1, got {value}")
    if not 0.0 < args.test_fraction < 1.0:
        ap.error(f"--test-fraction: must be within (0, 1), got {args.test_fraction}")
    if not 0.0 < args.budget <= 1.0:
        ap.error(f"--budget: must be within (0, 1], got {args.budget}")
    data = synthetic() if args.synthetic else load_dataset(args.data)
    if args.hole_check and data.hole is None:
        ap.error("--hole-check: needs a campaign store (a real-robot log records no hole displacement)")
    if data.y is None or len(np.unique(data.y)) < 2:
        ap.error(f"{data.source}: needs labelled trials of both outcomes")
    print(
        f"load average {os.getloadavg()[0]:.2f}; {data.source}: {len(data)} trials, "
        f"{int(data.y.sum())} succeeded"
    )
    runs = {seed: run_seed(data, args, seed) for seed in args.seed}
    if len(runs) > 1:
        seeds = " / ".join(map(str, runs))
        print(f"trials for the full-grid AUC, seeds {seeds} ('-': not within the budget):")
        for name in ("active", "random"):
            for label, of_all in (("of the training grid", False), (f"of all {len(data)}", True)):
                got = [share(need[name], len(data) if of_all else n_train) for n_train, need in runs.values()]
                text = " / ".join("-" if g is None else f"{g:.1f}" for g in got)
                met = sum(g is not None and g <= GOAL for g in got)
                print(f"  {name}, % {label}: {text}  (<= {GOAL:g} % for {met} of {len(got)})")


if __name__ == "__main__":
    main()
