"""``eda-ros report BAG``: PNG plots and a one-screen summary of a recorded trial.

Plots (matplotlib, Agg): estimated wrench |F| vs time with the force-condition threshold, insertion depth
vs time, TCP x vs x0 per axis (ControllerState), sequencer state timeline (SequencerState). A plot whose
topic is missing from the bag is skipped with a note.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from eda_ros.recording.reader import TrialBag, read_bag

WRENCH_TOPICS = ("/eda/external_wrench", "/sim/contact_wrench")
DEPTH_TOPIC = "/sim/insertion_depth"
CONTROLLER_TOPIC = "/eda/controller_state"
SEQUENCER_TOPIC = "/eda/sequencer/state"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the report."""
    parser.add_argument("bag", type=Path, help="bag directory (or .mcap file)")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default: BAG/report)")
    parser.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="force-condition threshold [N] (default: the trial's force_threshold, else 15)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite plots already in --out")


def _force(msg: Any) -> float:
    """|F| [N] of a Wrench, WrenchStamped or anything with ``.wrench``/``.force``."""
    wrench = getattr(msg, "wrench", msg)
    f = wrench.force
    return math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z)


def _depth(msg: Any) -> float:
    """Depth [m] of a std_msgs/Float64 (``data``) or a message with ``depth``."""
    return float(getattr(msg, "data", getattr(msg, "depth", float("nan"))))


def _series(bag: TrialBag, topic: str, value: Any, t0: int) -> tuple[list[float], list[float]]:
    items = bag.messages(topic)
    return [(t - t0) * 1e-9 for t, _ in items], [value(m) for _, m in items]


PLOTS = ("force.png", "depth.png", "x_vs_x0.png", "states.png")


def trial_threshold(bag: TrialBag) -> float:
    """The trial's force_threshold [N] (its result, else the bag's custom data), else 15 N."""
    for source in (bag.result or {}, bag.custom_data):
        params = source.get("parameters") if isinstance(source, dict) else None
        if isinstance(params, str):
            try:
                params = json.loads(params)
            except ValueError:
                params = None
        if isinstance(params, dict) and isinstance(params.get("force_threshold"), int | float):
            return float(params["force_threshold"])
    return 15.0


def render(bag: TrialBag, out: Path, threshold: float) -> tuple[list[Path], list[str]]:
    """Write the PNGs into ``out``; returns (written files, notes about skipped plots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    t0 = bag.start_ns or 0
    written: list[Path] = []
    notes: list[str] = []

    def save(fig: Any, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)

    wrench_topic = next((t for t in WRENCH_TOPICS if bag.counts.get(t)), None)
    if wrench_topic is not None or bag.counts.get(SEQUENCER_TOPIC):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        if wrench_topic is not None:
            ts, fs = _series(bag, wrench_topic, _force, t0)
            label = wrench_topic
        else:
            ts, fs = _series(bag, SEQUENCER_TOPIC, lambda m: float(m.force), t0)
            label = f"{SEQUENCER_TOPIC}.force"
        ax.plot(ts, fs, label=label)
        ax.axhline(threshold, color="r", linestyle="--", label=f"threshold {threshold:g} N")
        ax.set(xlabel="t [s]", ylabel="|F| [N]", title="estimated contact force")
        ax.legend()
        save(fig, "force.png")
    else:
        notes.append(f"force plot skipped: none of {', '.join(WRENCH_TOPICS)}, {SEQUENCER_TOPIC} recorded")

    if bag.counts.get(DEPTH_TOPIC) or bag.counts.get(SEQUENCER_TOPIC):
        topic = DEPTH_TOPIC if bag.counts.get(DEPTH_TOPIC) else SEQUENCER_TOPIC
        ts, ds = _series(bag, topic, _depth, t0)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(ts, [1e3 * d for d in ds])
        ax.set(xlabel="t [s]", ylabel="depth [mm]", title=f"insertion depth ({topic})")
        save(fig, "depth.png")
    else:
        notes.append(f"depth plot skipped: {DEPTH_TOPIC} and {SEQUENCER_TOPIC} not recorded")

    if bag.counts.get(CONTROLLER_TOPIC):
        items = bag.messages(CONTROLLER_TOPIC)
        ts = [(t - t0) * 1e-9 for t, _ in items]
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for ax, axis in zip(axes, "xyz", strict=True):
            ax.plot(ts, [getattr(m.x.position, axis) for _, m in items], label="x (TCP)")
            ax.plot(ts, [getattr(m.x0.position, axis) for _, m in items], "--", label="x0")
            ax.set_ylabel(f"{axis} [m]")
            ax.legend(loc="best")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title("TCP pose x vs virtual trajectory x0 (world)")
        save(fig, "x_vs_x0.png")
    else:
        notes.append(f"x vs x0 plot skipped: {CONTROLLER_TOPIC} not recorded")

    if bag.counts.get(SEQUENCER_TOPIC):
        items = bag.messages(SEQUENCER_TOPIC)
        states = list(dict.fromkeys(m.state for _, m in items))
        fig, ax = plt.subplots(figsize=(8, 0.6 * len(states) + 1.5))
        ax.step([(t - t0) * 1e-9 for t, _ in items], [states.index(m.state) for _, m in items], where="post")
        ax.set_yticks(range(len(states)), states)
        ax.set(xlabel="t [s]", title="sequencer state")
        save(fig, "states.png")
    else:
        notes.append(f"state timeline skipped: {SEQUENCER_TOPIC} not recorded")
    return written, notes


def summary(bag: TrialBag) -> str:
    """One screen of text: duration, counts, result, max force, final depth."""
    lines = [f"bag: {bag.path} ({'complete' if bag.complete else 'PARTIAL (recovered)'}, {bag.reader})"]
    if bag.start_ns is not None and bag.end_ns is not None:
        lines.append(f"duration: {(bag.end_ns - bag.start_ns) * 1e-9:.3f} s, {bag.message_count} messages")
    for topic, count in sorted(bag.counts.items()):
        lines.append(f"  {topic:32s} {count:8d}  {bag.topics[topic].msgtype}")
    result = bag.result
    if result:
        keys = ("trial_id", "shape", "success", "partial_success", "reason", "duration")
        lines.append("result: " + ", ".join(f"{k}={result[k]}" for k in keys if k in result))
    else:
        lines.append("result: none recorded")
    wrench_topic = next((t for t in WRENCH_TOPICS if bag.counts.get(t)), None)
    if wrench_topic:
        peak = max(_force(m) for _, m in bag.messages(wrench_topic))
        lines.append(f"max |F|: {peak:.2f} N ({wrench_topic})")
    elif result and "max_force" in result:
        lines.append(f"max |F|: {result['max_force']:.2f} N (trial result)")
    if bag.counts.get(DEPTH_TOPIC):
        lines.append(f"final depth: {1e3 * _depth(bag.messages(DEPTH_TOPIC)[-1][1]):.2f} mm")
    elif result and "final_depth" in result:
        lines.append(f"final depth: {1e3 * result['final_depth']:.2f} mm (trial result)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the summary and write the plots; ValueError (exit 2) if there is no bag at BAG."""
    try:
        bag = read_bag(args.bag)
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from exc
    out = args.out or (args.bag if args.bag.is_dir() else args.bag.parent) / "report"
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} is not a directory")
    existing = [str(out / name) for name in PLOTS if (out / name).exists()]
    if existing and not args.force:
        raise ValueError(f"--out: {', '.join(existing)} exist(s) (use --force to overwrite)")
    threshold = trial_threshold(bag) if args.threshold is None else args.threshold
    print(summary(bag))
    written, notes = render(bag, out, threshold)
    for note in notes:
        print(f"note: {note}")
    for path in written:
        print(f"wrote {path}")
    return 0
