"""What every campaign backend is: the :class:`Backend` protocol, its ``Outcome`` and the dead-worker
rule (``MAX_RESTARTS``), shared by :mod:`eda_ros.campaign.backends` and
:mod:`eda_ros.campaign.ray_backend`."""

from __future__ import annotations

import sys
from typing import Any, Protocol

from eda_ros.campaign.job import Job

MAX_RESTARTS = 3
DEFAULT_RETRIES = 2  # runs of a key again after a faulted attempt (eda-ros campaign --retries)
Outcome = tuple[int, int, dict[str, Any]]


class OperatorStop(KeyboardInterrupt):
    """Ctrl-C during a trial: the backend ended it with the robot held; ``outcomes`` carry its fault, for
    the store, before the campaign stops."""

    def __init__(self, outcomes: list[Outcome]) -> None:
        super().__init__("stopped by the operator")
        self.outcomes = outcomes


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
