"""``eda-ros trial``: one peg-in-hole trial (Algorithm 1 or the campaign protocol), in-process lockstep by
default."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from eda_ros.commands._trial_args import (
    add_shape_and_overrides,
    add_sim_settings,
    parse_overrides,
    sim_config,
)
from eda_ros.commands.view import add_view_port, serve
from eda_ros.recording import bag_dir
from eda_ros.trial import TrialResult, TrialSpec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of one trial."""
    add_shape_and_overrides(parser)
    add_sim_settings(parser)
    parser.add_argument(
        "--hole-offset-mm",
        nargs=2,
        type=float,
        default=[0.0, 0.0],
        metavar=("DX", "DY"),
        help="hole displacement from its nominal position [mm]",
    )
    parser.add_argument("--hole-yaw-deg", type=float, default=0.0, help="hole yaw error [deg]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated sensor noise")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    parser.add_argument(
        "--bag",
        type=Path,
        default=None,
        metavar="DIR",
        help="write a rosbag2 (MCAP) bag of the trial into DIR/<trial id>",
    )
    parser.add_argument(
        "--view",
        action="store_true",
        help="show the trial live in a web page (http://127.0.0.1:PORT); the page stays up after it",
    )
    add_view_port(parser, "--view-port")
    parser.add_argument("--view-for", type=float, default=None, metavar="SECONDS",
                        help="with --view: serve the page this long after the trial (default: until Ctrl-C)")
    parser.add_argument(
        "--ros",
        action="store_true",
        help="run the real nodes as separate processes over DDS (lockstep) instead of in-process",
    )
    parser.add_argument(
        "--robot-profile",
        default="sim",
        metavar="NAME",
        help="with --ros: the robot stack whose interfaces the nodes speak (sim, kuka_drivers, "
        "lbr_fri_ros2_stack, or a profile YAML path; the simulator then behaves as that stack)",
    )


def spec_from_args(args: argparse.Namespace) -> TrialSpec:
    """The validated trial specification (ValueError names the argument)."""
    dx, dy = args.hole_offset_mm
    spec = TrialSpec(
        args.shape,
        dx * 1e-3,
        dy * 1e-3,
        math.radians(args.hole_yaw_deg),
        args.seed,
        parse_overrides(args.overrides, args.sequence, args.params_file),
        sequence=args.sequence,
    )
    try:
        spec.validate()
    except ValueError as exc:
        flags = {"hole_dx": "--hole-offset-mm", "hole_dy": "--hole-offset-mm", "hole_yaw": "--hole-yaw-deg",
                 "seed": "--seed"}
        flag = flags.get(str(exc).split(":", 1)[0])
        raise ValueError(f"{flag}: {exc}" if flag else str(exc)) from None
    return spec


def print_summary(r: TrialResult) -> None:
    """A short human-readable result."""
    verdict = "SUCCESS" if r.success else ("PARTIAL" if r.partial_success else "FAILURE")
    dx, dy = r.hole_offset_mm
    ratio = r.sim_time_s / max(r.wall_time_s, 1e-9)
    print(f"{r.shape}: {verdict} - {r.reason}")
    if r.fault:
        print(f"  FAULT, no outcome to learn from: {r.fault}")
    print(f"  hole offset ({dx:+.1f}, {dy:+.1f}) mm, yaw {r.hole_yaw_deg:+.1f} deg")
    print(f"  depth {r.final_depth_mm:.1f} mm (ground truth {r.true_depth_mm:.1f} mm)")
    print(f"  max |F| {r.max_force_n:.1f} N (estimated from joint torques)")
    print(f"  sim {r.sim_time_s:.2f} s in {r.wall_time_s:.2f} s wall ({ratio:.1f}x real time)")
    print("  states: " + " -> ".join(f"{s}@{t:.2f}" for t, s in r.timeline))


def run(args: argparse.Namespace) -> int:
    """Run the trial; exit 0 on success, 1 on failure, 3 if the --ros nodes could not run it."""
    spec = spec_from_args(args)
    if args.robot_profile != "sim" and not args.ros:
        raise ValueError("--robot-profile: needs --ros (the in-process trial is the simulator's own profile)")
    sim = sim_config(args.sim_settings, args.calibrated)
    if args.ros and (args.sim_settings or args.calibrated):
        flag = "--sim" if args.sim_settings else "--calibrated"
        raise ValueError(f"{flag}: in-process only; with --ros set the sim_bridge node's parameters")
    if args.view_for is not None and not (args.view and args.view_for > 0):
        raise ValueError(f"--view-for: needs --view and a positive number of seconds, got {args.view_for!r}")
    if args.ros:
        if spec.sequence != "algorithm1":
            raise ValueError("--sequence: the primitive_sequencer node runs algorithm1 only; drop --ros")
        if args.view:
            raise ValueError("--view: shows the in-process trial; for --ros use RViz or Foxglove")
        if args.bag is not None:
            raise ValueError("--bag: with --ros, record with `ros2 run eda_ros trial_recorder` alongside")
        from eda_ros.trial.ros_runner import run_ros_trial

        try:
            res = run_ros_trial(spec, robot_profile=args.robot_profile)
        except (RuntimeError, TimeoutError) as exc:  # a node failed or timed out: not the trial's outcome
            print(f"eda-ros trial: {exc}", file=sys.stderr)
            return 3
        if args.json:
            print(json.dumps(res.to_dict()))
        else:
            verdict = "SUCCESS" if res.success else "FAILURE"
            print(f"{res.shape} (ROS nodes over DDS, robot profile {res.robot_profile}): {verdict} - "
                  f"{res.reason}")
            print(
                f"  depth {res.final_depth_mm:.1f} mm (ground truth {res.true_depth_mm:.1f} mm), "
                f"sim {res.sim_time_s:.2f} s in {res.wall_time_s:.1f} s wall; logs {res.logs}"
            )
        return 0 if res.success else 1
    bag = None
    if args.bag is not None:
        dx, dy = args.hole_offset_mm
        bag = bag_dir(args.bag, f"{spec.shape}_{dx:+.1f}_{dy:+.1f}_seed{spec.seed}")
        if bag.exists():
            raise ValueError(f"--bag: {bag} exists already")
    from eda_ros.nodes.trial_bag import record_trial
    from sim_bridge.world import SimWorld

    if not args.view:
        with SimWorld(sim) as world:
            plain = record_trial(spec, bag, world=world)
        report(args, plain, bag)
        return 0 if plain.success else 1
    from eda_ros.visual.sampler import TrialSampler
    from eda_ros.visual.viewer import open_view

    view = open_view(spec.shape, spec.hole_dx, spec.hole_dy, spec.hole_yaw, port=args.view_port)
    result: TrialResult | None = None
    try:
        sampler = TrialSampler()
        view.follow(sampler.samples, sampler.timeline)
        print(f"trial view: {view.url}", file=sys.stderr, flush=True)
        with SimWorld(sim) as world:
            result = record_trial(spec, bag, world=world, on_step=sampler)
        report(args, result, bag)
        print(f"trial view: {view.url} shows the trial (time slider); Ctrl-C quits", file=sys.stderr,
              flush=True)
        serve(args.view_for)
    except KeyboardInterrupt:
        pass
    finally:
        view.close()
    if result is None:
        return 130
    return 0 if result.success else 1


def report(args: argparse.Namespace, result: TrialResult, bag: Path | None) -> None:
    """Print the result (JSON or a summary) and the bag's path."""
    if bag is not None and not args.json:
        print(f"bag: {bag}")
    if args.json:
        print(json.dumps(result.to_dict()), flush=True)
    else:
        print_summary(result)
        sys.stdout.flush()
