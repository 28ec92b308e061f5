"""``eda-ros predict``: P(success) of a trained model for one Z (``--set``) or every row of a file."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from eda_ros.learn.data import load_dataset
from eda_ros.learn.model import SuccessModel, scores

# what the metrics of --data are, by SuccessModel.trained_on_data
TRAINING_NOTE: dict[str | None, str] = {
    "same": "; the data the model was trained on: not held out",
    "changed": "; the file the model was trained on, changed since: its rows of then are not held out",
    "file": "; the file the model was trained on: not held out",
    None: "",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, help="model file from eda-ros train")
    parser.add_argument(
        "--set",
        dest="values",
        nargs="+",
        default=None,
        metavar="NAME=VALUE",
        help="one Z: every parameter of the model",
    )
    parser.add_argument("--data", type=Path, default=None, help="campaign store or TSV to predict on")
    parser.add_argument(
        "--out", type=Path, default=None, help="CSV of the rows with P(success) (with --data)"
    )
    parser.add_argument("--threshold", type=float, default=0.5, help="decision threshold for the metrics")
    parser.add_argument("--force", action="store_true", help="overwrite --out")


def parse_z(model: SuccessModel, items: list[str]) -> np.ndarray:
    """The model's input row from NAME=VALUE items; ValueError names unknown, missing or bad ones."""
    z: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--set: {item!r}: expected NAME=VALUE")
        name = name.strip()
        if name in z:
            raise ValueError(f"--set: {name}: given twice")
        try:
            z[name] = float(text)
        except ValueError:
            raise ValueError(f"--set: {name}: not a number: {text!r}") from None
        if not math.isfinite(z[name]):
            raise ValueError(f"--set: {name}: not finite: {text!r}")
    unknown = [n for n in z if n not in model.names]
    if unknown:
        raise ValueError(
            f"--set: unknown parameter(s) {', '.join(unknown)} (the model's: {', '.join(model.names)})"
        )
    missing = [n for n in model.names if n not in z]
    if missing:
        raise ValueError(f"--set: missing parameter(s) {', '.join(missing)}")
    return np.array([[z[n] for n in model.names]])


def run(args: argparse.Namespace) -> int:
    model = SuccessModel.load(args.model)
    if (args.values is None) == (args.data is None):
        raise ValueError("give exactly one of --set NAME=VALUE ... or --data FILE")
    if not 0.0 < args.threshold < 1.0:
        raise ValueError(f"--threshold: must be within (0, 1), got {args.threshold}")
    if args.out is not None and args.data is None:
        raise ValueError("--out: only with --data (a single --set Z prints its probability)")
    if args.values is not None:
        p_one = float(model.predict(parse_z(model, args.values))[0])
        print(f"P(success) = {p_one:.4f}")
        return 0
    data = load_dataset(args.data)
    model.check_names(data.names, str(args.data))
    p = model.predict(model.columns(data.names, data.X))
    if args.out is not None:
        if args.out.is_dir():
            raise ValueError(f"--out: {args.out} is a directory")
        if args.out.exists() and not args.force:
            raise ValueError(f"--out: {args.out} exists (use --force to overwrite)")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([*data.names, *(["success"] if data.y is not None else []), "p_success"])
            for i in range(len(data)):
                w.writerow(
                    [*data.X[i].tolist(), *([int(data.y[i])] if data.y is not None else []), f"{p[i]:.6f}"]
                )
        print(f"{len(data)} predictions -> {args.out}")
    print(
        f"{len(data)} rows: mean P(success) {p.mean():.4f}, "
        f"{int((p >= args.threshold).sum())} predicted feasible"
    )
    if data.y is not None:
        s = scores(data.y, p, args.threshold)
        print(
            f"on {args.data} ({len(data)} rows{TRAINING_NOTE[model.trained_on_data(data)]}): "
            f"ROC AUC {s['roc_auc']:.3f}, balanced accuracy {s['balanced_accuracy']:.3f}, "
            f"F1 {s['f1']:.3f}, Brier {s['brier']:.3f} ({s['positives']}/{s['n']} succeeded)"
        )
    return 0
