"""``eda-ros region``: feasible intervals, the largest feasible box and 2-D slice maps of a model.

With ``--out``: ``region.json``, ``region.png`` (every slice in one figure) and one ``slice_A_B.png``
per pair; ``--trials`` (a campaign store or TSV) draws the trials as points on the slices."""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

from eda_ros.learn.data import load_dataset
from eda_ros.learn.model import SuccessModel
from eda_ros.learn.region import find_region
from eda_ros.learn.region_plot import overview_figure, slice_figure


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, help="model file from eda-ros train")
    parser.add_argument(
        "--threshold", type=float, default=0.5, help="feasible: P(success) >= c (default 0.5)"
    )
    parser.add_argument("--ticks", type=int, default=41, help="grid ticks per parameter for the box search")
    parser.add_argument("--out", type=Path, default=None, help="directory for region.json and slice PNGs")
    parser.add_argument(
        "--pairs", nargs="+", default=None, metavar="A,B", help="parameter pairs to map (default: every pair)"
    )
    parser.add_argument(
        "--trials", type=Path, default=None, metavar="DATA",
        help="campaign store (directory or campaign.sqlite) or TSV whose trials are drawn on the slices",
    )
    parser.add_argument("--force", action="store_true", help="overwrite files in --out")


def run(args: argparse.Namespace) -> int:
    model = SuccessModel.load(args.model)
    if args.ticks < 3:
        raise ValueError(f"--ticks: must be >= 3, got {args.ticks}")
    pairs: list[tuple[str, str]] = []
    if args.pairs is None:
        pairs = list(itertools.combinations(model.names, 2))
    else:
        for item in args.pairs:
            a, _, b = item.partition(",")
            bad = [n for n in (a, b) if n not in model.names]
            if bad or a == b:
                raise ValueError(f"--pairs: {item!r}: need two different names of {', '.join(model.names)}")
            pairs.append((a, b))
    if args.out is not None:
        if args.out.exists() and not args.out.is_dir():
            raise ValueError(f"--out: {args.out} is a file, not a directory")
        targets = [args.out / "region.json", args.out / "region.png",
                   *(args.out / f"slice_{a}_{b}.png" for a, b in pairs)]
        existing = [str(t) for t in targets if t.exists()]
        if existing and not args.force:
            shown = ", ".join(existing[:3]) + (" ..." if len(existing) > 3 else "")
            verb = "exists" if len(existing) == 1 else "exist"
            raise ValueError(f"--out: {shown} {verb} (use --force to overwrite)")
    trials = None
    if args.trials is not None:
        if args.out is None:
            raise ValueError("--trials: draws on the slice maps, give --out too")
        trials = load_dataset(args.trials)
        model.check_names(trials.names, "--trials")
    region = find_region(model, args.threshold, args.ticks)
    if region.box is None and region.best_sampled >= args.threshold:
        print(
            f"no feasible box on the grid of {args.ticks} ticks per parameter: P(success) >= "
            f"{args.threshold:g} only off its ticks (best sampled {region.best_sampled:.3f}, on the grid "
            f"{region.min_probability:.3f}); more --ticks may find one"
        )
    elif region.box is None:
        print(f"no Z with P(success) >= {args.threshold:g} found (best {region.best_sampled:.3f})")
    else:
        print(
            f"largest feasible box (P >= {args.threshold:g}; "
            f"min P on its check grid {region.min_probability:.3f}):"
        )
        for n, (lo, hi), iv in zip(model.names, region.box, region.slice_intervals.values(), strict=True):
            runs = ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in iv) or "-"
            print(f"  {n:>7}: box [{lo:.4g}, {hi:.4g}]   feasible through the centre: {runs}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "region.json").write_text(json.dumps(region.to_dict(), indent=1))
        overview_figure(model, region, pairs, args.out / "region.png", trials)
        for a, b in pairs:
            slice_figure(model, region, a, b, args.out / f"slice_{a}_{b}.png", trials)
        print(f"region.json, region.png and {len(pairs)} slice maps -> {args.out}")
    return 0 if region.box is not None else 1
