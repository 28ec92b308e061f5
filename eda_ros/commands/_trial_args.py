"""Arguments shared by ``eda-ros trial`` and ``eda-ros sweep``: shape, sequence and ``--set key=value``
overrides of the sequence's parameters."""

from __future__ import annotations

import argparse
from typing import Any

from eda_ros.sequencer import SEQUENCES
from eda_ros.trial.runner import SHAPES


def add_shape_and_overrides(
    parser: argparse.ArgumentParser, sequence_default: str | None = "algorithm1"
) -> None:
    """--shape, --sequence (``sequence_default`` None: the caller's config decides) and --set."""
    parser.add_argument("--shape", required=True, choices=SHAPES, help="workpiece")
    parser.add_argument(
        "--sequence",
        choices=tuple(SEQUENCES),
        default=sequence_default,
        help="algorithm1 (the paper's Algorithm 1) or protocol (the authors' real-robot campaign protocol, "
        f"config/campaign_protocol.yaml); default: {sequence_default or 'the campaign config'}",
    )
    keys = {name: ", ".join(sorted(params.SCHEMA.params)) for name, (_, params) in SEQUENCES.items()}
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter of the sequence (YAML value syntax; repeatable); keys: "
        + "; ".join(f"{name}: {k}" for name, k in keys.items()),
    )


def parse_overrides(items: list[str], sequence: str = "algorithm1") -> dict[str, Any]:
    """Checked overrides of ``sequence``'s parameters; ValueError names the key."""
    params = SEQUENCES[sequence][1]
    overrides = params.SCHEMA.parse_overrides(items)
    params.from_values(overrides)
    return overrides
