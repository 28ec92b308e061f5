"""``eda-ros demo``: the main demo (the virtual trajectory printout until the peg-in-hole trial lands)."""

from __future__ import annotations

import argparse

from eda_ros.commands import trajectory


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Same options as ``eda-ros trajectory``."""
    trajectory.add_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the demo."""
    return trajectory.run(args)
