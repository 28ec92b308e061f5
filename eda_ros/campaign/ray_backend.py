"""The Ray backend: ``workers`` actors, each a process with its own PyBullet world, running the same
:func:`eda_ros.campaign.job.run_job` as the local backend.

Without an address a local Ray instance with ``num_cpus=workers`` is started (and shut down at the
end); with ``--ray-address``/``RAY_ADDRESS`` the driver joins that cluster, whose nodes need this
package installed (same version). A dead actor is replaced and its jobs resubmitted.
"""

from __future__ import annotations

import os
from typing import Any

import ray
from ray.exceptions import RayActorError

from eda_ros.campaign.backends import Outcome, worker_died
from eda_ros.campaign.job import Job, init_worker, run_job

OBJECT_STORE_BYTES = 200 * 1024**2  # local instance: jobs and results are a few kB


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
    """Jobs spread over ``workers`` actors, at most two queued per actor by the driver."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers = workers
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
        self.actors: list[Any] = [TrialActor.remote() for _ in range(workers)]  # type: ignore[attr-defined]
        self._jobs: dict[Any, tuple[Job, int]] = {}
        self._restarts = 0

    def submit(self, job: Job) -> None:
        load = [0] * self.workers
        for _, i in self._jobs.values():
            load[i] += 1
        i = load.index(min(load))
        self._jobs[self.actors[i].run.remote(job)] = (job, i)

    def pending(self) -> int:
        return len(self._jobs)

    def wait(self) -> list[Outcome]:
        refs = list(self._jobs)
        ray.wait(refs, num_returns=1)  # block for one, then take every one that is ready
        ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
        out: list[Outcome] = []
        dead: set[int] = set()
        for ref in ready:
            job, i = self._jobs[ref]
            try:
                out.append(ray.get(ref))
                del self._jobs[ref]
            except RayActorError:
                dead.add(i)
        for i in dead:
            lost = [ref for ref, (_, j) in self._jobs.items() if j == i]
            jobs = [self._jobs.pop(ref)[0] for ref in lost]
            self._restarts += 1
            worker_died(len(jobs), self._restarts)
            self.actors[i] = TrialActor.remote()  # type: ignore[attr-defined]
            for job in jobs:
                self.submit(job)
        return out

    def close(self) -> None:
        for actor in self.actors:
            ray.kill(actor)
        self.actors = []
        if self._owns:
            ray.shutdown()
