"""Where campaign jobs run: worker processes on this machine (``local``) or Ray actors (``ray``).

Both run :func:`eda_ros.campaign.job.run_job`, keep one PyBullet world per worker, and resubmit the
jobs of a worker that died (at most ``MAX_RESTARTS`` times per run); the driver stores each result once.
What both share (:class:`Backend`, ``Outcome``, the dead-worker rule) is in
:mod:`eda_ros.campaign.backend_base`, which the Ray backend imports instead of this module.
"""

from __future__ import annotations

import os
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context

from eda_ros.campaign.backend_base import Backend, Outcome, worker_died
from eda_ros.campaign.job import Job, init_worker, run_job

SIMULATION_BACKENDS = ("local", "ray")
# replay (eda_ros.campaign.replay_backend) and ros (eda_ros.campaign.ros_backend): made by eda-ros campaign
BACKENDS = (*SIMULATION_BACKENDS, "replay", "ros")


class LocalBackend:
    """A pool of spawned worker processes on this machine."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None
        self._jobs: dict[Future[Outcome], Job] = {}
        self._restarts = 0
        self.resubmitted = 0

    def submit(self, job: Job) -> None:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self.workers, get_context("spawn"), initializer=init_worker, initargs=(os.getpid(),)
            )
        self._jobs[self._pool.submit(run_job, job)] = job

    def pending(self) -> int:
        return len(self._jobs)

    def wait(self) -> list[Outcome]:
        finished, _ = wait(list(self._jobs), return_when=FIRST_COMPLETED)
        out: list[Outcome] = []
        lost: list[Job] = []
        for fut in finished:
            job = self._jobs.pop(fut)
            try:
                out.append(fut.result())
            except BrokenProcessPool:
                lost.append(job)
        if lost:  # every other job of the broken pool fails too
            lost += self._jobs.values()
            self._jobs.clear()
            self.close()
            self._restarts += 1
            worker_died(len(lost), self._restarts)
            self.resubmitted += len(lost)
            for job in lost:
                self.submit(job)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def make_backend(name: str, workers: int, ray_address: str | None = None) -> Backend:
    """The backend ``name`` with ``workers`` workers (ray: actors; a local Ray instance unless an address)."""
    if workers < 1:
        raise ValueError(f"--workers: must be >= 1, got {workers}")
    if name == "local":
        if ray_address:
            raise ValueError("--ray-address: only with --backend ray")
        return LocalBackend(workers)
    if name == "ray":
        from eda_ros.campaign.ray_backend import RayBackend

        return RayBackend(workers, ray_address)
    if name in ("replay", "ros"):
        raise ValueError(f"--backend {name}: made by eda-ros campaign, not here")
    raise ValueError(f"--backend: must be one of {', '.join(BACKENDS)}, got {name!r}")
