"""The campaign driver loop shared by every backend and strategy: ask the strategy for a batch, keep
the backend's workers busy, write each result to the store in its own transaction as it arrives, show
progress and ETA. Killing it loses at most the trials in flight; the store's key makes duplicates
impossible and the strategy skips every stored key on the next run. A result for a key already stored
(a backend that ran a lost job again although its first run had reported) is dropped and counted."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from eda_ros.campaign.backend_base import DEFAULT_RETRIES, Backend, OperatorStop
from eda_ros.campaign.job import make_job
from eda_ros.campaign.strategy import Strategy
from eda_ros.learn.pool import Pool
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import CampaignStore
from eda_ros.progress import ProgressBar

QUEUED_PER_WORKER = 2  # jobs handed to the backend per worker, so no worker waits for the driver


@dataclass
class RunSummary:
    ran: int
    succeeded: int
    wall_time_s: float
    resubmitted: int = 0  # jobs the backend ran again because their worker was lost
    duplicates: int = 0  # results dropped because their key was already stored
    faulted: int = 0  # attempts spoiled by a fault (stored as faults, never as outcomes)
    skipped: list[tuple[int, int]] = field(default_factory=list)  # keys given up on after ``retries``


def run_campaign(
    cfg: CampaignConfig,
    shape: str,
    base: dict[str, Any],
    store: CampaignStore,
    strategy: Strategy,
    backend: Backend,
    progress: bool = True,
    bag_dir: str | None = None,
    pool: Pool | None = None,
    retries: int = DEFAULT_RETRIES,
) -> RunSummary:
    """Run the strategy's batches on the backend until it has none left; ``base`` holds the Algorithm 1
    overrides Z does not set; with ``bag_dir`` every trial records a bag there. ``pool`` gives each key's
    Z (default: the campaign's grid, each key's draw). A result with a ``fault`` (a reason) is stored
    as a fault and its key run again, ``retries`` times at most; then the key is skipped for this run."""
    pool = pool or Pool.of_grid(cfg)
    t0 = time.monotonic()
    done = strategy.done(store)
    ok = store.successes()
    ran = ran_ok = duplicates = faulted = 0
    attempts: dict[tuple[int, int], int] = {}
    stored = store.done_keys()
    bar = ProgressBar(strategy.total, backend.workers) if progress else None
    try:
        while batch := strategy.next_batch(store, backend.workers):
            queue = deque(batch)
            while queue or backend.pending():
                while queue and backend.pending() < QUEUED_PER_WORKER * backend.workers:
                    key = queue.popleft()
                    backend.submit(make_job(cfg, shape, base, *key, bag_dir, pool.z(key)))
                try:
                    outcomes = backend.wait()
                except OperatorStop as stop:  # the trial in progress is a fault, then the campaign ends
                    for cell, sample, row in stop.outcomes:
                        store.add_fault(cell, sample, str(row["fault"]))
                    raise
                for cell, sample, row in outcomes:
                    if (cell, sample) in stored:
                        duplicates += 1
                        continue
                    if row.get("fault"):
                        store.add_fault(cell, sample, str(row["fault"]))
                        faulted += 1
                        attempts[(cell, sample)] = n = attempts.get((cell, sample), 0) + 1
                        if n <= retries:
                            queue.appendleft((cell, sample))
                        else:
                            store.skipped.add((cell, sample))
                        continue
                    store.add(cell, sample, pool.z((cell, sample)), row)
                    stored.add((cell, sample))
                    done += 1
                    ran += 1
                    ok += int(row["success"])
                    ran_ok += int(row["success"])
                    if bar is not None:
                        bar.update(done, ok)
    finally:
        if bar is not None:
            bar.close()
    return RunSummary(
        ran, ran_ok, time.monotonic() - t0, backend.resubmitted, duplicates, faulted, sorted(store.skipped)
    )
