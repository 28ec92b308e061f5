"""``eda-ros campaign``: Algorithm 1 over the stratified parameter grid of ``config/campaign.yaml``.

Trials run in spawned worker processes (one PyBullet world each); the driver writes each result to
``OUT/campaign.sqlite`` in its own transaction as it arrives. Re-running the same command resumes: keys
(cell, sample) already stored are skipped, so a killed run loses nothing and duplicates nothing.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from eda_ros.learn.space import DEFAULT_CONFIG, STRATEGIES, CampaignConfig, overrides_for
from eda_ros.learn.store import CampaignStore

STORE_NAME = "campaign.sqlite"
_WORLD: Any = None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eda_ros.commands._trial_args import add_shape_and_overrides

    add_shape_and_overrides(parser)
    parser.add_argument("--out", type=Path, required=True, help=f"campaign directory (holds {STORE_NAME})")
    parser.add_argument(
        "--config", type=Path, default=Path(DEFAULT_CONFIG), help="campaign YAML (default %(default)s)"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="parallel trials")
    parser.add_argument(
        "--limit", type=int, default=None, help="run only the first N trial keys of the campaign"
    )
    parser.add_argument(
        "--strategy", choices=STRATEGIES, default=None, help="sampling strategy (default: config)"
    )
    parser.add_argument(
        "--force", action="store_true", help="delete an existing store in --out and start over"
    )


def _init_worker() -> None:
    from eda_ros.core.realtime import single_threaded_blas

    single_threaded_blas()


def _trial(job: tuple[int, int, str, float, float, int, dict[str, Any]]) -> tuple[int, int, dict[str, Any]]:
    """One trial in a worker; the worker keeps one PyBullet world for all its trials."""
    global _WORLD
    from eda_ros.recording import git_revision, package_version
    from eda_ros.trial import TrialSpec, run_trial
    from sim_bridge.world import SimConfig, SimWorld

    cell, sample, shape, dx_mm, dy_mm, seed, overrides = job
    if _WORLD is None:
        _WORLD = SimWorld(SimConfig.from_yaml())
    res: dict[str, Any] = {"shape": shape, "hole_dx_mm": dx_mm, "hole_dy_mm": dy_mm, "seed": seed}
    try:
        r = run_trial(
            TrialSpec(shape, dx_mm * 1e-3, dy_mm * 1e-3, seed=seed, overrides=overrides), world=_WORLD
        )
        res.update(
            success=int(r.success),
            partial_success=int(r.partial_success),
            reason=r.reason,
            error=0,
            sim_time_s=r.sim_time_s,
            wall_time_s=r.wall_time_s,
            final_depth_mm=r.final_depth_mm,
            max_force_n=r.max_force_n,
        )
    except Exception as exc:  # noqa: BLE001 - a trial that raises is recorded, not retried forever
        res.update(success=0, partial_success=0, reason=f"exception: {type(exc).__name__}: {exc}", error=1)
        _WORLD = None
    res.update(package_version=package_version(), git_revision=git_revision(), finished_unix=time.time())
    return cell, sample, res


def _progress(done: int, total: int, ok: int, run_done: int, t0: float) -> None:
    elapsed = time.monotonic() - t0
    left = total - done
    eta = elapsed / run_done * left if run_done else float("nan")
    bar = "#" * int(30 * done / max(total, 1))
    sys.stderr.write(
        f"\r[{bar:<30}] {done}/{total} trials, {ok} succeeded, {elapsed:.0f} s, ETA {eta:.0f} s   "
    )
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from eda_ros.commands._trial_args import parse_overrides
    from eda_ros.sequencer import Algorithm1Params

    cfg = CampaignConfig.from_yaml(args.config)
    if args.strategy is not None and args.strategy != cfg.strategy:
        raise ValueError(f"--strategy: {args.strategy} differs from the config's {cfg.strategy}")
    if args.workers < 1:
        raise ValueError(f"--workers: must be >= 1, got {args.workers}")
    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit: must be >= 1, got {args.limit}")
    fixed = {**cfg.overrides, **parse_overrides(args.overrides)}
    try:
        Algorithm1Params.from_values(fixed)
    except ValueError as exc:
        raise ValueError(f"overrides: {exc}") from None
    cfg = CampaignConfig(
        cfg.parameters, cfg.samples_per_cell, cfg.seed, cfg.strategy, cfg.hole_offset_mm, fixed
    )
    base = Algorithm1Params.from_values(fixed).values
    base = {**fixed, "align_stiffness": base["align_stiffness"], "align_damping": base["align_damping"]}
    out: Path = args.out
    path = out / STORE_NAME
    if args.force:
        for suffix in ("", "-wal", "-shm"):
            Path(str(path) + suffix).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    store = CampaignStore(path, cfg, args.shape)
    keys = cfg.keys(args.limit)
    done = store.done_keys()
    todo = [k for k in keys if k not in done]
    total = len(keys)
    n_done = total - len(todo)
    sys.stderr.write(
        f"campaign {store.config_hash}: {cfg.n_trials} trials in {cfg.n_cells} cells; running {len(todo)} "
        f"of {total} ({n_done} already in {path})\n"
    )
    ok = sum(1 for (s,) in store.db.execute("SELECT success FROM trials") if s)
    t0 = time.monotonic()
    run_done = 0
    restarts = 0
    ctx = get_context("spawn")
    try:
        while todo:
            pending: dict[Future[Any], tuple[int, int]] = {}
            try:
                with ProcessPoolExecutor(min(args.workers, len(todo)), ctx, initializer=_init_worker) as pool:
                    queue = list(todo)
                    while queue or pending:
                        while queue and len(pending) < 2 * args.workers:
                            cell, sample = queue.pop(0)
                            z, seed = cfg.sample(cell, sample)
                            dx, dy = cfg.hole_offset_mm
                            job = (cell, sample, args.shape, dx, dy, seed, overrides_for(z, base))
                            pending[pool.submit(_trial, job)] = (cell, sample)
                        finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                        for fut in finished:
                            pending.pop(fut)
                            cell, sample, res = fut.result()
                            z, _ = cfg.sample(cell, sample)
                            store.add(cell, sample, z, res)
                            todo.remove((cell, sample))
                            n_done += 1
                            run_done += 1
                            ok += int(res["success"])
                            _progress(n_done, total, ok, run_done, t0)
            except BrokenProcessPool:
                restarts += 1
                sys.stderr.write(
                    f"\na worker died; {len(todo)} trials left, restarting the pool ({restarts})\n"
                )
                if restarts > 3:
                    raise ValueError("workers keep dying; re-run the same command to resume") from None
    finally:
        sys.stderr.write("\n")
        count = store.count()
        store.close()
    print(f"{path}: {count} trials stored, {ok} succeeded; {cfg.n_trials - count} of the campaign left")
    return 0
