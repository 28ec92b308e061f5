"""Where campaign jobs run: worker processes on this machine (``local``) or Ray actors (``ray``).

Both run :func:`eda_ros.campaign.job.run_job`, keep one PyBullet world per worker, and resubmit the
jobs of a worker that died (at most ``MAX_RESTARTS`` times per run); the driver stores each result once.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from typing import Any, Protocol

from eda_ros.campaign.job import Job, init_worker, run_job

BACKENDS = ("local", "ray")
MAX_RESTARTS = 3
Outcome = tuple[int, int, dict[str, Any]]


class Backend(Protocol):
    """Runs jobs on ``workers`` parallel workers."""

    workers: int
    resubmitted: int  # jobs run again because their worker was lost

    def submit(self, job: Job) -> None: ...

    def pending(self) -> int: ...

    def wait(self) -> list[Outcome]:
        """Block until at least one job finished; its (cell, sample, row)s."""
        ...

    def close(self) -> None: ...


def worker_died(lost: int, restarts: int) -> None:
    """Report a dead worker; ValueError once it happened more than MAX_RESTARTS times."""
    sys.stderr.write(f"\na worker died; resubmitting {lost} trials ({restarts})\n")
    if restarts > MAX_RESTARTS:
        raise ValueError("workers keep dying; re-run the same command to resume")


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
    raise ValueError(f"--backend: must be one of {', '.join(BACKENDS)}, got {name!r}")
