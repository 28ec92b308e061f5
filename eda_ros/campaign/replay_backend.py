"""``--backend replay``: a recorded campaign answers each trial with its recorded outcome.

One trial at a time, as a robot runs them; the row it returns has the outcome and says where it came
from (``reason``: ``replayed from LOG``), no simulation times or forces (NULL in the store).
"""

from __future__ import annotations

import time
from collections import deque

from eda_ros.campaign.backend_base import Outcome
from eda_ros.campaign.job import Job
from eda_ros.learn.replay import ReplayLog


class ReplayBackend:
    """Answers jobs from ``log`` in the order they were submitted."""

    workers = 1

    def __init__(self, log: ReplayLog) -> None:
        self.log = log
        self.resubmitted = 0
        self._jobs: deque[Job] = deque()

    def submit(self, job: Job) -> None:
        self.log.outcome((job.cell, job.sample))  # ValueError now for a key the log does not hold
        self._jobs.append(job)

    def pending(self) -> int:
        return len(self._jobs)

    def wait(self) -> list[Outcome]:
        from eda_ros.recording import git_revision, package_version

        job = self._jobs.popleft()
        success, partial = self.log.outcome((job.cell, job.sample))
        row = {
            "shape": job.shape,
            "hole_dx_mm": job.hole_dx_mm,
            "hole_dy_mm": job.hole_dy_mm,
            "hole_yaw_deg": job.hole_yaw_deg,
            "seed": job.seed,
            "success": success,
            "partial_success": partial,
            "reason": f"replayed from {self.log.source}",
            "error": 0,
            "package_version": package_version(),
            "git_revision": git_revision(),
            "finished_unix": time.time(),
        }
        return [(job.cell, job.sample, row)]

    def close(self) -> None:
        self._jobs.clear()
