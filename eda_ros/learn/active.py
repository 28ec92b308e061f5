"""Pool-based batch active learning over a campaign's trial keys (simulator-free).

The first batch is stratified: every bin of every parameter about equally often, seeded. Each later
batch refits g_theta(Z) (:func:`eda_ros.learn.model.fit`) on the labelled trials and takes the candidates
whose P(success) is closest to 0.5; candidates within ``TIE`` of the most uncertain one left count as
tied, and the tie goes to the one farthest (in Z scaled to the unit cube) from the labelled trials and
the batch so far, so one batch does not spend all its workers on one spot of the boundary.
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from eda_ros.learn.data import Dataset
from eda_ros.learn.model import SuccessModel, TrainOptions, fit
from eda_ros.learn.space import CampaignConfig

TIE = 0.05  # |p - 0.5| within this of the most uncertain candidate left: a tie, broken by distance
POOL_FACTOR = 4  # the batch is picked among the POOL_FACTOR x n most uncertain candidates
DESIGN_TRIES = 200  # shuffles of the stratified first batch tried for one without repeated cells


def initial_keys(cfg: CampaignConfig, n: int) -> list[tuple[int, int]]:
    """``n`` keys whose cells use each bin of each parameter equally often (+-1), seeded by the config.
    Of up to ``DESIGN_TRIES`` shuffles the first without a repeated cell is taken (else the one with the
    fewest, its repeats replaced by the next keys of :meth:`CampaignConfig.keys`)."""
    n = min(n, cfg.n_trials)
    rng = np.random.default_rng([cfg.seed, 2**21])
    best: list[tuple[int, int]] = []
    for _ in range(DESIGN_TRIES):
        columns = [
            rng.permutation(np.tile(np.arange(len(p.bins)), -(-n // len(p.bins)))[:n]) for p in cfg.parameters
        ]
        cells = [cfg.cell_of([int(c[i]) for c in columns]) for i in range(n)]
        keys = list(dict.fromkeys((c, 0) for c in cells))
        if len(keys) > len(best):
            best = keys
        if len(best) == n:
            return best
    seen = set(best)
    for key in cfg.keys():
        if len(best) >= n:
            break
        if key not in seen:
            seen.add(key)
            best.append(key)
    return best


def to_unit(X: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Columns of X mapped from [lo, hi] to [0, 1]."""
    return (np.asarray(X, dtype=np.float64) - lo) / np.where(hi > lo, hi - lo, 1.0)


def _nearest(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each row of ``a`` to its nearest row of ``b`` (inf if ``b`` is empty)."""
    if len(b) == 0:
        return np.full(len(a), np.inf)
    out = np.empty(len(a))
    for s in range(0, len(a), 256):
        d = a[s : s + 256, None, :] - b[None, :, :]
        out[s : s + 256] = np.sqrt(np.min(np.einsum("ijk,ijk->ij", d, d), axis=1))
    return out


def select_batch(p: np.ndarray, candidates: np.ndarray, labelled: np.ndarray, n: int) -> list[int]:
    """Indices of ``n`` candidates: the most uncertain P(success) ``p``, ties broken by distance from
    ``labelled`` and from the picks so far (rows in the unit cube)."""
    u = np.abs(np.asarray(p, dtype=np.float64) - 0.5)
    pool = np.argsort(u, kind="stable")[: max(n, POOL_FACTOR * n)]
    d = _nearest(candidates[pool], labelled)
    alive = np.ones(len(pool), dtype=bool)
    picks: list[int] = []
    while len(picks) < n and alive.any():
        best = u[pool[alive]].min()
        tied = np.flatnonzero(alive & (u[pool] <= best + TIE))
        j = int(tied[np.argmax(d[tied])])  # first of equal distances: the more uncertain
        picks.append(int(pool[j]))
        alive[j] = False
        d = np.minimum(d, np.linalg.norm(candidates[pool] - candidates[pool[j]], axis=1))
    return picks


def refit(names: list[str], X: np.ndarray, y: np.ndarray, opts: TrainOptions) -> SuccessModel | None:
    """g_theta(Z) fitted on the labelled trials, or None while they hold one outcome only."""
    y = np.asarray(y, dtype=np.int64)
    if len(np.unique(y)) < 2:
        return None
    data = Dataset(names, np.asarray(X, dtype=np.float64), y, None, "active learning")
    with warnings.catch_warnings():  # an unconverged refit still ranks candidates; not worth a warning
        warnings.simplefilter("ignore", ConvergenceWarning)
        return fit(data, opts)


def propose(
    names: list[str],
    X_labelled: np.ndarray,
    y_labelled: np.ndarray,
    X_candidates: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    n: int,
    opts: TrainOptions,
) -> list[int] | None:
    """Indices into ``X_candidates`` of the next ``n`` queries, or None while the labels hold one class
    only (nothing to fit yet). ``bounds`` (low, high) per parameter scale distances."""
    model = refit(names, X_labelled, y_labelled, opts)
    if model is None:
        return None
    lo, hi = bounds
    return select_batch(
        model.predict(X_candidates), to_unit(X_candidates, lo, hi), to_unit(X_labelled, lo, hi), n
    )
