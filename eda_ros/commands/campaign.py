"""``eda-ros campaign``: the campaign protocol (or Algorithm 1) over the stratified parameter grid of
``config/campaign.yaml``.

Trials run on worker processes (``--backend local``) or Ray actors (``--backend ray``), one PyBullet
world each; the driver (:mod:`eda_ros.campaign.driver`) writes each result to ``OUT/campaign.sqlite`` in
its own transaction as it arrives. Re-running the same command resumes: keys (cell, sample) already
stored are skipped, so a killed run loses nothing and duplicates nothing. ``--strategy grid`` runs the
keys in the grid's seeded order; ``--strategy active`` picks them by model uncertainty. Both draw the
same trial for a key, so they may share a store.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

from eda_ros.campaign.backend_base import DEFAULT_RETRIES
from eda_ros.campaign.backends import BACKENDS
from eda_ros.learn.space import DEFAULT_CONFIG, STRATEGIES, CampaignConfig

STORE_NAME = "campaign.sqlite"
PRIOR_NAME = "prior.joblib"  # the prior's model, beside the store of a campaign run with --prior
ROBOT_LIFT_DISTANCE = 0.175  # [m] the protocol's step 6 on a robot: the authors' application lifts this


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eda_ros.commands._trial_args import add_shape_and_overrides
    from eda_ros.commands.view import add_view_port

    add_shape_and_overrides(parser, sequence_default=None, shape_required=False)
    parser.add_argument(
        "--out", type=Path, default=None, help=f"campaign directory (holds {STORE_NAME}); required"
    )
    parser.add_argument(
        "--status", type=Path, default=None, metavar="DIR",
        help="print the counts of a campaign directory (succeeded, failed, faulted, left) and exit",
    )
    parser.add_argument(
        "--retries", type=int, default=DEFAULT_RETRIES,
        help=f"runs of a key again after a faulted trial, then skipped (default {DEFAULT_RETRIES})",
    )
    parser.add_argument(
        "--config", type=Path, default=None, help=f"campaign YAML (default: the packaged {DEFAULT_CONFIG})"
    )
    parser.add_argument(
        "--workers", type=int, default=None,
        help="parallel trials (default: the CPU count; replay: one, a robot runs one trial at a time)",
    )
    parser.add_argument(
        "--backend", choices=BACKENDS, default="local", help="worker processes here or Ray actors"
    )
    parser.add_argument(
        "--ray-address",
        default=None,
        help="Ray cluster to join (default: $RAY_ADDRESS, else a local Ray instance of --workers CPUs)",
    )
    parser.add_argument(
        "--limit",
        type=int,
        default=None,
        help="grid: run only the first N trial keys; active: stop when the store holds N trials",
    )
    parser.add_argument(
        "--strategy", choices=STRATEGIES, default=None, help="sampling strategy (default: the config's)"
    )
    parser.add_argument(
        "--log",
        type=Path,
        default=None,
        help="--backend replay: the recorded campaign that answers the trials (a real-robot TSV in the "
        "authors' format, or a campaign store); the strategy chooses among its Z",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="the campaign's seed (default: the config's): the Z of every key, the run order of the grid "
        "and of a replayed log, the active strategies' draws",
    )
    parser.add_argument(
        "--prior",
        type=Path,
        default=None,
        help="--strategy active: a simulated campaign's store (or an eda-ros train model) whose "
        "P(success | Z) is the prior of the model fitted to this campaign's outcomes",
    )
    parser.add_argument(
        "--until-stable",
        action="store_true",
        help="--strategy active on a robot or with --prior: also stop when the top recommendations "
        "no longer change (see docs/learning.md)",
    )
    parser.add_argument(
        "--robot-profile", default=None, metavar="NAME_OR_PATH",
        help="--backend ros: the robot stack the running nodes drive (a robot profile; default sim)",
    )
    parser.add_argument(
        "--write-profile", type=Path, default=None, metavar="PATH",
        help="write a copy of --robot-profile whose limits below the sequence's (path deviation, Cartesian "
        "speeds, control force) are raised to its values (to review, then pass to the launch file and "
        "--robot-profile), and exit",
    )
    parser.add_argument(
        "--confirm-first", action="store_true",
        help="--backend ros: wait for the operator (Enter, or --resume) before the first trial",
    )
    parser.add_argument(
        "--view", action="store_true",
        help="--backend ros: a live page with the trial in progress in 3-D and the campaign's success "
        "per bin filling in (open the printed URL)",
    )
    add_view_port(parser, "--view-port")
    parser.add_argument(
        "--namespace", default="", metavar="NS",
        help="--backend ros, --pause, --resume: the ROS namespace of the eda_ros nodes (robot.launch.py "
        "namespace:=NS), e.g. /robot1; default the root",
    )
    operator = parser.add_mutually_exclusive_group()
    operator.add_argument(
        "--pause", action="store_true", help="pause the campaign running on the robot after its trial"
    )
    operator.add_argument("--resume", action="store_true", help="resume the paused campaign")
    parser.add_argument(
        "--force", action="store_true", help="delete an existing store in --out and start over"
    )
    parser.add_argument(
        "--bags",
        type=Path,
        default=None,
        help="record a rosbag2 bag of every trial into this directory (cell<N>_sample<M>; ~5-10 MB and "
        "several times the wall time per trial); the store keeps each path",
    )


def trial_inputs() -> dict[str, str]:
    """sha256 (16 hex digits) of what decides a trial besides the campaign config: the simulator's
    settings (the defaults with the overrides of sim_bridge.yaml), its workpieces file and the robot URDF."""
    from sim_bridge.config import SimConfig

    sim = SimConfig.from_yaml()
    settings = json.dumps(sim.as_dict(), sort_keys=True).encode()
    files = {"workpieces.yaml": sim.resolve(sim.workpieces_file), "urdf": sim.urdf_path()}
    digests = {"sim_bridge.yaml": hashlib.sha256(settings).hexdigest()[:16]}
    digests.update({name: hashlib.sha256(path.read_bytes()).hexdigest()[:16] for name, path in files.items()})
    return digests


def effective_config(
    cfg: CampaignConfig, cli_overrides: dict[str, Any], strategy: str | None, sequence: str | None = None
) -> CampaignConfig:
    """``cfg`` as the store identifies it: the sequence (``sequence``, else the config's), every value of
    its parameters the trials use, validated (the config's and the command line's overrides over the
    sequence's config file, one spelling per value), the simulator settings (checked against
    ``SimConfig``) and the digests of the simulator's files (:func:`trial_inputs`). A ``--set`` of a key
    that the campaign's parameters set per trial (align_stiffness, align_damping) is refused: Z would
    replace it."""
    from eda_ros.learn.space import check_not_set_by_z
    from eda_ros.sequencer import SEQUENCES
    from sim_bridge.world import SimConfig

    check_not_set_by_z("--set ", cli_overrides, cfg.names)
    seq = sequence or cfg.sequence
    try:
        values = SEQUENCES[seq][1].from_values({**cfg.overrides, **cli_overrides}).values
    except ValueError as exc:
        raise ValueError(f"overrides: {exc}") from None
    SimConfig.from_yaml().replaced(cfg.simulator)  # ValueError names the key
    return dataclasses.replace(
        cfg, strategy=strategy or cfg.strategy, overrides=dict(values), inputs=trial_inputs(), sequence=seq
    )


def _namespace(text: str) -> str:
    """``--namespace`` as an absolute ROS namespace ('' for the root); ValueError naming the flag."""
    if not text or text == "/":
        return ""
    ns = "/" + text.strip("/")
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(ns)
    except InvalidNamespaceException as exc:
        why = str(exc).splitlines()[0]
        raise ValueError(f"--namespace: {text!r} is not a ROS namespace ({why})") from None
    return ns


def _packaged_reference(shape: str) -> Any:
    """The real robot's fingerprint of ``shape`` shipped with the package (the square's), else None."""
    from eda_ros.commands.fingerprint import PACKAGED_REFERENCE
    from eda_ros.config_paths import config_file
    from eda_ros.learn.fingerprint import load_reference

    return load_reference(config_file(PACKAGED_REFERENCE)) if shape == "square" else None


def status(directory: Path) -> str:
    """The counts of the campaign in ``directory``: trials succeeded and failed, faulted attempts (and
    the keys they left without an outcome), and the keys left of the campaign's pool."""
    from eda_ros.learn.store import is_store, read_store_config, read_store_meta

    path = directory / STORE_NAME if directory.is_dir() else directory
    if not is_store(path):
        raise ValueError(f"--status: {directory}: no campaign store ({STORE_NAME})")
    import sqlite3

    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        ok, failed, errors = db.execute(
            "SELECT COALESCE(SUM(success = 1 AND (error IS NULL OR error = 0)), 0), "
            "COALESCE(SUM(success != 1 AND (error IS NULL OR error = 0)), 0), "
            "COALESCE(SUM(error = 1), 0) FROM trials"
        ).fetchone()
        has_faults = db.execute("SELECT name FROM sqlite_master WHERE name = 'faults'").fetchone()
        faults = open_keys = 0
        if has_faults:
            faults = db.execute("SELECT COUNT(*) FROM faults").fetchone()[0]
            open_keys = db.execute(
                "SELECT COUNT(*) FROM (SELECT DISTINCT cell, sample FROM faults EXCEPT "
                "SELECT cell, sample FROM trials)"
            ).fetchone()[0]
    finally:
        db.close()
    cfg = read_store_config(path)
    pool = read_store_meta(path, "pool_size")
    if pool is None:
        pool = 1
        for spec in cfg["parameters"].values():
            pool *= len(spec["bins"])
        pool *= int(cfg.get("samples_per_cell", 1))
    stored = int(ok) + int(failed) + int(errors)
    text = (
        f"{path} [{cfg.get('shape', '?')}]: {ok} succeeded, {failed} failed, {faults} faulted attempts "
        f"({open_keys} keys without an outcome yet), {int(pool) - stored} of {pool} left"
    )
    return text + (f"; {errors} trials raised in the simulator" if errors else "")


def _check_flags(args: argparse.Namespace, namespace: str) -> None:
    """The flags of a campaign run that need no configuration; ValueError naming the flag."""
    for flag, value in (("--shape", args.shape), ("--out", args.out)):
        if value is None:
            raise ValueError(f"{flag}: required (or --status DIR)")
    for flag, number, least in (("--retries", args.retries, 0), ("--seed", args.seed, 0),
                                ("--workers", args.workers, 1), ("--limit", args.limit, 1)):
        if number is not None and number < least:
            raise ValueError(f"{flag}: must be >= {least}, got {number}")
    if args.backend in ("replay", "ros") and args.workers not in (None, 1):
        raise ValueError(f"--workers: a robot runs one trial at a time, got {args.workers}")
    if args.backend != "ros":
        for flag, given in (("--robot-profile", args.robot_profile), ("--confirm-first", args.confirm_first),
                            ("--view", args.view), ("--namespace", namespace)):
            if given:
                raise ValueError(f"{flag}: only with --backend ros")
    if args.ray_address and args.backend != "ray":
        raise ValueError("--ray-address: only with --backend ray")
    if args.log is not None and args.backend != "replay":
        raise ValueError("--log: only with --backend replay")
    if args.backend == "replay" and args.log is None:
        raise ValueError("--backend replay: needs --log FILE (the recorded campaign that answers)")
    if args.backend == "replay" and args.bags is not None:
        raise ValueError("--bags: a replayed trial records no bag")


def _check_profile_limits(profile: Any, sequence: str) -> None:
    """Refuse a robot profile whose caps lower the sequence's limits (``CAMPAIGN_LIMITS``), which would
    stop or hold back its motions: a stopped trial is a fault
    (:attr:`eda_ros.sequencer.SequenceMachine.fault`), so no trial that jams would ever be labelled."""
    from eda_ros.robot_profile import caps_below
    from eda_ros.sequencer import controller_config

    cut = caps_below(profile, dataclasses.asdict(controller_config(sequence)))
    if cut:
        raise ValueError(
            f"--robot-profile {profile.name}: its limits would stop the {sequence} sequence's motions "
            f"or hold them back (a stopped trial is stored as a fault, not as an outcome): "
            f"{'; '.join(cut)}. Write a copy with the sequence's values (--write-profile PATH), check it "
            f"against the robot's safety configuration, and pass PATH to the launch file and to "
            f"--robot-profile (docs/robot_campaign.md)"
        )


def _write_profile(args: argparse.Namespace) -> int:
    """--write-profile PATH: the robot profile with the sequence's limits (``CAMPAIGN_LIMITS``)."""
    from eda_ros.robot_profile import raised_profile_text
    from eda_ros.sequencer import controller_config

    if args.robot_profile is None:
        raise ValueError("--write-profile: needs --robot-profile NAME_OR_PATH (the profile to copy)")
    if args.write_profile.exists():
        raise ValueError(f"--write-profile: {args.write_profile} exists (not overwritten)")
    sequence = args.sequence or CampaignConfig.from_yaml(args.config).sequence
    values = dataclasses.asdict(controller_config(sequence))
    args.write_profile.write_text(raised_profile_text(args.robot_profile, values))
    print(f"{args.write_profile}: {args.robot_profile} with the {sequence} sequence's limits; "
          f"check them against the robot's safety configuration before a campaign")
    return 0


def _robot_backend(
    args: argparse.Namespace, path: Path, total: int, profile: Any, sequence: str, namespace: str
) -> Any:
    """The ROS backend with its operator (the terminal when there is one) and, with ``--view``, its page."""
    from eda_ros.campaign.operator import Operator
    from eda_ros.campaign.ros_backend import RosBackend

    interactive = sys.stdin is not None and sys.stdin.isatty()
    page = None
    if args.view:
        from eda_ros.campaign.live_page import CampaignPage

        page = CampaignPage(args.shape, path, total, profile, _packaged_reference(args.shape), args.view_port)
    from eda_ros.robot_profile import profile_path

    return RosBackend(Operator(interactive, args.confirm_first), sequence, page=page, namespace=namespace,
                      robot_profile=profile_path(args.robot_profile or "sim"))


def run(args: argparse.Namespace) -> int:
    from eda_ros.campaign.backend_base import Backend
    from eda_ros.campaign.backends import make_backend
    from eda_ros.campaign.driver import run_campaign
    from eda_ros.campaign.replay_backend import ReplayBackend
    from eda_ros.campaign.strategy import RobotActiveStrategy, make_strategy
    from eda_ros.commands._trial_args import parse_overrides
    from eda_ros.learn.store import CampaignStore

    if args.status is not None:
        print(status(args.status))
        return 0
    namespace = _namespace(args.namespace)
    if args.pause or args.resume:
        from eda_ros.campaign.operator import request_pause

        print(request_pause(args.pause, namespace=namespace))
        return 0
    if args.write_profile is not None:
        return _write_profile(args)
    _check_flags(args, namespace)
    cfg = CampaignConfig.from_yaml(args.config)
    if args.seed is not None:
        cfg = dataclasses.replace(cfg, seed=args.seed)
    workers = args.workers or os.cpu_count() or 1
    sequence = args.sequence or cfg.sequence
    overrides = parse_overrides(args.overrides, sequence, args.params_file)
    if args.backend == "ros":
        if sequence != "protocol":
            raise ValueError(f"--sequence: a campaign on the robot runs the protocol, got {sequence}")
        # the robot is not reset between trials: step 6 lifts the peg out of the hole for the next START
        overrides = {"lift_distance": ROBOT_LIFT_DISTANCE, **overrides}
    cfg = effective_config(cfg, overrides, args.strategy, sequence)
    log = pool = None
    if args.log is not None:
        from eda_ros.learn.replay import ReplayLog

        log = ReplayLog.load(args.log, cfg)
        pool = log.pool(cfg.seed)
        # a replayed store is identified by its log, not by the simulator's files
        cfg = dataclasses.replace(cfg, inputs={"replay_log": log.digest})
    robot_profile = None
    if args.backend == "ros":
        from eda_ros.robot_profile import load_profile

        if args.bags is not None:
            raise ValueError("--bags: with --backend ros, record with the trial_recorder node")
        robot_profile = load_profile(args.robot_profile or "sim")  # ValueError names the field
        _check_profile_limits(robot_profile, sequence)
        # a robot's store is identified by the robot stack, not by the simulator's files
        cfg = dataclasses.replace(cfg, inputs={"robot_profile": robot_profile.name})
    if args.limit is not None and pool is not None and args.limit > len(pool):
        raise ValueError(f"--limit: {args.limit} trials, but the log holds {len(pool)}")
    if args.until_stable and (
        cfg.strategy != "active" or (args.prior is None and args.backend not in ("replay", "ros"))
    ):
        raise ValueError("--until-stable: only with --strategy active, on a robot or with --prior")
    prior = None
    if args.prior is not None:
        from eda_ros.learn.prior import load_prior

        if cfg.strategy != "active":
            raise ValueError("--prior: only with --strategy active")
        prior = load_prior(args.prior, cfg, cfg.seed)
    base = dict(cfg.overrides)
    if args.backend == "ros":
        from eda_ros.campaign.ros_backend import goal_overrides

        try:  # what an /eda/assemble goal cannot carry is refused before anything runs
            goal_overrides(base, cfg.sequence)
        except ValueError as exc:
            raise ValueError(f"--set {exc}") from None
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} is a file, not a campaign directory")
    path = out / STORE_NAME
    if args.force:
        for suffix in ("", "-wal", "-shm"):
            Path(str(path) + suffix).unlink(missing_ok=True)
    bag_dir = None
    if args.bags is not None:
        from eda_ros.recording.bag import check_bag_target

        if args.bags.exists() and not args.bags.is_dir():
            raise ValueError(f"--bags: {args.bags} is not a directory")
        check_bag_target(args.bags / "probe")  # writable, with room for bags (RecordingError: exit 2)
        bag_dir = str(args.bags.resolve())
    out.mkdir(parents=True, exist_ok=True)
    store = CampaignStore(path, cfg, args.shape)
    try:
        store.set_meta("pool_size", len(pool) if pool is not None else cfg.n_trials)
        if prior is not None:  # eda-ros recommend OUT finds it here, trained once
            prior.model.save(out / PRIOR_NAME)
            store.set_meta("prior", {"source": prior.source, "model": PRIOR_NAME, "digest": prior.digest})
        strategy = make_strategy(
            cfg.strategy, cfg, args.limit, pool, prior, one_at_a_time=args.backend in ("replay", "ros"),
            until_stable=args.until_stable,
        )
        done = strategy.done(store)
        of = f"{len(pool)} trials of the log {log.source}" if log is not None and pool is not None else (
            f"{cfg.n_trials} trials in {cfg.n_cells} cells"
        )
        with_prior = f", prior {prior.source}" if prior is not None else ""
        sys.stderr.write(
            f"campaign {store.config_hash} ({cfg.strategy}, {args.backend}{with_prior}): {of}; running "
            f"{strategy.total - done} of {strategy.total} ({done} already in {path})\n"
        )
        summary = None
        stopped = False  # Ctrl-C: the trial in progress ended (held, a fault), the store consistent
        if done < strategy.total:
            backend: Backend
            if log is not None:
                backend = ReplayBackend(log)
            elif robot_profile is not None:
                backend = _robot_backend(args, path, strategy.total, robot_profile, cfg.sequence, namespace)
            else:
                backend = make_backend(
                    args.backend, min(workers, strategy.total - done), args.ray_address
                )
            try:
                summary = run_campaign(
                    cfg, args.shape, base, store, strategy, backend, bag_dir=bag_dir, pool=pool,
                    retries=args.retries,
                )
            except KeyboardInterrupt:
                stopped = True
            finally:
                backend.close()
        count, ok = store.count(), store.successes()
    finally:
        store.close()
    size = len(pool) if pool is not None else cfg.n_trials
    print(f"{path}: {count} trials stored, {ok} succeeded; {size - count} of the campaign left")
    if stopped:
        held = ", the trial in progress ended held and stored as a fault" if robot_profile is not None else ""
        print(f"stopped by the operator (Ctrl-C){held}; re-run the same command to continue")
        return 130
    if isinstance(strategy, RobotActiveStrategy) and strategy.stable:
        print(f"stopped: the top {strategy.top} recommendations no longer change (--until-stable)")
    if summary is not None:
        lost = f", {summary.resubmitted} resubmitted after a lost worker" if summary.resubmitted else ""
        dup = f", {summary.duplicates} duplicate results dropped" if summary.duplicates else ""
        print(f"this run: {summary.ran} trials in {summary.wall_time_s:.1f} s{lost}{dup}")
        if summary.faulted:
            skipped = ", ".join(f"cell {c} sample {s}" for c, s in summary.skipped)
            print(f"{summary.faulted} faulted attempts stored as faults, not outcomes"
                  + (f"; skipped after {args.retries} retries: {skipped}" if skipped else ""))
    return 0
