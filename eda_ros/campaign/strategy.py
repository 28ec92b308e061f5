"""Which trial keys (cell, sample) a campaign runs next, recomputed from the store every batch, so a
killed run resumes where it stopped.

Every strategy chooses from a :class:`eda_ros.learn.pool.Pool`: the campaign's grid, or the rows of a
replayed log. ``grid``: the first ``limit`` keys of the pool's run order (all by default), one batch.
``active``: the stratified initial batch, then batches of workers x ``batch_per_worker`` keys chosen by
:mod:`eda_ros.learn.active`, until the store holds ``limit`` trials or no key is left; with a prior, or
on a robot, one trial at a time chosen by :mod:`eda_ros.learn.transfer`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from eda_ros.learn.active import initial_keys, propose
from eda_ros.learn.model import TrainOptions
from eda_ros.learn.pool import Key, Pool
from eda_ros.learn.prior import Prior
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import CampaignStore
from eda_ros.learn.transfer import TransferModel, choose, fit, prior_logit, unit

DEFAULT_TOP = 100  # recommendations whose stability ends an --until-stable campaign
STABLE_WINDOW = 10  # trials: the model without the last ones must recommend about the same
STABLE_OVERLAP = 0.9  # share of the top recommendations both models must have in common
STABLE_MIN_TRIALS = 30  # no judgement of stability before this many trials
ROBOT_INITIAL_TRIALS = 5  # random first trials of RobotActiveStrategy


class Strategy(Protocol):
    total: int

    def done(self, store: CampaignStore) -> int:
        """How many of the ``total`` trials the store already holds."""
        ...

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        """Keys to run now; empty when the campaign is complete."""
        ...


class GridStrategy:
    """The first ``limit`` keys of the pool's run order (all by default), one batch."""

    def __init__(self, cfg: CampaignConfig, limit: int | None, pool: Pool | None = None) -> None:
        self.keys = (pool or Pool.of_grid(cfg)).keys[:limit]
        self.total = len(self.keys)

    def done(self, store: CampaignStore) -> int:
        stored = store.done_keys()
        return sum(1 for k in self.keys if k in stored)

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        stored = store.closed_keys()
        return [k for k in self.keys if k not in stored]


class ActiveStrategy:
    """Batches of the keys whose P(success) under the refitted MLP is closest to 0.5."""

    def __init__(
        self,
        cfg: CampaignConfig,
        limit: int | None,
        opts: TrainOptions | None = None,
        pool: Pool | None = None,
    ) -> None:
        self.cfg = cfg
        self.pool = pool or Pool.of_grid(cfg)
        self.total = min(limit or len(self.pool), len(self.pool))
        self.n_initial = min(cfg.active.initial_trials, self.total)
        self.initial = [k for k in initial_keys(cfg, self.n_initial) if k in self.pool]
        self.order = self.pool.keys
        self.Z = self.pool.Z
        self.bounds = cfg.bounds()
        self.opts = opts or TrainOptions(seed=cfg.seed)

    def done(self, store: CampaignStore) -> int:
        return min(store.count(), self.total)

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        stored = store.closed_keys()
        room = self.total - len(store.done_keys())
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


class RobotActiveStrategy:
    """One trial at a time, as a robot runs them: ``ROBOT_INITIAL_TRIALS`` drawn from the pool (seeded),
    then the model of :mod:`eda_ros.learn.transfer` fitted to the stored outcomes (with the simulator's
    prior when given) chooses the next untried Z of the pool.

    With ``until_stable`` the campaign also ends when the recommendations no longer change: the top
    ``top`` of the untried pool under the model of every stored trial share at least
    ``STABLE_OVERLAP`` of their keys with the top ``top`` under the model of all but the last
    ``STABLE_WINDOW`` trials (both recomputed from the store, so a resumed run judges the same way).
    """

    def __init__(
        self,
        cfg: CampaignConfig,
        pool: Pool,
        limit: int | None,
        prior: Prior | None = None,
        until_stable: bool = False,
        top: int = DEFAULT_TOP,
    ) -> None:
        self.cfg = cfg
        self.pool = pool
        self.total = min(limit or len(pool), len(pool))
        self.U = unit(cfg, pool.Z)
        self.s = None if prior is None else prior_logit(prior.predict(cfg.names, pool.Z))
        # the first trials: drawn from the pool, seeded, so the first fit does not rest on the prior alone
        first = np.random.default_rng([cfg.seed, 2**23]).permutation(len(pool))[:ROBOT_INITIAL_TRIALS]
        self.initial = [pool.keys[i] for i in first]
        self.until_stable = until_stable
        self.top = top
        self.stable = False  # set when the campaign ended because the recommendations stopped changing

    def done(self, store: CampaignStore) -> int:
        return min(store.count(), self.total)

    def _prior_at(self, rows: list[int]) -> np.ndarray | None:
        return None if self.s is None else self.s[rows]

    def model(self, keys: list[Key], y: list[int]) -> TransferModel:
        rows = [self.pool.index(k) for k in keys]
        return fit(self.U[rows], np.asarray(y, dtype=np.float64), self._prior_at(rows))

    def next_batch(self, store: CampaignStore, workers: int) -> list[Key]:
        done, closed = store.done_keys(), store.closed_keys()
        if len(done) >= self.total:
            return []
        first = [k for k in self.initial if k not in closed]
        if first and len(done) < len(self.initial):
            return first[:1]
        keys, _, y = store.labelled(in_run_order=True)
        left = [i for i, k in enumerate(self.pool.keys) if k not in closed]
        if not left:
            return []
        model = self.model(keys, y)
        if self.until_stable and self._stable(model, keys, y, left):
            self.stable = True
            return []
        return [self.pool.keys[left[choose(model, self.U[left], self._prior_at(left))]]]

    def _stable(self, model: TransferModel, keys: list[Key], y: list[int], left: list[int]) -> bool:
        if len(keys) < STABLE_MIN_TRIALS:
            return False
        before = self.model(keys[:-STABLE_WINDOW], y[:-STABLE_WINDOW])
        tops = [
            set(np.array(left)[top_indices(m.predict(self.U[left], self._prior_at(left))[0], self.top)])
            for m in (model, before)
        ]
        return len(tops[0] & tops[1]) >= STABLE_OVERLAP * min(self.top, len(left))


def top_indices(p: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` largest values of ``p``, largest first (ties in index order)."""
    return np.argsort(-np.asarray(p), kind="stable")[:k]


def make_strategy(
    name: str,
    cfg: CampaignConfig,
    limit: int | None,
    pool: Pool | None = None,
    prior: Prior | None = None,
    one_at_a_time: bool = False,
    until_stable: bool = False,
) -> Strategy:
    """``grid`` or ``active`` over ``pool`` (default: the campaign's grid). ``active`` with a ``prior``,
    or on a backend that runs ``one_at_a_time`` (a robot), is :class:`RobotActiveStrategy`; otherwise
    the batches of :class:`ActiveStrategy`."""
    if name == "grid":
        if prior is not None:
            raise ValueError("--prior: only with --strategy active (a grid runs its keys in order)")
        if until_stable:
            raise ValueError("--until-stable: only with --strategy active")
        return GridStrategy(cfg, limit, pool)
    if name == "active":
        if prior is not None or one_at_a_time:
            return RobotActiveStrategy(cfg, pool or Pool.of_grid(cfg), limit, prior, until_stable)
        if until_stable:
            raise ValueError("--until-stable: needs --prior or a robot backend (replay)")
        return ActiveStrategy(cfg, limit, pool=pool)
    raise ValueError(f"strategy: must be grid or active, got {name!r}")
