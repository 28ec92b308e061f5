"""The ``eda-ros`` command: one entry point for users, one module per subcommand in ``eda_ros.commands``.

Bad arguments exit with code 2 and a message naming the argument; nothing runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# subcommand -> (module in eda_ros.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "report": ("report", "plots and a summary of one recorded trial bag"),
    "bags": ("bags", "a table of the recorded trials in a directory with their results"),
    "demo": ("demo", "Algorithm 1 on three pegs: summary table, scene snapshots, force/depth plots"),
    "trial": ("trial", "run one peg-in-hole trial (Algorithm 1)"),
    "sweep": ("sweep", "success over a grid of hole displacements (PNG + JSON)"),
    "trajectory": (
        "trajectory",
        "print an EDA virtual trajectory and the torques its impedance produces on the iiwa 14",
    ),
    "campaign": ("campaign", "Algorithm 1 over the stratified impedance grid (section III-B), resumable"),
    "train": ("train", "train the success classifier g(Z) on a campaign store or real-robot TSV"),
    "predict": ("predict", "P(success) of a trained model for one Z or every row of a data file"),
    "region": ("region", "feasible intervals, largest feasible box and 2-D slice maps of a model"),
    "recommend": (
        "recommend",
        "the best Z for the robot from a campaign's outcomes: P(success), box, families, parameter files",
    ),
    "fingerprint": (
        "fingerprint",
        "success per bin of every parameter of a campaign store, its distance to a reference (real robot)",
    ),
    "view": ("view", "replay a trial bag in a web page: robot, peg, hole, x0, wrench, stiffness"),
    "params": ("params", "the parameter tables of every component (markdown), generated from their schemas"),
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered by its module's ``add_arguments``."""
    parser = argparse.ArgumentParser(
        prog="eda-ros",
        description="Elementary Dynamic Actions for the KUKA LBR iiwa 14: primitives, impedance, assembly.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        module = importlib.import_module(f"eda_ros.commands.{module_name}")
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the subcommand; returns the process exit code."""
    from eda_ros.recording.bag import RecordingError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ValueError, RecordingError) as exc:  # bad input, or a bag that cannot be written
        print(f"eda-ros {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
