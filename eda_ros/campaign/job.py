"""One campaign trial as a picklable job and the function every backend runs it with.

A worker (process or Ray actor) keeps one PyBullet world for all its trials. Units: hole offsets in
mm and yaw in degrees, as stored; converted to m and rad for the trial.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eda_ros.learn.space import CampaignConfig, overrides_for
from eda_ros.processes import die_with_parent

_WORLD: Any = None
_WORLD_SETTINGS: dict[str, Any] | None = None  # the simulator settings _WORLD was built with
_PREFIX: Any = None  # the shared start of the trials on _WORLD (eda_ros.trial.runner.TrialPrefix)


@dataclass(frozen=True)
class Job:
    """What one trial key runs: the workpiece, hole (mm, mm, deg), simulator seed, the sequence and its
    overrides, the directory of its bag (None: not recorded), and settings over the simulator's config."""

    cell: int
    sample: int
    shape: str
    hole_dx_mm: float
    hole_dy_mm: float
    hole_yaw_deg: float
    seed: int
    overrides: dict[str, Any]
    bag_dir: str | None = None
    sequence: str = "algorithm1"
    simulator: dict[str, Any] = field(default_factory=dict)


def make_job(
    cfg: CampaignConfig,
    shape: str,
    base: dict[str, Any],
    cell: int,
    sample: int,
    bag_dir: str | None = None,
    z: dict[str, float] | None = None,
) -> Job:
    """The job of key (cell, sample): Z (the key's draw unless given: a replayed log's recorded Z) over
    ``base`` overrides, the key's hole and seed; its bag goes into ``bag_dir`` when given."""
    drawn, seed = cfg.sample(cell, sample)
    z = drawn if z is None else z
    dx, dy, yaw = cfg.hole_of(cell, sample)
    return Job(cell, sample, shape, dx, dy, yaw, seed, overrides_for(z, base), bag_dir, cfg.sequence,
               cfg.simulator)


def bag_of(job: Job) -> Path | None:
    """Where the trial of ``job`` records its bag (None: not recorded)."""
    return None if job.bag_dir is None else Path(job.bag_dir) / f"cell{job.cell}_sample{job.sample}"


def init_worker(driver_pid: int | None = None) -> None:
    """Once per worker process: single-threaded BLAS (workers already use every core); with the
    ``driver_pid`` of a local pool, the worker dies with the driver (Linux: the kernel sends it SIGKILL
    when its parent exits), so a killed campaign leaves no workers behind."""
    from eda_ros.core.realtime import single_threaded_blas

    single_threaded_blas()
    if driver_pid is not None:
        _die_with_parent(driver_pid)


def _die_with_parent(driver_pid: int) -> None:
    die_with_parent(signal.SIGKILL)
    if os.getppid() != driver_pid:  # the driver died before prctl took effect
        os._exit(1)


def run_job(job: Job) -> tuple[int, int, dict[str, Any]]:
    """(cell, sample, store row) of one trial; a trial that raises is recorded with error=1. The row's
    cpu_time_s [s] is this process's CPU time for the trial (wall_time_s minus waiting for a core). An
    unrecorded trial starts from the worker's shared prefix where it has the same start
    (:class:`eda_ros.trial.runner.TrialPrefix`); wall and CPU time are then those of the rest, and the
    trial that recorded the prefix carries its cost."""
    global _WORLD, _WORLD_SETTINGS, _PREFIX
    from eda_ros.nodes.trial_bag import record_trial
    from eda_ros.recording import git_revision, package_version
    from eda_ros.trial import TrialSpec
    from eda_ros.trial.runner import TrialPrefix, run_trial
    from sim_bridge.world import SimConfig, SimWorld

    if _WORLD is None or _WORLD_SETTINGS != job.simulator:
        _WORLD = SimWorld(SimConfig.from_yaml().replaced(job.simulator))
        _WORLD_SETTINGS = dict(job.simulator)
        _PREFIX = TrialPrefix()
    res: dict[str, Any] = {
        "shape": job.shape,
        "hole_dx_mm": job.hole_dx_mm,
        "hole_dy_mm": job.hole_dy_mm,
        "hole_yaw_deg": job.hole_yaw_deg,
        "seed": job.seed,
    }
    spec = TrialSpec(
        job.shape,
        job.hole_dx_mm * 1e-3,
        job.hole_dy_mm * 1e-3,
        math.radians(job.hole_yaw_deg),
        seed=job.seed,
        overrides=job.overrides,
        sequence=job.sequence,
    )
    bag = bag_of(job)
    if bag is not None and bag.exists():  # left by this key's trial killed in flight: never stored
        shutil.rmtree(bag)
    res["bag_path"] = None if bag is None else str(bag)
    cpu0 = time.process_time()
    try:
        r = run_trial(spec, _WORLD, prefix=_PREFIX) if bag is None else record_trial(spec, bag, world=_WORLD)
        res.update(
            success=int(r.success),
            partial_success=int(r.partial_success),
            reason=r.reason,
            error=0,
            sim_time_s=r.sim_time_s,
            wall_time_s=r.wall_time_s,
            cpu_time_s=time.process_time() - cpu0,
            final_depth_mm=r.final_depth_mm,
            max_force_n=r.max_force_n,
        )
        if r.fault:  # stored as a fault and run again, never as an outcome
            res["fault"] = r.fault
    except Exception as exc:  # noqa: BLE001 - a trial that raises is recorded, not retried forever
        res.update(success=0, partial_success=0, reason=f"exception: {type(exc).__name__}: {exc}", error=1)
        _WORLD = None
    res.update(package_version=package_version(), git_revision=git_revision(), finished_unix=time.time())
    return job.cell, job.sample, res
