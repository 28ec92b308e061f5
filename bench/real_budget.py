"""Benchmark: how good are the impedances we recommend after a budget of real trials?

Run: python bench/real_budget.py LOG [--prior STORE] [--budgets 50 100 200] [--seeds 0 1 2 3 4]
                                 [--top 100] [--json OUT] [--plot PNG]
                                 [--other-prior STORE ...] [--reverse-prior PARAM ...]
LOG is a recorded real campaign (the authors' TSV, e.g. ../shared/data/real_square_campaign.tsv): the
replay robot of ``eda-ros campaign --backend replay`` answers every trial, and each strategy runs
through the campaign's own driver, store and strategies, one trial at a time, resumed from one budget to
the next. For each strategy and budget it fits the robot model of ``eda-ros recommend`` to the trials
run and measures, on the pool's untried Z: the real success rate of its top ``--top`` recommendations
and its ROC AUC, each also as a ratio to the ceiling (the classifier of ``eda-ros train``, an MLP,
fitted on the whole log, 5-fold out-of-fold predictions over every trial; its penalty the best of
ALPHA_GRID by AUC).

Strategies: ``random``: the first N of the log in a seeded random order, the real-only model;
``random+prior``: the same trials, the model with the prior; ``active``: the one-at-a-time active
strategy without a prior; ``active+prior``: with ``--prior``; ``prior alone``: the prior's own ranking
of the whole pool, no real trial. ``--other-prior S`` adds ``active+prior of S`` (a wrong prior, e.g.
another shape's store); ``--reverse-prior PARAM`` adds ``active+prior, PARAM reversed`` (the prior's
P(success | Z) with PARAM reflected within its range: its trend turned around). Choosing the next
trial is timed (median and maximum), with the size of the pool.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.metrics import roc_auc_score

from eda_ros.campaign.driver import run_campaign
from eda_ros.campaign.replay_backend import ReplayBackend
from eda_ros.campaign.strategy import RobotActiveStrategy, make_strategy, top_indices
from eda_ros.commands.campaign import effective_config
from eda_ros.learn.model import ALPHA_GRID, TrainOptions, out_of_fold
from eda_ros.learn.pool import Pool
from eda_ros.learn.prior import Prior, load_prior
from eda_ros.learn.recommend import fit_robot_model
from eda_ros.learn.replay import ReplayLog
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import CampaignStore, is_store, read_store_config


class ReversedPrior:
    """A prior with one parameter's trend reversed: P(success | Z') with that parameter reflected
    within the campaign's range (low + high - value)."""

    def __init__(self, prior: Prior, name: str, cfg: CampaignConfig) -> None:
        self.prior, self.name = prior, name
        lo, hi = cfg.bounds()
        i = cfg.names.index(name)
        self.low, self.high = float(lo[i]), float(hi[i])
        self.source = f"{prior.source}, {name} reversed"

    def predict(self, names: list[str], X: np.ndarray) -> np.ndarray:
        X = np.array(X, dtype=np.float64)
        i = names.index(self.name)
        X[:, i] = self.low + self.high - X[:, i]
        return self.prior.predict(names, X)


def prior_label(path: Path) -> str:
    """``the <shape> store`` for a campaign store, else the file's name."""
    file = path / "campaign.sqlite" if path.is_dir() else path
    if is_store(file):
        return f"the {read_store_config(file).get('shape', '?')} store"
    return path.name


def ceiling(log: ReplayLog, top: int, seed: int) -> dict[str, Any]:
    """The MLP of eda-ros train on the whole log: out-of-fold AUC and real success of its top."""
    best: dict[str, Any] | None = None
    for alpha in ALPHA_GRID:
        _, p = out_of_fold(log.Z, log.success, TrainOptions(alpha=alpha, seed=seed))
        assert p is not None
        auc = float(roc_auc_score(log.success, p))
        if best is None or auc > best["auc"]:
            picks = top_indices(p, top)
            best = {"alpha": alpha, "auc": auc, "top_success": float(log.success[picks].mean())}
    assert best is not None
    return best


def evaluate(
    cfg: CampaignConfig, log: ReplayLog, pool: Pool, store: CampaignStore, prior: Any, top: int
) -> tuple[float, float]:
    """(real success of the top recommendations, ROC AUC) on the untried pool, model fitted to the
    store's trials (with ``prior`` when not None)."""
    keys, X, y = store.labelled()
    model = fit_robot_model(cfg, np.array(X), np.array(y), prior)
    stored = set(keys)
    left = [i for i, k in enumerate(pool.keys) if k not in stored]
    p = model.predict(pool.Z[left])
    truth = np.array([log.outcome(pool.keys[i])[0] for i in left])
    picks = top_indices(p, top)
    return float(truth[picks].mean()), float(roc_auc_score(truth, p))


class TimedStrategy:
    """A strategy whose choices are timed [s]."""

    def __init__(self, inner: Any, times: list[float]) -> None:
        self.inner, self.times, self.total = inner, times, inner.total

    def done(self, store: CampaignStore) -> int:
        return int(self.inner.done(store))

    def next_batch(self, store: CampaignStore, workers: int) -> list[tuple[int, int]]:
        t0 = time.perf_counter()
        out = list(self.inner.next_batch(store, workers))
        self.times.append(time.perf_counter() - t0)
        return out


def run_strategy(
    name: str, kind: str, prior: Any, eval_prior: Any, log: ReplayLog, cfg: CampaignConfig,
    budgets: list[int], seed: int, top: int, times: list[float],
) -> dict[int, tuple[float, float]]:
    """One strategy on one seed: the store grows budget by budget (the campaign resumed each time)."""
    cfg = dataclasses.replace(cfg, seed=seed)
    pool = log.pool(seed)
    out: dict[int, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        store = CampaignStore(Path(tmp) / "campaign.sqlite", cfg, "replay")
        try:
            for budget in budgets:
                strategy = make_strategy(kind, cfg, budget, pool, prior, one_at_a_time=True)
                if isinstance(strategy, RobotActiveStrategy):
                    strategy = TimedStrategy(strategy, times)  # type: ignore[assignment]
                run_campaign(cfg, "replay", dict(cfg.overrides), store, strategy, ReplayBackend(log),
                             progress=False, pool=pool)
                out[budget] = evaluate(cfg, log, pool, store, eval_prior, top)
                print(f"  {name}, seed {seed}, {budget} trials: top {top} succeed "
                      f"{100 * out[budget][0]:.0f} %, AUC {out[budget][1]:.3f}", flush=True)
        finally:
            store.close()
    return out


def plot(path: Path, summary: dict[str, dict[int, dict[str, float]]], ceil: dict[str, Any],
         prior_alone: tuple[float, float] | None, top: int, source: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.2, 4.6))
    for name, by_budget in summary.items():
        b = sorted(by_budget)
        mean = [100 * by_budget[n]["top_mean"] for n in b]
        lo = [100 * by_budget[n]["top_min"] for n in b]
        hi = [100 * by_budget[n]["top_max"] for n in b]
        line = ax.plot(b, mean, marker="o", label=name)[0]
        ax.fill_between(b, lo, hi, color=line.get_color(), alpha=0.12)
    ax.axhline(100 * ceil["top_success"], color="k", ls="--", lw=1, label="ceiling (all real trials, CV)")
    if prior_alone is not None:
        ax.axhline(100 * prior_alone[0], color="gray", ls=":", lw=1.5, label="prior alone (no real trial)")
    ax.set_xlabel("real trials run")
    ax.set_ylabel(f"real success of the top {top} recommended Z [%]")
    ax.set_title(f"recommendations after a budget of real trials\n{source}", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log", type=Path, help="a recorded real campaign (TSV or store)")
    ap.add_argument("--prior", type=Path, default=None, help="a simulated campaign's store or a model file")
    ap.add_argument("--other-prior", type=Path, nargs="+", default=[], help="wrong priors to compare")
    ap.add_argument("--reverse-prior", nargs="+", default=[], metavar="PARAM",
                    help="also the prior with PARAM's trend reversed")
    ap.add_argument("--budgets", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--top", type=int, default=100)
    ap.add_argument("--json", type=Path, default=None, help="write every figure here")
    ap.add_argument("--plot", type=Path, default=None, help="the curve as a PNG")
    ap.add_argument("--title", default=None, help="the plot's subtitle (default: the file names)")
    args = ap.parse_args()
    cfg = CampaignConfig.from_yaml()
    cfg = effective_config(dataclasses.replace(cfg, strategy="active"), {}, "active")
    log = ReplayLog.load(args.log, cfg)
    cfg = dataclasses.replace(cfg, inputs={"replay_log": log.digest})
    budgets = sorted(set(args.budgets))
    if budgets[0] < 1 or budgets[-1] + args.top > len(log):
        ap.error(f"--budgets: each within 1 .. {len(log) - args.top} (the pool holds {len(log)}, "
                 f"--top {args.top} must stay untried)")
    if (args.other_prior or args.reverse_prior) and args.prior is None:
        ap.error("--other-prior / --reverse-prior: give --prior too")
    for name in args.reverse_prior:
        if name not in cfg.names:
            ap.error(f"--reverse-prior: {name} is not a parameter ({', '.join(cfg.names)})")
    print(f"load average {os.getloadavg()[0]:.2f}; {log.source}: {len(log)} trials, "
          f"{int(log.success.sum())} succeeded")
    t0 = time.perf_counter()
    ceil = ceiling(log, args.top, 0)
    print(f"ceiling (MLP on all {len(log)} trials, 5-fold, alpha {ceil['alpha']:g}): top {args.top} succeed "
          f"{100 * ceil['top_success']:.0f} %, AUC {ceil['auc']:.3f} ({time.perf_counter() - t0:.0f} s)")
    priors: dict[str, Any] = {}
    if args.prior is not None:
        main_prior = load_prior(args.prior, cfg)
        priors["active+prior"] = main_prior
        for other in args.other_prior:
            priors[f"active+prior of {prior_label(other)}"] = load_prior(other, cfg)
        for name in args.reverse_prior:
            priors[f"active+prior, {name} reversed"] = ReversedPrior(main_prior, name, cfg)
    prior_alone = None
    if args.prior is not None:
        p = priors["active+prior"].predict(cfg.names, log.Z)
        picks = top_indices(p, args.top)
        prior_alone = (float(log.success[picks].mean()), float(roc_auc_score(log.success, p)))
        print(f"prior alone: top {args.top} succeed {100 * prior_alone[0]:.0f} %, AUC {prior_alone[1]:.3f}")
    plan: list[tuple[str, str, Any, Any]] = [("random", "grid", None, None), ("active", "active", None, None)]
    if args.prior is not None:
        plan.insert(1, ("random+prior", "grid", None, priors["active+prior"]))
        plan += [(name, "active", pr, pr) for name, pr in priors.items()]
    results: dict[str, dict[int, list[tuple[float, float]]]] = {}
    times: list[float] = []
    for name, kind, prior, eval_prior in plan:
        results[name] = {b: [] for b in budgets}
        for seed in args.seeds:
            got = run_strategy(name, kind, prior, eval_prior, log, cfg, budgets, seed, args.top, times)
            for b, v in got.items():
                results[name][b].append(v)
    summary: dict[str, dict[int, dict[str, float]]] = {}
    print(f"\nreal success of the top {args.top} on the untried pool (mean of seeds {args.seeds}, min-max) "
          f"and ROC AUC; ratio to the ceiling ({100 * ceil['top_success']:.0f} %, {ceil['auc']:.3f}):")
    print(f"{'strategy':<40} {'trials':>6} {'top %':>6} {'min-max':>9} {'ratio':>6} {'AUC':>6} {'ratio':>6}")
    for name, by_budget in results.items():
        summary[name] = {}
        for b, vals in by_budget.items():
            top_v = np.array([v[0] for v in vals])
            auc_v = np.array([v[1] for v in vals])
            s = {
                "top_mean": float(top_v.mean()), "top_min": float(top_v.min()),
                "top_max": float(top_v.max()), "auc_mean": float(auc_v.mean()),
                "top_ratio": float(top_v.mean() / ceil["top_success"]),
                "auc_ratio": float(auc_v.mean() / ceil["auc"]),
            }
            summary[name][b] = s
            print(f"{name:<40} {b:>6} {100 * s['top_mean']:>6.1f} {100 * s['top_min']:>4.0f}-"
                  f"{100 * s['top_max']:<4.0f} {s['top_ratio']:>6.3f} {s['auc_mean']:>6.3f} "
                  f"{s['auc_ratio']:>6.3f}")
    if prior_alone is not None:
        print(f"{'prior alone':<40} {0:>6} {100 * prior_alone[0]:>6.1f} {'':>9} "
              f"{prior_alone[0] / ceil['top_success']:>6.3f} {prior_alone[1]:>6.3f} "
              f"{prior_alone[1] / ceil['auc']:>6.3f}")
    if times:
        print(f"choosing the next trial from a pool of {len(log)}: median "
              f"{1e3 * float(np.median(times)):.0f} ms, max {1e3 * max(times):.0f} ms "
              f"over {len(times)} choices")
    if args.json is not None:
        args.json.write_text(json.dumps({
            "log": log.source, "prior": None if args.prior is None else str(args.prior),
            "budgets": budgets, "seeds": args.seeds, "top": args.top, "ceiling": ceil,
            "prior_alone": None if prior_alone is None
            else {"top_success": prior_alone[0], "auc": prior_alone[1]},
            "summary": {n: {str(b): v for b, v in s.items()} for n, s in summary.items()},
            "runs": {n: {str(b): v for b, v in r.items()} for n, r in results.items()},
            "choice_time_s": {"median": float(np.median(times)) if times else math.nan,
                              "max": max(times) if times else math.nan, "pool": len(log)},
        }, indent=1) + "\n")
        print(f"-> {args.json}")
    if args.plot is not None:
        title = args.title or f"{Path(log.source).name}, prior {args.prior.name if args.prior else '-'}"
        plot(args.plot, summary, ceil, prior_alone, args.top, title)
        print(f"-> {args.plot}")


if __name__ == "__main__":
    main()
