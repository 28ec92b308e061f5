"""``eda-ros recommend``: the Z to run on the robot, from a campaign's outcomes or a trained model.

SOURCE is a campaign directory or store (a replayed, real or simulated campaign: the robot model of
:mod:`eda_ros.learn.recommend` is fitted to its outcomes, with the prior the campaign ran with, or
``--prior``), a real-robot TSV, or a model file of ``eda-ros train`` (no uncertainty). The candidates are
the campaign grid's Z, or with ``--pool LOG`` the Z of that log the campaign has not tried.

Prints the top K with P(success) and its standard deviation (``--json``: a list of objects with the
parameters by name and ``p``, ``p_sd``), the largest feasible box and the impedance families. ``--out
DIR`` writes ``recommendations.json``, ``region.json``, ``families.json``, ``families.png`` and, per
recommendation, ``rankNN_params.yaml`` (the sequences' align_stiffness / align_damping: ``eda-ros trial
--params FILE``) and ``rankNN_impedance.yaml`` (a CartesianImpedance message:
``ros2 topic pub --once /eda/impedance eda_ros_msgs/msg/CartesianImpedance "$(cat FILE)"``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from eda_ros.learn.region import Classifier

DEFAULT_TOP = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "source", type=Path,
        help="campaign directory or store, real-robot TSV, or model file of eda-ros train",
    )
    parser.add_argument(
        "--pool", type=Path, default=None, metavar="LOG",
        help="recommend among this log's Z that the campaign has not tried (a TSV or a store)",
    )
    prior = parser.add_mutually_exclusive_group()
    prior.add_argument(
        "--prior", type=Path, default=None,
        help="a simulated campaign's store or model as the prior (default: the one the campaign ran with)",
    )
    prior.add_argument("--no-prior", action="store_true", help="ignore the prior the campaign ran with")
    parser.add_argument("--top", type=int, default=DEFAULT_TOP, help=f"how many (default {DEFAULT_TOP})")
    parser.add_argument(
        "--threshold", type=float, default=0.5, help="feasible: P(success) >= this (box and families)"
    )
    parser.add_argument("--json", action="store_true", help="print the recommendations as JSON only")
    parser.add_argument("--out", type=Path, default=None, help="directory for the files (see above)")
    parser.add_argument("--force", action="store_true", help="overwrite files in --out")


@dataclass
class _Source:
    """What recommends: the classifier, the campaign it speaks of, the keys and Z it tried."""

    model: Classifier
    cfg: Any
    tried_keys: set[tuple[int, int]]
    with_sd: bool
    summary: str


def _campaign_of_store(file: Path) -> Any:
    from eda_ros.learn.space import CampaignConfig
    from eda_ros.learn.store import read_store_config

    stored = read_store_config(file)
    return CampaignConfig.from_dict({"parameters": stored["parameters"], "seed": stored.get("seed", 0)})


def _prior_of_store(directory: Path, file: Path, cfg: Any) -> Any:
    """The prior a campaign ran with (its saved model beside the store), None if it ran without."""
    from eda_ros.commands.campaign import PRIOR_NAME
    from eda_ros.learn.prior import load_prior
    from eda_ros.learn.store import read_store_meta

    meta = read_store_meta(file, "prior")
    if meta is None:
        return None
    model = directory / meta.get("model", PRIOR_NAME)
    if not model.exists():
        raise ValueError(
            f"{file}: the campaign ran with the prior {meta.get('source')}, whose model {model} is missing "
            "(give --prior, or --no-prior)"
        )
    return load_prior(model, cfg)


def _load(args: argparse.Namespace) -> _Source:
    from eda_ros.learn.data import load_dataset
    from eda_ros.learn.model import SuccessModel
    from eda_ros.learn.prior import load_prior
    from eda_ros.learn.recommend import fit_robot_model
    from eda_ros.learn.space import CampaignConfig
    from eda_ros.learn.store import is_store

    path: Path = args.source
    file = path / "campaign.sqlite" if path.is_dir() else path
    if not file.exists():
        raise ValueError(f"{path}: no such campaign, log or model file")
    if is_store(file):
        cfg = _campaign_of_store(file)
        data = load_dataset(file)
        tried = _store_keys(file)
    else:
        try:
            model = SuccessModel.load(file)
        except ValueError:
            model = None
        if model is not None:
            if args.prior is not None or args.no_prior:
                raise ValueError("--prior/--no-prior: a model file carries no campaign to refit")
            cfg = CampaignConfig.from_dict({"parameters": {n: {"bins": model.bins[n]} for n in model.names}})
            return _Source(model, cfg, set(), False, f"model {file} ({model.trained_on or 'unknown data'})")
        cfg = CampaignConfig.from_yaml()
        data = load_dataset(file)
        tried = set()
    if data.y is None:
        raise ValueError(f"{path}: no outcomes to recommend from")
    missing = [n for n in cfg.names if n not in data.names]
    if missing:
        raise ValueError(f"{path}: parameters {', '.join(missing)} missing")
    X = data.X[:, [data.names.index(n) for n in cfg.names]]
    for i, z in enumerate(X):
        try:
            cfg.cell_of_z([float(v) for v in z])
        except ValueError as exc:
            raise ValueError(f"{path}: trial {i + 1}: {exc}") from None
    if args.prior is not None:
        prior = load_prior(args.prior, cfg)
    elif args.no_prior or not is_store(file):
        prior = None
    else:
        prior = _prior_of_store(file.parent, file, cfg)
    robot = fit_robot_model(cfg, X, data.y, prior)
    with_prior = (
        f", prior {prior.source} (posterior weight {robot.model.prior_weight:.2f})" if prior else ", no prior"
    )
    summary = f"{path}: {robot.n_trials} trials, {robot.n_success} succeeded{with_prior}"
    return _Source(robot, cfg, tried, True, summary)


def _store_keys(file: Path) -> set[tuple[int, int]]:
    import sqlite3

    db = sqlite3.connect(f"file:{file}?mode=ro", uri=True)
    try:
        return {(int(c), int(s)) for c, s in db.execute("SELECT cell, sample FROM trials")}
    finally:
        db.close()


def _candidates(args: argparse.Namespace, src: _Source) -> tuple[np.ndarray, str]:
    from eda_ros.learn.pool import Pool
    from eda_ros.learn.replay import ReplayLog

    if args.pool is None:
        pool = Pool.of_grid(src.cfg)
        return pool.Z, f"the {len(pool)} Z of the campaign's grid"
    try:
        log = ReplayLog.load(args.pool, src.cfg)
    except ValueError as exc:
        raise ValueError(str(exc).replace("--log:", "--pool:", 1)) from None
    left = [i for i, k in enumerate(log.keys) if k not in src.tried_keys]
    if not left:
        raise ValueError(f"--pool: every Z of {args.pool} has been tried")
    return log.Z[left], f"the {len(left)} untried Z of {args.pool} (of {len(log)})"


def _check_out(args: argparse.Namespace, k: int) -> None:
    if args.out is None:
        return
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out: {args.out} is a file, not a directory")
    names = ["recommendations.json", "region.json", "families.json", "families.png"]
    names += [f"rank{i:02d}_{what}.yaml" for i in range(1, k + 1) for what in ("params", "impedance")]
    existing = [n for n in names if (args.out / n).exists()]
    if existing and not args.force:
        raise ValueError(f"--out: {args.out / existing[0]} exists (use --force to overwrite)")


def run(args: argparse.Namespace) -> int:
    from eda_ros.learn.recommend import best, families
    from eda_ros.learn.region import find_region

    if args.top < 1:
        raise ValueError(f"--top: must be >= 1, got {args.top}")
    if not (math.isfinite(args.threshold) and 0.0 < args.threshold < 1.0):
        raise ValueError(f"--threshold: must be within (0, 1), got {args.threshold:g}")
    _check_out(args, args.top)
    src = _load(args)
    X, what = _candidates(args, src)
    if args.top > len(X):
        raise ValueError(f"--top: {args.top} recommendations, but there are only {len(X)} candidates")
    if src.with_sd:
        p, sd = src.model.predict_sd(X)  # type: ignore[attr-defined]
    else:
        p, sd = src.model.predict(X), None
    recs = best(src.cfg.names, X, p, sd, args.top)
    if args.json:
        print(json.dumps([r.to_dict() for r in recs], indent=1))
    else:
        print(src.summary)
        print(f"the top {len(recs)} of {what}:")
        print("rank " + " ".join(f"{n:>7}" for n in src.cfg.names) + "       p    p_sd")
        for i, r in enumerate(recs, 1):
            sd_text = "    -" if r.sd is None else f"{r.sd:7.3f}"
            print(f"{i:>4} " + " ".join(f"{r.z[n]:7.4g}" for n in src.cfg.names) + f" {r.p:7.3f} {sd_text}")
    region = find_region(src.model, args.threshold)
    feasible = X[p >= args.threshold]
    fam = families(src.cfg, feasible)
    if not args.json:
        _print_region(region, src.cfg.names)
        _print_families(fam, len(feasible), src.cfg.names)
    if args.out is not None:
        _write(args.out, recs, region, fam, feasible, src.cfg)
        print(f"recommendations, region, families and {2 * len(recs)} parameter files -> {args.out}",
              file=sys.stderr if args.json else sys.stdout)
    return 0


def _print_region(region: Any, names: list[str]) -> None:
    if region.box is None:
        print(f"no feasible box (P >= {region.threshold:g}; best sampled {region.best_sampled:.3f})")
        return
    print(f"largest feasible box (P >= {region.threshold:g}, min P in it {region.min_probability:.3f}):")
    for n, (lo, hi) in zip(names, region.box, strict=True):
        print(f"  {n:>7}: [{lo:.4g}, {hi:.4g}]")


def _print_families(fam: Any, n_feasible: int, names: list[str]) -> None:
    if fam is None:
        print(f"families: too few feasible candidates ({n_feasible})")
        return
    print(
        f"{len(fam.sizes)} families of the {n_feasible} feasible candidates "
        f"(silhouette {fam.silhouette:.2f}):"
    )
    for i, (c, n) in enumerate(zip(fam.centres, fam.sizes, strict=True), 1):
        print(f"  {i}: {n:>5} Z, centre " + " ".join(f"{k}={c[k]:.4g}" for k in names))


def _write(out: Path, recs: list[Any], region: Any, fam: Any, feasible: np.ndarray, cfg: Any) -> None:
    from eda_ros.learn.recommend import impedance_message, sequence_parameters
    from eda_ros.sequencer import SEQUENCES

    out.mkdir(parents=True, exist_ok=True)
    (out / "recommendations.json").write_text(json.dumps([r.to_dict() for r in recs], indent=1) + "\n")
    (out / "region.json").write_text(json.dumps(region.to_dict(), indent=1) + "\n")
    (out / "families.json").write_text(json.dumps([] if fam is None else fam.to_dict(), indent=1) + "\n")
    base = dict(SEQUENCES["protocol"][1].from_values({}).values)
    for i, r in enumerate(recs, 1):
        params = sequence_parameters(r.z, base)
        head = f"# rank {i}: P(success) {r.p:.3f}" + ("" if r.sd is None else f" +- {r.sd:.3f}") + "\n"
        (out / f"rank{i:02d}_params.yaml").write_text(
            head + "# eda-ros trial --params FILE (the sequences' alignment and insertion impedance)\n"
            + yaml.safe_dump({k: [float(v) for v in vals] for k, vals in params.items()}, sort_keys=True)
        )
        (out / f"rank{i:02d}_impedance.yaml").write_text(
            head
            + '# ros2 topic pub --once /eda/impedance eda_ros_msgs/msg/CartesianImpedance "$(cat FILE)"\n'
            + yaml.safe_dump(impedance_message(params), sort_keys=False)
        )
    _plot_families(out / "families.png", fam, feasible, cfg)


def _plot_families(path: Path, fam: Any, feasible: np.ndarray, cfg: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if fam is None:
        ax.text(0.5, 0.5, f"too few feasible Z ({len(feasible)}) for families", ha="center", va="center")
        ax.set_axis_off()
    else:
        for i in range(len(fam.sizes)):
            pts = fam.pca[fam.labels == i]
            ax.scatter(pts[:, 0], pts[:, 1], s=6, label=f"family {i + 1} ({fam.sizes[i]})")
        ax.set_xlabel(f"PC 1 ({100 * fam.explained[0]:.0f} % of the variance)")
        ax.set_ylabel(f"PC 2 ({100 * fam.explained[1]:.0f} %)")
        ax.set_title("impedance families of the feasible Z (K-means, PCA of the unit cube)")
        ax.legend(markerscale=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
