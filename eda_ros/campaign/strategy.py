"""Which trial keys (cell, sample) a campaign runs next, recomputed from the store every batch, so a
killed run resumes where it stopped.

``grid``: the first ``limit`` keys of :meth:`CampaignConfig.keys` (all by default), one batch.
``active``: the stratified initial batch, then batches of workers x ``batch_per_worker`` keys chosen by
:mod:`eda_ros.learn.active`, until the store holds ``limit`` trials or no key is left.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from eda_ros.learn.active import initial_keys, propose
from eda_ros.learn.model import TrainOptions
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import CampaignStore

Key = tuple[int, int]


class Strategy(Protocol):
    total: int

    def done(self, store: CampaignStore) -> int:
        """How many of the ``total`` trials the store already holds."""
        ...

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        """Keys to run now; empty when the campaign is complete."""
        ...


class GridStrategy:
    def __init__(self, cfg: CampaignConfig, limit: int | None) -> None:
        self.keys = cfg.keys(limit)
        self.total = len(self.keys)

    def done(self, store: CampaignStore) -> int:
        stored = store.done_keys()
        return sum(1 for k in self.keys if k in stored)

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        stored = store.done_keys()
        return [k for k in self.keys if k not in stored]


class ActiveStrategy:
    def __init__(self, cfg: CampaignConfig, limit: int | None, opts: TrainOptions | None = None) -> None:
        self.cfg = cfg
        self.total = min(limit or cfg.n_trials, cfg.n_trials)
        self.n_initial = min(cfg.active.initial_trials, self.total)
        self.initial = initial_keys(cfg, self.n_initial)
        self.order = cfg.keys()
        self.Z = np.array([[cfg.sample(c, s)[0][n] for n in cfg.names] for c, s in self.order])
        self.bounds = (
            np.array([p.low for p in cfg.parameters]),
            np.array([p.high for p in cfg.parameters]),
        )
        self.opts = opts or TrainOptions(seed=cfg.seed)

    def done(self, store: CampaignStore) -> int:
        return min(store.count(), self.total)

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        stored = store.done_keys()
        room = self.total - len(stored)
        if room <= 0:
            return []
        if len(stored) < self.n_initial:
            first = [k for k in self.initial if k not in stored][: self.n_initial - len(stored)]
            if first:
                return first
        left = [i for i, k in enumerate(self.order) if k not in stored]
        n = min(room, workers * self.cfg.active.batch_per_worker, len(left))
        if n == 0:
            return []
        _, X, y = store.labelled()
        picks = propose(self.cfg.names, np.array(X), np.array(y), self.Z[left], self.bounds, n, self.opts)
        if picks is None:  # one outcome seen so far: continue in the seeded grid order
            return [self.order[i] for i in left[:n]]
        return [self.order[left[j]] for j in picks]


def make_strategy(name: str, cfg: CampaignConfig, limit: int | None) -> Strategy:
    if name == "grid":
        return GridStrategy(cfg, limit)
    if name == "active":
        return ActiveStrategy(cfg, limit)
    raise ValueError(f"strategy: must be grid or active, got {name!r}")
