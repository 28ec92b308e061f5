"""The Ray backend: ``workers`` actors, each a process with its own PyBullet world, running the same
:func:`eda_ros.campaign.job.run_job` as the local backend.

Without an address a local Ray instance with ``num_cpus=workers`` is started (and shut down at the
end); with ``--ray-address``/``RAY_ADDRESS`` the driver joins that cluster, whose nodes need this
package installed (same version).

Lost workers: when an actor dies (its process killed, or its node lost: Ray reports the actor
unavailable or dead), every job still on it is resubmitted to the actors that are running, and a
replacement actor is requested. A replacement takes jobs only once it has started (its first call
returned): after a node is lost the cluster may have no CPU for it, and it then waits, without jobs,
until one appears (a node joins) or the campaign ends. A job's result is only taken from the actor it
was last submitted to, so no trial is stored twice.
"""

from __future__ import annotations

import os
from collections import deque
from typing import Any

import ray
from ray.exceptions import RayActorError

from eda_ros.campaign.backend_base import Outcome, worker_died
from eda_ros.campaign.job import Job, init_worker, run_job

OBJECT_STORE_BYTES = 200 * 1024**2  # local instance: jobs and results are a few kB
MAX_FAILED_STARTS = 10  # actors that died before their first call, per run
IN_FLIGHT_PER_ACTOR = 2  # jobs handed to one actor at a time (one running, one queued behind it)


@ray.remote(num_cpus=1)
class TrialActor:
    """One worker: single-threaded BLAS, one PyBullet world kept across its trials."""

    def __init__(self) -> None:
        init_worker()

    def pid(self) -> int:
        return os.getpid()

    def run(self, job: Job) -> Outcome:
        return run_job(job)


class RayBackend:
    """Jobs spread over the started ones of ``workers`` actors (least loaded first, at most
    IN_FLIGHT_PER_ACTOR each); the others wait in the driver."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers = workers
        self.resubmitted = 0  # jobs run again because their actor was lost
        address = address or os.environ.get("RAY_ADDRESS") or None
        self._owns = not ray.is_initialized()
        if self._owns:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(
                    num_cpus=workers,
                    include_dashboard=False,
                    log_to_driver=False,
                    object_store_memory=OBJECT_STORE_BYTES,
                )
        self.actors: list[Any] = [None] * workers
        self._started = [False] * workers
        self._starting: dict[Any, int] = {}  # the first call (pid) of each actor not started yet
        self._jobs: dict[Any, tuple[Job, int]] = {}
        self._waiting: deque[Job] = deque()  # not handed to an actor yet
        self._restarts = 0
        self._failed_starts = 0
        for i in range(workers):
            self._new_actor(i)

    def _new_actor(self, i: int) -> None:
        self.actors[i] = TrialActor.remote()  # type: ignore[attr-defined]
        self._started[i] = False
        self._starting[self.actors[i].pid.remote()] = i

    def submit(self, job: Job) -> None:
        self._waiting.append(job)
        self._dispatch()

    def _dispatch(self) -> None:
        """Hand waiting jobs to the least loaded started actors, at most IN_FLIGHT_PER_ACTOR each."""
        load = {i: 0 for i in range(self.workers) if self._started[i]}
        for _, i in self._jobs.values():
            if i in load:
                load[i] += 1
        while self._waiting and load:
            i = min(load, key=lambda k: load[k])
            if load[i] >= IN_FLIGHT_PER_ACTOR:
                return
            job = self._waiting.popleft()
            self._jobs[self.actors[i].run.remote(job)] = (job, i)
            load[i] += 1

    def pending(self) -> int:
        return len(self._jobs) + len(self._waiting)

    def wait(self) -> list[Outcome]:
        refs = [*self._jobs, *self._starting]
        ray.wait(refs, num_returns=1)  # block for one, then take every one that is ready
        ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
        out: list[Outcome] = []
        dead: set[int] = set()
        for ref in ready:
            if ref in self._starting:
                i = self._starting.pop(ref)
                try:
                    ray.get(ref)
                    self._started[i] = True
                except RayActorError:
                    self._failed_starts += 1
                    if self._failed_starts > MAX_FAILED_STARTS:
                        raise ValueError(
                            f"Ray actors failed to start {self._failed_starts} times; is this package "
                            "installed on every node of the cluster?"
                        ) from None
                    dead.add(i)
                continue
            job, i = self._jobs[ref]
            try:
                out.append(ray.get(ref))
                del self._jobs[ref]
            except RayActorError:  # its process or its node is gone (dead or unavailable)
                dead.add(i)
        for i in dead:
            self._replace(i)
        self._dispatch()
        return out

    def _replace(self, i: int) -> None:
        """Resubmit the jobs of actor ``i`` to the others and request a replacement."""
        lost = [ref for ref, (_, j) in self._jobs.items() if j == i]
        jobs = [self._jobs.pop(ref)[0] for ref in lost]
        for ref in [r for r, j in self._starting.items() if j == i]:
            del self._starting[ref]
        try:  # an unavailable actor may come back: it must not run the jobs it had any more
            ray.kill(self.actors[i], no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass
        if jobs:
            self._restarts += 1
            worker_died(len(jobs), self._restarts)
            self.resubmitted += len(jobs)
        self._new_actor(i)
        self._waiting.extendleft(reversed(jobs))  # first in line, in their order

    def close(self) -> None:
        for actor in self.actors:
            try:
                ray.kill(actor)
            except Exception:  # noqa: BLE001 - already gone with its node
                pass
        self.actors = []
        if self._owns:
            ray.shutdown()
