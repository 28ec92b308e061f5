"""Hole distributions, the strategy-free configuration hash and --strategy active (simulator-free)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from eda_ros.campaign.strategy import ActiveStrategy, GridStrategy
from eda_ros.learn import CampaignConfig, CampaignStore
from eda_ros.learn.active import initial_keys, select_batch
from eda_ros.learn.model import TrainOptions
from eda_ros.learn.space import MAX_HOLE_OFFSET_MM, MAX_HOLE_YAW_DEG

BINS3 = {"bins": [[50, 300], [301, 700], [701, 1000]]}
ROT3 = {"bins": [[5, 10], [11, 80], [81, 200]]}
DAMP3 = {"bins": [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]}


def _cfg(**extra: object) -> CampaignConfig:
    return CampaignConfig.from_dict(
        {
            "campaign": {
                "parameters": {"k_x": BINS3, "k_A": ROT3, "damp_r": DAMP3},
                "samples_per_cell": 8,
                **extra,
            }
        }
    )


def _truth(z: dict[str, float]) -> int:
    """Synthetic outcome: feasible iff K_A <= 40 Nm/rad and xi_r in [0.35, 0.75]."""
    return int(z["k_A"] <= 40.0 and 0.35 <= z["damp_r"] <= 0.75)


def _label(store: CampaignStore, cfg: CampaignConfig, keys: list[tuple[int, int]]) -> None:
    for cell, sample in keys:
        z, _ = cfg.sample(cell, sample)
        ok = _truth(z)
        store.add(cell, sample, z, {"success": ok, "partial_success": ok, "reason": "", "error": 0})


def test_hole_distribution_fixed_uniform_and_yaw() -> None:
    fixed = _cfg(hole_offset_mm=[1.5, -2.0])
    assert fixed.hole_of(3, 1) == (1.5, -2.0, 0.0)
    assert fixed.to_dict()["hole_offset_mm"] == [1.5, -2.0] and "hole_yaw_deg" not in fixed.to_dict()
    rnd = _cfg(hole_offset_mm={"uniform": [-3, 3]}, hole_yaw_deg={"uniform": [-5, 5]})
    holes = np.array([rnd.hole_of(c, s) for c, s in rnd.keys()])
    assert holes.shape == (27 * 8, 3)
    assert np.all(np.abs(holes[:, :2]) <= 3.0) and np.all(np.abs(holes[:, 2]) <= 5.0)
    assert holes[:, 0].std() > 1.2 and abs(np.corrcoef(holes[:, 0], holes[:, 1])[0, 1]) < 0.3
    assert rnd.hole_of(7, 2) == rnd.hole_of(7, 2)  # seeded per key
    # the hole has its own random stream: Z and the simulator seed are those of the fixed-hole config
    assert rnd.sample(7, 2) == fixed.sample(7, 2)
    assert rnd.config_hash("square") != fixed.config_hash("square")
    assert _cfg(hole_yaw_deg=2.0).hole_of(0, 0) == (0.0, 0.0, 2.0)


def test_limits_are_the_trial_runners() -> None:
    from eda_ros.trial.runner import MAX_HOLE_OFFSET, MAX_HOLE_YAW

    assert MAX_HOLE_OFFSET_MM == pytest.approx(1e3 * MAX_HOLE_OFFSET)
    assert MAX_HOLE_YAW_DEG == pytest.approx(math.degrees(MAX_HOLE_YAW))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"hole_offset_mm": [1.0]}, "hole_offset_mm: need"),
        ({"hole_offset_mm": [6.0, 0.0]}, r"hole_offset_mm: 6.0 outside \[-5, 5\]"),
        ({"hole_offset_mm": {"uniform": [3, -3]}}, "hole_offset_mm.uniform: low 3 > high -3"),
        ({"hole_offset_mm": {"normal": [0, 1]}}, r"hole_offset_mm: need \{uniform"),
        ({"hole_offset_mm": {"uniform": [-3, "x"]}}, "hole_offset_mm.uniform: not a number"),
        ({"hole_yaw_deg": 20.0}, "hole_yaw_deg: 20.0 outside"),
        ({"hole_yaw_deg": {"uniform": [-1]}}, r"hole_yaw_deg.uniform: need \[low, high\]"),
        ({"active": {"batch_per_worker": 0}}, r"active.batch_per_worker: need an integer >= 1"),
        ({"active": {"initial_trials": 2.5}}, r"active.initial_trials: need an integer >= 1"),
        ({"active": {"batch": 3}}, "active: unknown keys batch"),
        ({"strategy": "bayes"}, "strategy: must be one of grid, active"),
    ],
)
def test_bad_hole_and_active_settings_are_refused(extra: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _cfg(**extra)


def test_grid_and_active_share_a_store(tmp_path: Path) -> None:
    grid, active = _cfg(), _cfg(strategy="active", active={"initial_trials": 9, "batch_per_worker": 2})
    assert grid.config_hash("square") == active.config_hash("square")
    path = tmp_path / "campaign.sqlite"
    store = CampaignStore(path, grid, "square")
    _label(store, grid, GridStrategy(grid, 5).next_batch(store, 1))
    store.close()
    store = CampaignStore(path, active, "square")  # not refused: the same trial for every key
    assert store.count() == 5
    store.close()


def test_initial_batch_is_stratified_and_seeded() -> None:
    cfg = _cfg()
    keys = initial_keys(cfg, 12)
    assert len(keys) == len(set(keys)) == 12 and keys == initial_keys(cfg, 12)
    bins = np.array([cfg.cell_bins(c) for c, _ in keys])
    for j in range(3):
        assert np.bincount(bins[:, j], minlength=3).tolist() == [4, 4, 4]
    assert len(initial_keys(cfg, 10_000)) == cfg.n_trials  # capped at the grid
    assert keys != initial_keys(_cfg(seed=1), 12)


def test_select_batch_prefers_uncertain_then_distant() -> None:
    p = np.array([0.5, 0.5, 0.51, 0.9, 0.05, 0.48])
    X = np.array([[0.0, 0.0], [0.01, 0.0], [1.0, 1.0], [0.5, 0.5], [0.2, 0.2], [0.0, 1.0]])
    # all of 0, 1, 2, 5 are tied (within 0.05 of 0.5); 1 is next to 0, so the batch spreads out
    picks = select_batch(p, X, np.empty((0, 2)), 3)
    assert picks[0] == 0 and 1 not in picks and set(picks) == {0, 2, 5}
    # labelled points push the first pick away from them
    assert select_batch(p, X, np.array([[0.0, 0.0]]), 1) == [2]


def test_active_strategy_batches_resume_and_limit(tmp_path: Path) -> None:
    cfg = _cfg(strategy="active", active={"initial_trials": 27, "batch_per_worker": 3})
    opts = TrainOptions(hidden=(16,), max_iter=500, seed=0)
    store = CampaignStore(tmp_path / "campaign.sqlite", cfg, "square")
    strat = ActiveStrategy(cfg, limit=60, opts=opts)
    first = strat.next_batch(store, workers=2)
    assert first == initial_keys(cfg, 27)
    _label(store, cfg, first[:10])  # killed after 10 of the initial batch: the rest comes next
    assert strat.next_batch(store, 2) == first[10:]
    _label(store, cfg, first[10:])
    batch = strat.next_batch(store, workers=2)
    assert len(batch) == 6 and not set(batch) & store.done_keys()
    assert batch == ActiveStrategy(cfg, limit=60, opts=opts).next_batch(store, 2)  # recomputed the same

    # the picks sit near the boundary of the truth more often than the grid does
    def near(key: tuple[int, int]) -> bool:
        z, _ = cfg.sample(*key)
        return abs(z["k_A"] - 40.0) < 40.0 or min(abs(z["damp_r"] - 0.35), abs(z["damp_r"] - 0.75)) < 0.15

    while strat.next_batch(store, 2):
        _label(store, cfg, strat.next_batch(store, 2))
    assert store.count() == 60 and strat.done(store) == 60
    rest = [k for k in store.done_keys() if k not in first]
    base = [k for k in cfg.keys() if k not in first][: len(rest)]
    assert sum(map(near, rest)) > sum(map(near, base))
    store.close()


def test_active_strategy_before_both_outcomes_follows_the_grid(tmp_path: Path) -> None:
    cfg = _cfg(strategy="active", active={"initial_trials": 3, "batch_per_worker": 2})
    store = CampaignStore(tmp_path / "campaign.sqlite", cfg, "square")
    strat = ActiveStrategy(cfg, limit=None)
    for key in strat.next_batch(store, 1):
        z, _ = cfg.sample(*key)
        store.add(*key, z, {"success": 0, "reason": "", "error": 0})
    left = [k for k in cfg.keys() if k not in store.done_keys()]
    assert strat.next_batch(store, 1) == left[:2]
    assert strat.total == cfg.n_trials
    store.close()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--workers", "0"], "--workers: must be >= 1"),
        (["--limit", "0"], "--limit: must be >= 1"),
        (["--ray-address", "127.0.0.1:6379"], "--ray-address: only with --backend ray"),
        (["--set", "no_such_key=1"], "no_such_key"),
    ],
)
def test_campaign_bad_arguments(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from eda_ros.cli import main

    assert main(["campaign", "--shape", "square", "--out", str(tmp_path / "c"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "c").exists()  # refused before anything is written
