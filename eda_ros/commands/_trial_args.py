"""Arguments shared by ``eda-ros trial`` and ``eda-ros sweep``: shape and ``--set key=value`` overrides."""

from __future__ import annotations

import argparse
from typing import Any

from eda_ros.sequencer import ALGORITHM1_SCHEMA, Algorithm1Params
from eda_ros.trial.runner import SHAPES


def add_shape_and_overrides(parser: argparse.ArgumentParser) -> None:
    """--shape and --set."""
    parser.add_argument("--shape", required=True, choices=SHAPES, help="workpiece")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override an Algorithm 1 parameter (YAML value syntax; repeatable); keys: "
        + ", ".join(sorted(ALGORITHM1_SCHEMA.params)),
    )


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """Checked overrides; ValueError names the key."""
    overrides = ALGORITHM1_SCHEMA.parse_overrides(items)
    Algorithm1Params.from_values(overrides)
    return overrides
