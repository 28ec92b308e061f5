"""``eda-ros train``: the success classifier g_theta(Z) from a campaign store or a real-robot TSV."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from eda_ros.learn.data import Dataset, load_dataset
from eda_ros.learn.model import ALPHA_GRID, TrainOptions, train


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", type=Path, help="campaign.sqlite (or its directory) or a real-robot TSV")
    parser.add_argument("--out", type=Path, required=True, help="model file to write (joblib)")
    parser.add_argument("--hidden", type=int, nargs="+", default=[32, 32], help="hidden layer sizes")
    parser.add_argument("--folds", type=int, default=5, help="stratified cross-validation folds (default 5)")
    parser.add_argument(
        "--alpha",
        type=float,
        default=None,
        help="L2 weight penalty of the MLP (default: the best of "
        f"{', '.join(f'{a:g}' for a in ALPHA_GRID)} by cross-validated ROC AUC)",
    )
    parser.add_argument("--max-iter", type=int, default=2000, help="MLP training epochs at most")
    parser.add_argument("--seed", type=int, default=0, help="seed of the split, oversampling and weights")
    parser.add_argument("--no-oversample", action="store_true", help="train on the data as it is")
    parser.add_argument(
        "--skip-bad", action="store_true", help="skip malformed TSV rows (reported) instead of failing"
    )
    parser.add_argument("--force", action="store_true", help="overwrite --out")


def _bins_from_store(path: Path) -> dict[str, list[list[float]]] | None:
    from eda_ros.learn.store import is_store, read_store_config

    file = path / "campaign.sqlite" if path.is_dir() else path
    if not is_store(file):
        return None
    return {n: spec["bins"] for n, spec in read_store_config(file)["parameters"].items()}


def _default_bins(data: Dataset) -> dict[str, list[list[float]]] | None:
    """The packaged campaign's bins if every parameter of ``data`` lies inside them (a log of the same
    grid); else None, and the model keeps the data's own range (``region`` then searches only there)."""
    from eda_ros.learn.space import CampaignConfig

    cfg = CampaignConfig.from_yaml()
    known = {p.name: [list(b) for b in p.bins] for p in cfg.parameters}
    for i, n in enumerate(data.names):
        if n not in known or len(data) == 0:
            return None
        if data.X[:, i].min() < known[n][0][0] or data.X[:, i].max() > known[n][-1][1]:
            return None
    return {n: known[n] for n in data.names}


def run(args: argparse.Namespace) -> int:
    if args.out.is_dir():
        raise ValueError(f"--out: {args.out} is a directory, not a model file")
    if args.out.exists() and not args.force:
        raise ValueError(f"--out: {args.out} exists (use --force to overwrite)")
    if args.folds < 2:
        raise ValueError(f"--folds: must be >= 2, got {args.folds}")
    if not args.hidden or min(args.hidden) < 1:
        raise ValueError(f"--hidden: layer sizes must be >= 1, got {args.hidden}")
    if args.max_iter < 1:
        raise ValueError(f"--max-iter: must be >= 1, got {args.max_iter}")
    if args.alpha is not None and not (math.isfinite(args.alpha) and args.alpha >= 0.0):
        raise ValueError(f"--alpha: must be finite and >= 0, got {args.alpha:g}")
    data = load_dataset(args.data, args.skip_bad)
    opts = TrainOptions(
        tuple(args.hidden),
        args.max_iter,
        args.alpha,
        folds=args.folds,
        seed=args.seed,
        oversample=not args.no_oversample,
    )
    bins: dict[str, list[list[float]]] | None = _bins_from_store(args.data) or _default_bins(data)
    if bins is not None and len(bins) != len(data.names):
        bins = None
    n_pos = int(data.y.sum()) if data.y is not None else 0
    print(
        f"{data.source}: {len(data)} trials, {n_pos} succeeded ({100 * n_pos / max(len(data), 1):.1f} %), "
        f"parameters {' '.join(data.names)}"
    )
    model = train(data, opts, bins)
    m = model.metrics
    if m.get("folds", 0):

        def f(k: str) -> str:
            return "nan" if math.isnan(m[k]) else f"{m[k]:.3f}"

        if "alpha_cv_auc" in m:
            tried = ", ".join(f"{a}: {auc:.3f}" for a, auc in m["alpha_cv_auc"].items())
            print(f"L2 penalty alpha {m['alpha']:g}, the best CV ROC AUC of {tried}")
        print(
            f"{m['folds']}-fold stratified CV (out of fold): ROC AUC {f('roc_auc')}, balanced accuracy "
            f"{f('balanced_accuracy')}, F1 {f('f1')}, Brier {f('brier')}"
            + (" (oversampled: probabilities not calibrated)" if opts.oversample else "")
        )
    else:
        print(m.get("note", "no cross-validation"))
    model.save(args.out)
    print(f"model -> {args.out}")
    return 0
