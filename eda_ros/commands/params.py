"""``eda-ros params``: the parameter tables of every component, generated from their schemas.

``eda-ros params [COMPONENT]`` prints the markdown table(s); ``--write FILE`` regenerates the tables
between the ``<!-- params:COMPONENT -->`` and ``<!-- /params -->`` markers of a markdown file (e.g.
docs/parameters.md) and ``--check FILE`` exits with code 1 naming each table that differs.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

from eda_ros.params import Schema

END_MARKER = "<!-- /params -->"
_BLOCK = re.compile(r"<!-- params:([a-z0-9_]+) -->\n(.*?)" + re.escape(END_MARKER), re.DOTALL)


def _controller() -> Schema:
    from eda_ros.controller.config import ControllerConfig

    return ControllerConfig.schema()


def _sim_bridge() -> Schema:
    from sim_bridge.config import node_schema

    return node_schema()


def _algorithm1() -> Schema:
    from eda_ros.sequencer import ALGORITHM1_SCHEMA

    return ALGORITHM1_SCHEMA


def _protocol() -> Schema:
    from eda_ros.sequencer import PROTOCOL_SCHEMA

    return PROTOCOL_SCHEMA


def _primitive_sequencer() -> Schema:
    from eda_ros.nodes.primitive_sequencer import NODE_SCHEMA

    return NODE_SCHEMA


def _trial_recorder() -> Schema:
    from eda_ros.nodes.trial_recorder import NODE_SCHEMA

    return NODE_SCHEMA


def _trial_visualizer() -> Schema:
    from eda_ros.nodes.trial_visualizer import SCHEMA

    return SCHEMA


#: component -> its schema (imported on use: the nodes' modules import rclpy)
COMPONENTS: dict[str, Callable[[], Schema]] = {
    "impedance_controller": _controller,
    "sim_bridge": _sim_bridge,
    "algorithm1": _algorithm1,
    "campaign_protocol": _protocol,
    "primitive_sequencer": _primitive_sequencer,
    "trial_recorder": _trial_recorder,
    "trial_visualizer": _trial_visualizer,
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The component, or a markdown file to write or check."""
    parser.add_argument(
        "component", nargs="?", choices=tuple(COMPONENTS), help="one component (default: all)"
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--write", type=Path, metavar="FILE", help="regenerate the tables between markers")
    group.add_argument("--check", type=Path, metavar="FILE", help="exit 1 if a table between markers differs")


def table(component: str) -> str:
    """The markdown table of ``component``'s parameters; ValueError for an unknown component."""
    if component not in COMPONENTS:
        raise ValueError(f"component: must be one of {', '.join(COMPONENTS)}; got {component!r}")
    return COMPONENTS[component]().markdown()


def regenerate(text: str) -> str:
    """``text`` with every marked table replaced by the current one (ValueError names an unknown one)."""
    return _BLOCK.sub(lambda m: f"<!-- params:{m.group(1)} -->\n{table(m.group(1))}{END_MARKER}", text)


def stale_tables(text: str) -> list[str]:
    """The components whose marked table in ``text`` differs from the schema."""
    return [m.group(1) for m in _BLOCK.finditer(text) if m.group(2) != table(m.group(1))]


def run(args: argparse.Namespace) -> int:
    """Print, write or check the tables."""
    file: Path | None = args.write or args.check
    if file is None:
        names = [args.component] if args.component else list(COMPONENTS)
        print("\n".join(f"## {name}\n\n{table(name)}" for name in names), end="")
        return 0
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{file}: cannot read: {exc.strerror}") from None
    if not _BLOCK.search(text):
        raise ValueError(f"{file}: no <!-- params:COMPONENT --> ... {END_MARKER} block")
    if args.write:
        file.write_text(regenerate(text), encoding="utf-8")
        return 0
    stale = stale_tables(text)
    if stale:
        print(
            f"{file}: out of date for {', '.join(stale)}: run eda-ros params --write {file}", file=sys.stderr
        )
        return 1
    return 0
