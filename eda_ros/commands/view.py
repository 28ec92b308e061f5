"""``eda-ros view BAG``: replay a recorded trial in a web page (robot, peg, hole, x0, wrench, stiffness)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from eda_ros.visual.viewer import DEFAULT_PORT


def add_view_port(parser: argparse.ArgumentParser, flag: str = "--port") -> None:
    """The port option of the page (shared with ``eda-ros trial --view``)."""
    parser.add_argument(flag, type=int, default=DEFAULT_PORT, metavar="PORT",
                        help=f"TCP port of the page on 127.0.0.1 (default {DEFAULT_PORT})")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """BAG and the page's options."""
    parser.add_argument("bag", type=Path, help="a trial bag directory (eda-ros trial --bag, trial_recorder)")
    add_view_port(parser)
    parser.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                        help="samples per second of bag time shown on the slider (default 50)")
    parser.add_argument("--for", dest="duration", type=float, default=None, metavar="SECONDS",
                        help="stop serving after this many seconds (default: until Ctrl-C)")


def serve(duration: float | None) -> None:
    """Keep the process (and the page's server thread) alive for ``duration`` [s] or until Ctrl-C."""
    deadline = None if duration is None else time.monotonic() + duration
    while deadline is None or time.monotonic() < deadline:
        time.sleep(0.2)


def run(args: argparse.Namespace) -> int:
    """Read the bag, serve the page; exit 0 when stopped."""
    from eda_ros.nodes.bag_replay import read_bag_trial
    from eda_ros.recording import read_bag
    from eda_ros.visual.viewer import open_view

    if not args.bag.is_dir():
        raise ValueError(f"bag: {args.bag} is not a bag directory")
    if args.duration is not None and not args.duration > 0:
        raise ValueError(f"--for: expected a positive number of seconds, got {args.duration!r}")
    trial = read_bag_trial(read_bag(args.bag), args.rate)
    view = open_view(trial.shape, *trial.hole_offset, trial.hole_yaw, port=args.port)
    try:
        view.set_samples(trial.samples, trial.timeline)
        print(f"{args.bag.name}: {len(trial.samples)} samples over {trial.samples[-1].t:.2f} s; "
              f"open {view.url} (Ctrl-C quits)", flush=True)
        serve(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        view.close()
    sys.stdout.flush()
    return 0
