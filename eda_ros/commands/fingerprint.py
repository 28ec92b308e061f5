"""``eda-ros fingerprint STORE``: success per bin of every parameter of Z, the overall rate and the
counts; with ``--reference`` its distance to a reference fingerprint (mean absolute difference of the
bin rates, strong trends that agree); with ``--out`` a plot of both per parameter and the JSON.
Definitions in :mod:`eda_ros.learn.fingerprint`."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from eda_ros.learn.fingerprint import (
    DEFAULT_TREND_THRESHOLD,
    Comparison,
    Fingerprint,
    PairRates,
    fingerprint,
    load_reference,
    pair_rates,
    trend_label,
)
from eda_ros.learn.space import KNOWN_PARAMETERS

OUTPUTS = ("fingerprint.png", "fingerprint.json")
PACKAGED_REFERENCE = "fingerprint_square_real.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("store", type=Path, help="campaign.sqlite (or its directory) or a real-robot TSV")
    parser.add_argument(
        "--reference",
        default=None,
        help=f"reference fingerprint YAML to compare with (e.g. config/{PACKAGED_REFERENCE}, the real "
        "iiwa's square campaign; 'square' is short for that packaged file)",
    )
    parser.add_argument("--out", type=Path, default=None, help="directory for fingerprint.png and .json")
    parser.add_argument(
        "--trend-threshold",
        type=float,
        default=DEFAULT_TREND_THRESHOLD,
        help="a strong trend: |high-bin rate - low-bin rate| >= this many points "
        f"(default {DEFAULT_TREND_THRESHOLD:g})",
    )
    parser.add_argument(
        "--real-log",
        type=Path,
        default=None,
        metavar="LOG",
        help="a real campaign (TSV or store): how the store's classifier (eda-ros train) ranks its trials, "
        "ROC AUC and the real success of the --top it ranks highest",
    )
    parser.add_argument("--top", type=int, default=100, help="with --real-log: how many (default 100)")
    parser.add_argument(
        "--pair", nargs=2, metavar=("ROWS", "COLUMNS"), default=None,
        help="also the success per pair of bins of two parameters (e.g. k_x k_y), of the store and of "
        "--real-log when given: where one trend comes from in the other's bins",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument("--force", action="store_true", help="overwrite files in --out")


def _reference_path(name: str) -> Path:
    if name == "square":
        from eda_ros.config_paths import config_file

        try:
            return config_file(PACKAGED_REFERENCE)
        except FileNotFoundError as exc:
            raise ValueError(f"--reference: {exc}") from None
    return Path(name)


def _rate(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.1f}"


def _signed(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:+.1f}"


def _header(fp: Fingerprint, label: str) -> str:
    n = f"{fp.trials} trials, " if fp.trials is not None else ""
    # a reference's rates are rounded: its success count is not derivable
    ok = (
        ""
        if fp.trials is None or fp.provenance
        else f" ({round(fp.success_pct * fp.trials / 100)} succeeded)"
    )
    part = "" if fp.partial_pct is None else f", partial only {fp.partial_pct:.1f} %"
    shape = f" [{fp.shape}]" if fp.shape else ""
    text = f"{label} {fp.source}{shape}: {n}success {fp.success_pct:.1f} %{ok}{part}"
    return text + (f"\n  source: {fp.provenance}" if fp.provenance else "")


def table(
    fp: Fingerprint,
    ref: Fingerprint | None,
    cmp: Comparison | None,
    threshold: float = DEFAULT_TREND_THRESHOLD,
) -> str:
    """The readable table: one row per bin, then the trends (strong: |trend| >= ``threshold`` points)
    and the distance."""
    lines = [_header(fp, "store")]
    if ref is not None:
        lines.append(_header(ref, "reference"))
        if fp.shape and ref.shape and fp.shape != ref.shape:
            lines.append(f"note: the store's shape {fp.shape} is not the reference's {ref.shape}")
    head = f"{'parameter':<10}{'bin':>14}{'trials':>8}{'success %':>11}"
    has_partial = any(p.partial_pct is not None for p in fp.parameters)
    if has_partial:
        head += f"{'partial %':>11}"
    if ref is not None:
        head += f"{'reference %':>13}{'diff':>8}"
    ref_partial = ref is not None and any(p.partial_pct is not None for p in ref.parameters)
    if ref_partial:
        head += f"{'ref. partial %':>16}"
    lines += ["", head]
    for p in fp.parameters:
        for i, (lo, hi) in enumerate(p.bins):
            row = f"{p.name if i == 0 else '':<10}{f'{lo:g}-{hi:g}':>14}"
            row += f"{p.trials[i] if p.trials is not None else '-':>8}{_rate(p.success_pct[i]):>11}"
            if has_partial:
                row += f"{_rate(p.partial_pct[i]) if p.partial_pct is not None else '-':>11}"
            if ref is not None and cmp is not None and p.name in cmp.differences:
                row += f"{_rate(ref[p.name].success_pct[i]):>13}{_signed(cmp.differences[p.name][i]):>8}"
                ref_part = ref[p.name].partial_pct
                if ref_partial:
                    row += f"{_rate(ref_part[i]) if ref_part is not None else '-':>16}"
            lines.append(row)
    if ref is None or cmp is None:
        trends = ", ".join(
            f"{p.name} {_signed(p.trend)} ({trend_label(p.trend, threshold)})" for p in fp.parameters
        )
        lines += ["", f"trend (high - low bin, points; strong: >= {threshold:g}): {trends}"]
        return "\n".join(lines)
    lines += [
        "",
        f"trend = high-bin rate - low-bin rate [points]; strong when |trend| >= {cmp.trend_threshold:g}",
        f"{'parameter':<10}{'store':>8} {'':<8}{'reference':>11} {'':<8}  verdict",
    ]
    for t in cmp.trends:
        lines.append(
            f"{t.name:<10}{_signed(t.trend):>8} {t.label:<8}{_signed(t.reference_trend):>11} "
            f"{t.reference_label:<8}  {'agree' if t.agree else 'disagree'}"
        )
    n_ref = sum(len(ref[n].bins) for n in cmp.differences)
    lines += [
        "",
        f"distance: mean |store - reference| = {_rate(cmp.mean_abs_diff)} points over {cmp.bins_compared} "
        f"of {n_ref} bins; trends agree on {len(cmp.agreeing)} of {len(cmp.trends)} parameters"
        + (
            f" (disagree: {', '.join(t.name for t in cmp.trends if not t.agree)})"
            if len(cmp.agreeing) < len(cmp.trends)
            else ""
        ),
    ]
    if cmp.partial_bins_compared:
        lines.append(
            f"partial only: mean |store - reference| = {_rate(cmp.partial_mean_abs_diff)} points over "
            f"{cmp.partial_bins_compared} bins (reference partial only "
            f"{_rate(ref.partial_pct) if ref.partial_pct is not None else '-'} %)"
        )
    if cmp.only_here:
        lines.append(f"not in the reference: {', '.join(cmp.only_here)}")
    if cmp.only_reference:
        lines.append(f"not in the store: {', '.join(cmp.only_reference)}")
    return "\n".join(lines)


def pair_table(pairs: list[PairRates]) -> str:
    """Each source's success per pair of bins: a row per bin of the first parameter, a column per bin of
    the second, ``rate (trials)``, the sources side by side."""
    first = pairs[0]
    a, b = first.rows, first.columns
    cell = 15
    lines = [f"success % (trials) by {a.name} bin (rows) and {b.name} bin (columns)"]
    lines.append((f"{'':<12}" + "".join(f"{p.source[-(cell * len(b.bins)):]:<{cell * len(b.bins) + 2}}"
                                        for p in pairs)).rstrip())
    lines.append((f"{a.name:<12}" + "".join(
        "".join(f"{f'{lo:g}-{hi:g}':<{cell}}" for lo, hi in b.bins) + "  " for _ in pairs)).rstrip())
    for i, (lo, hi) in enumerate(a.bins):
        row = f"{f'{lo:g}-{hi:g}':<12}"
        for p in pairs:
            row += "".join(f"{f'{_rate(p.success_pct[i][j])} ({p.trials[i][j]})':<{cell}}"
                           for j in range(len(b.bins))) + "  "
        lines.append(row.rstrip())
    return "\n".join(lines)


def plot(fp: Fingerprint, ref: Fingerprint | None, path: Path) -> None:
    """Success per bin, one panel per parameter, the store beside the reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(fp.parameters)
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.8 * rows), squeeze=False, sharey=True)
    width = 0.38 if ref is not None else 0.7
    for ax, p in zip(axes.flat, fp.parameters, strict=False):
        x = list(range(len(p.bins)))
        ax.bar([i - (width / 2 if ref is not None else 0) for i in x], p.success_pct, width, label="store")
        if ref is not None and p.name in ref.names:
            ax.bar([i + width / 2 for i in x], ref[p.name].success_pct, width, label="reference")
        ax.set_xticks(x, [f"{lo:g}-{hi:g}" for lo, hi in p.bins], fontsize=8)
        unit = KNOWN_PARAMETERS[p.name][2]
        ax.set_title(f"{p.name} [{unit}]" if unit else p.name)
        ax.grid(axis="y", alpha=0.3)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("success [%]")
    axes.flat[0].legend(fontsize=8)
    title = f"{fp.source}: {fp.success_pct:.1f} %"
    if ref is not None:
        title += f"   reference: {ref.success_pct:.1f} %"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def store_sim_to_real(store: Path, log: Path, top: int) -> Any:
    """The store's classifier, trained as eda-ros train trains it, ranking the real log's trials."""
    from eda_ros.learn.prior import load_prior, sim_to_real
    from eda_ros.learn.space import CampaignConfig
    from eda_ros.learn.store import is_store, read_store_config

    file = store / "campaign.sqlite" if store.is_dir() else store
    if not is_store(file):
        raise ValueError(f"--real-log: compares a campaign store with the robot; {store} is not one")
    stored = read_store_config(file)
    cfg = CampaignConfig.from_dict({"parameters": stored["parameters"]})
    try:
        prior = load_prior(store, cfg)
    except ValueError as exc:
        raise ValueError(str(exc).replace("--prior:", "store:", 1)) from None
    return sim_to_real(prior, log, top)


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.trend_threshold) and args.trend_threshold > 0):
        raise ValueError(f"--trend-threshold: must be finite and > 0, got {args.trend_threshold:g}")
    if args.out is not None:
        if args.out.exists() and not args.out.is_dir():
            raise ValueError(f"--out: {args.out} is a file, not a directory")
        existing = [str(args.out / n) for n in OUTPUTS if (args.out / n).exists()]
        if existing and not args.force:
            raise ValueError(f"--out: {', '.join(existing)} exist(s) (use --force to overwrite)")
    ref = None if args.reference is None else load_reference(_reference_path(args.reference))
    fp = fingerprint(args.store)
    cmp = None if ref is None else fp.distance(ref, args.trend_threshold)
    blob: dict[str, Any] = {"store": fp.to_dict()["fingerprint"]}
    if ref is not None and cmp is not None:
        blob["reference"] = ref.to_dict()["fingerprint"]
        blob["comparison"] = cmp.to_dict()
    s2r = None if args.real_log is None else store_sim_to_real(args.store, args.real_log, args.top)
    if s2r is not None:
        blob["sim_to_real"] = s2r.to_dict()
    pairs = []
    if args.pair is not None:
        rows, columns = args.pair
        for source in (args.store, args.real_log):
            if source is not None:
                try:
                    pairs.append(pair_rates(source, rows, columns))
                except ValueError as exc:
                    raise ValueError(f"--pair: {exc}") from None
        blob["pair"] = [p.to_dict() for p in pairs]
    if args.json:
        print(json.dumps(blob, indent=1))
    else:
        print(table(fp, ref, cmp, args.trend_threshold))
        if pairs:
            print("\n" + pair_table(pairs))
        if s2r is not None:
            print(
                f"\nsim-to-real: the store's classifier on the {s2r.trials} trials of {s2r.log} "
                f"({100 * s2r.real_success:.1f} % succeeded): ROC AUC {s2r.roc_auc:.3f}; real success of "
                f"its top {s2r.top}: {100 * s2r.top_success:.0f} %"
            )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "fingerprint.json").write_text(json.dumps(blob, indent=1))
        plot(fp, ref, args.out / "fingerprint.png")
        if not args.json:
            print(f"fingerprint.png and fingerprint.json -> {args.out}")
    return 0
