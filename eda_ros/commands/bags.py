"""``eda-ros bags DIR``: a table of the trial bags in DIR with their results.

Reads each bag's ``trial.json`` (or ``metadata.yaml`` custom_data when the sidecar is missing); no
messages are read.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import yaml


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the table."""
    parser.add_argument("dir", type=Path, help="directory holding one bag directory per trial")


def trial_info(bag: Path) -> dict[str, Any] | None:
    """Id, result, counts and completeness of one bag directory, None if it is not a bag."""
    sidecar = bag / "trial.json"
    if sidecar.is_file():
        try:
            data = json.loads(sidecar.read_text(encoding="utf-8"))
        except (ValueError, OSError):
            data = None
        if isinstance(data, dict):
            done = data.get("complete") is not False  # a killed bag's counts are those at its opening
            result = data.get("result")
            return {"name": bag.name, "result": result if isinstance(result, dict) else None,
                    "complete": data.get("complete"), "messages": data.get("message_count") if done else None,
                    "duration_s": data.get("duration_ns", 0) * 1e-9 if done else None}
    meta = bag / "metadata.yaml"
    if not meta.is_file():
        return None
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except (yaml.YAMLError, OSError, UnicodeDecodeError):
        doc = None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        return {"name": bag.name, "result": None, "complete": None, "messages": None, "duration_s": None,
                "unreadable": True}
    raw = (info.get("custom_data") or {}).get("result", "null")
    try:
        result = json.loads(raw) if isinstance(raw, str) else None
    except ValueError:
        result = None
    duration = info.get("duration")
    return {"name": bag.name, "result": result if isinstance(result, dict) else None, "complete": None,
            "messages": info.get("message_count"),
            "duration_s": duration.get("nanoseconds", 0) * 1e-9 if isinstance(duration, dict) else None}


COLUMNS = ("bag", "trial", "shape", "outcome", "dur [s]", "max F [N]", "msgs", "reason")
RIGHT_ALIGNED = {"dur [s]", "max F [N]", "msgs"}


def table_row(row: dict[str, Any]) -> list[str]:
    """The cells of one bag in COLUMNS order ('?' where a count is not known, '-' where nothing is)."""
    r = row["result"] or {}
    outcome = "success" if r.get("success") else "partial" if r.get("partial_success") else (
        "failure" if r else "unreadable" if row.get("unreadable") else "no result")
    if row["complete"] is False:
        outcome += "*"
    max_f = f"{r['max_force']:.1f}" if isinstance(r.get("max_force"), int | float) else "-"
    duration = "?" if row["duration_s"] is None else f"{row['duration_s']:.2f}"
    messages = "?" if row["messages"] is None else str(row["messages"])
    return [row["name"], str(r.get("trial_id", "-")), str(r.get("shape", "-")), outcome, duration, max_f,
            messages, str(r.get("reason", "-"))]


def format_table(cells: list[list[str]]) -> list[str]:
    """Lines of a table with COLUMNS as header, each column as wide as its widest cell."""
    rows = [list(COLUMNS), *cells]
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
    return [
        " ".join(
            (cell.rjust(w) if name in RIGHT_ALIGNED else cell.ljust(w))
            for cell, w, name in zip(row, widths, COLUMNS, strict=True)
        ).rstrip()
        for row in rows
    ]


def run(args: argparse.Namespace) -> int:
    """Print the table; ValueError (exit 2) if DIR is not a directory."""
    if not args.dir.is_dir():
        raise ValueError(f"{args.dir}: not a directory")
    rows = [info for bag in sorted(args.dir.iterdir()) if bag.is_dir() and (info := trial_info(bag))]
    if not rows:
        print(f"no bags in {args.dir}")
        return 0
    for line in format_table([table_row(row) for row in rows]):
        print(line)
    if any(row["complete"] is False for row in rows):
        print("* bag not closed cleanly (recorder killed or still running): `eda-ros report BAG` recovers "
              "its messages; '?' = not counted")
    return 0
