"""The replay robot, active learning with a simulator prior, and eda-ros recommend (simulator-free).

The recorded campaigns here are synthetic: Z drawn by the packaged campaign's grid, the outcome a known
feasible box, so each test knows which Z should be recommended."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml

from eda_ros.campaign.replay_backend import ReplayBackend
from eda_ros.cli import main
from eda_ros.learn import CampaignConfig, CampaignStore
from eda_ros.learn.pool import Pool
from eda_ros.learn.replay import ReplayLog
from eda_ros.learn.transfer import fit, prior_logit, unit

HEADER = "k_x\tk_y\tk_z\tk_A\tk_B\tk_C\tdamp_t\tdamp_r\tsuccess\tpartialSuccess"
N_LOG = 400


def _truth(z: np.ndarray, names: list[str]) -> np.ndarray:
    """Feasible iff k_z >= 600 N/m and k_B >= 60 Nm/rad (about 20 % of the grid)."""
    col = {n: z[:, i] for i, n in enumerate(names)}
    return ((col["k_z"] >= 600.0) & (col["k_B"] >= 60.0)).astype(int)


def _write_log(path: Path, n: int = N_LOG, flip: bool = False, success: bool = True) -> Path:
    """``n`` trials of the packaged grid's first keys with the synthetic outcome (``flip``: inverted,
    ``success`` False: none succeeds), in the authors' TSV format."""
    cfg = CampaignConfig.from_yaml()
    pool = Pool.of_grid(cfg)
    Z = pool.Z[:n]
    y = _truth(Z, cfg.names)
    if flip:
        y = 1 - y
    if not success:
        y = np.zeros_like(y)
    lines = [HEADER]
    for z, ok in zip(Z, y, strict=True):
        word = "true" if ok else "false"
        lines.append("\t".join(f"{v:.6g}" for v in z) + f"\t{word}\t{word}")
    path.write_text("\n".join(lines) + "\n")
    return path


def _campaign(out: Path, log: Path, *extra: str) -> list[str]:
    return ["campaign", "--shape", "square", "--backend", "replay", "--log", str(log), "--out", str(out),
            *extra]


def _rows(db: Path) -> list[tuple[float, ...]]:
    con = sqlite3.connect(db)
    try:
        return con.execute(
            "SELECT cell, sample, k_x, k_z, k_B, damp_r, success, reason FROM trials ORDER BY rowid"
        ).fetchall()
    finally:
        con.close()


def test_replay_grid_answers_with_the_log_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log_file = _write_log(tmp_path / "real.tsv")
    out = tmp_path / "camp"
    assert main(_campaign(out, log_file, "--limit", "25")) == 0
    rows = _rows(out / "campaign.sqlite")
    assert len(rows) == 25
    log = ReplayLog.load(log_file, CampaignConfig.from_yaml())
    for cell, sample, k_x, k_z, k_b, damp_r, success, reason in rows:
        i = log.keys.index((cell, sample))
        names = log.names
        z = log.Z[i]
        assert (k_x, k_z, k_b, damp_r) == pytest.approx(
            (z[names.index("k_x")], z[names.index("k_z")], z[names.index("k_B")], z[names.index("damp_r")])
        )
        assert success == log.success[i] and reason.startswith("replayed from")
    # the grid's run order is the log in a seeded random order: the same seed, the same 25 trials
    assert [r[:2] for r in rows] == log.pool(0).keys[:25]
    capsys.readouterr()
    assert main(_campaign(out, log_file, "--limit", "40")) == 0  # resumed: 15 more
    assert "running 15 of 40 (25 already" in capsys.readouterr().err
    assert [r[:2] for r in _rows(out / "campaign.sqlite")] == log.pool(0).keys[:40]
    other = tmp_path / "seed1"
    assert main(_campaign(other, log_file, "--limit", "25", "--seed", "1")) == 0
    assert {r[:2] for r in _rows(other / "campaign.sqlite")} != {r[:2] for r in rows}


def test_active_with_a_prior_finds_the_region_and_recommends_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log_file = _write_log(tmp_path / "real.tsv")
    sim = _write_log(tmp_path / "sim.tsv", n=600)  # a simulator that agrees with the robot
    prior = tmp_path / "prior.joblib"
    assert main(["train", str(sim), "--out", str(prior), "--alpha", "1e-2", "--folds", "2"]) == 0
    out = tmp_path / "camp"
    assert main(_campaign(out, log_file, "--strategy", "active", "--prior", str(prior), "--limit", "30")) == 0
    assert "prior " in capsys.readouterr().err
    rows = _rows(out / "campaign.sqlite")
    assert len(rows) == 30 and len({r[:2] for r in rows}) == 30
    assert (out / "prior.joblib").exists()

    assert main(["recommend", str(out), "--pool", str(log_file), "--top", "20", "--json"]) == 0
    recs = json.loads(capsys.readouterr().out)
    cfg = CampaignConfig.from_yaml()
    assert len(recs) == 20 and all(set(r) == {*cfg.names, "p", "p_sd"} for r in recs)
    tried = {(r[2], r[3], r[4]) for r in rows}
    assert all((r["k_x"], r["k_z"], r["k_B"]) not in tried for r in recs)  # only untried Z of the pool
    z = np.array([[r[n] for n in cfg.names] for r in recs])
    assert _truth(z, cfg.names).mean() >= 0.9
    assert all(0.0 <= r["p_sd"] <= 0.5 for r in recs) and recs[0]["p"] >= recs[-1]["p"]

    files = tmp_path / "rec"
    assert main(["recommend", str(out), "--top", "3", "--out", str(files)]) == 0
    text = capsys.readouterr().out
    assert "largest feasible box" in text and "families" in text
    params = yaml.safe_load((files / "rank01_params.yaml").read_text())
    impedance = yaml.safe_load((files / "rank01_impedance.yaml").read_text())
    best = json.loads((files / "recommendations.json").read_text())[0]
    assert params["align_stiffness"] == [best[n] for n in ("k_x", "k_y", "k_z", "k_A", "k_B", "k_C")]
    assert params["align_damping"] == [best["damp_t"]] * 3 + [best["damp_r"]] * 3
    assert impedance["stiffness"] == params["align_stiffness"]
    assert impedance["damping_ratio"] == params["align_damping"]
    assert (files / "families.png").stat().st_size > 1000
    families = json.loads((files / "families.json").read_text())
    assert families and sum(f["share"] for f in families) == pytest.approx(1.0)
    # the parameter file is what eda-ros trial --params reads
    from eda_ros.commands import parse_overrides

    got = parse_overrides(["oscillation_frequency=4.5"], "protocol", files / "rank01_params.yaml")
    assert list(got["align_stiffness"]) == params["align_stiffness"]
    assert main(["recommend", str(out), "--top", "3", "--out", str(files)]) == 2  # no overwrite
    assert "exists" in capsys.readouterr().err


def test_the_impedance_file_is_a_valid_message(tmp_path: Path) -> None:
    from eda_ros.learn.recommend import impedance_message, sequence_parameters
    from eda_ros.nodes.convert import impedance_from_msg
    from eda_ros_msgs.msg import CartesianImpedance

    z = {"k_x": 200.0, "k_y": 300.0, "k_z": 900.0, "k_A": 50.0, "k_B": 150.0, "k_C": 120.0,
         "damp_t": 0.7, "damp_r": 0.2}
    params = sequence_parameters(z, {"align_stiffness": [0.0] * 6, "align_damping": [0.0] * 6})
    fields = yaml.safe_load(yaml.safe_dump(impedance_message(params)))
    assert set(fields) == {"header", "stiffness", "damping_ratio"}
    msg = CartesianImpedance(stiffness=fields["stiffness"], damping_ratio=fields["damping_ratio"])
    msg.header.frame_id = fields["header"]["frame_id"]
    impedance, *_ = impedance_from_msg(msg)
    assert impedance.frame == "tool"
    assert list(msg.stiffness) == [200.0, 300.0, 900.0, 50.0, 150.0, 120.0]


def test_until_stable_stops_when_the_recommendations_no_longer_change(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log_file = _write_log(tmp_path / "real.tsv")
    out = tmp_path / "camp"
    assert main(_campaign(out, log_file, "--strategy", "active", "--until-stable", "--limit", "300")) == 0
    text = capsys.readouterr().out
    n = len(_rows(out / "campaign.sqlite"))
    assert "no longer change" in text and 30 <= n < 300


def test_a_wrong_prior_loses_its_weight() -> None:
    cfg = CampaignConfig.from_yaml()
    pool = Pool.of_grid(cfg)
    U = unit(cfg, pool.Z[:300])
    y = _truth(pool.Z[:300], cfg.names).astype(float)
    right = prior_logit(np.where(y > 0, 0.9, 0.05))
    wrong = -right
    assert fit(U[:60], y[:60], right[:60]).prior_weight > 0.9
    assert fit(U[:60], y[:60], wrong[:60]).prior_weight == 0.0  # turned around: not used
    noise = prior_logit(np.random.default_rng(0).uniform(0.01, 0.99, 300))
    assert fit(U[:60], y[:60], noise[:60]).prior_weight < 0.5
    model = fit(U[:60], y[:60], None)
    p, sd = model.predict(U, None)
    assert np.all(np.isfinite(p)) and np.all((p >= 0) & (p <= 1)) and np.all(sd >= 0)
    assert model.prior_weight == 0.0
    # more trials, less uncertainty
    assert fit(U, y, None).predict(U, None)[1].mean() < sd.mean()


def test_unit_cube_is_logarithmic_for_stiffness() -> None:
    cfg = CampaignConfig.from_yaml()
    lo, hi = cfg.bounds()
    mid = np.sqrt(lo * hi)
    mid[6:] = (lo[6:] + hi[6:]) / 2  # damping ratios: linear
    u = unit(cfg, np.vstack([lo, mid, hi]))
    assert u[0] == pytest.approx(np.zeros(8)) and u[2] == pytest.approx(np.ones(8))
    assert u[1] == pytest.approx(np.full(8, 0.5))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--backend", "replay"], "needs --log"),
        (["--log", "LOG"], "only with --backend replay"),
        (["--backend", "replay", "--log", "LOG", "--workers", "2"], "one trial at a time"),
        (["--backend", "replay", "--log", "LOG", "--limit", "401"], "the log holds 400"),
        (["--backend", "replay", "--log", "LOG", "--prior", "LOG"], "only with --strategy active"),
        (["--backend", "replay", "--log", "LOG", "--until-stable"], "only with --strategy active"),
        (["--backend", "replay", "--log", "MISSING"], "missing: k_C"),
        (["--backend", "replay", "--log", "OUTSIDE"], "k_z 1200 lies in none of the campaign's bins"),
        (["--backend", "replay", "--log", "LOG", "--strategy", "active", "--prior", "OTHER"],
         "from another parameter space"),
        (["--backend", "replay", "--log", "LOG", "--seed", "-1"], "--seed: must be >= 0"),
    ],
)
def test_bad_replay_input_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    log = _write_log(tmp_path / "real.tsv")
    text = log.read_text().split("\n")
    missing = tmp_path / "missing.tsv"
    missing.write_text("\n".join("\t".join(ln.split("\t")[:5] + ln.split("\t")[6:]) for ln in text))
    outside = tmp_path / "outside.tsv"
    fields = text[3].split("\t")
    fields[2] = "1200"
    outside.write_text("\n".join([*text[:3], "\t".join(fields), *text[4:]]))
    other = tmp_path / "other.joblib"
    small = tmp_path / "small.tsv"
    small.write_text("\n".join("\t".join(ln.split("\t")[2:]) for ln in text))  # no k_x, k_y
    if "OTHER" in args:
        assert main(["train", str(small), "--out", str(other), "--alpha", "1", "--folds", "2"]) == 0
    names = {"LOG": log, "MISSING": missing, "OUTSIDE": outside, "OTHER": other}
    argv = ["campaign", "--shape", "square", "--out", str(tmp_path / "c"),
            *[str(names.get(a, a)) for a in args]]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "c" / "campaign.sqlite").exists()


def test_recommend_refuses_what_it_cannot_answer(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    none = _write_log(tmp_path / "none.tsv", n=50, success=False)
    assert main(["recommend", str(none)]) == 2
    assert "none of the 50 trials succeeded" in capsys.readouterr().err
    log = _write_log(tmp_path / "real.tsv", n=60)
    out = tmp_path / "camp"
    assert main(_campaign(out, log, "--limit", "60")) == 0
    capsys.readouterr()
    assert main(["recommend", str(out), "--pool", str(log)]) == 2
    assert "every Z of" in capsys.readouterr().err
    assert main(["recommend", str(log), "--top", "7000"]) == 2
    assert "only 6561 candidates" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["recommend", str(out), "--pool"])
    assert exc.value.code == 2


def test_pool_and_store_keep_the_run_order(tmp_path: Path) -> None:
    cfg = CampaignConfig.from_yaml()
    store = CampaignStore(tmp_path / "s.sqlite", cfg, "square")
    pool = Pool.of_grid(cfg)
    for key in reversed(pool.keys[:5]):
        store.add(*key, pool.z(key), {"success": 1, "error": 0})
    keys, _, _ = store.labelled(in_run_order=True)
    assert keys == list(reversed(pool.keys[:5]))
    assert store.labelled()[0] == sorted(keys)
    with pytest.raises(ValueError, match="not in this campaign's pool"):
        pool.z((10**6, 0))
    store.close()


def test_fingerprint_ranks_a_real_log_with_the_stores_classifier(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = CampaignConfig.from_yaml()
    (tmp_path / "sim").mkdir()
    store = CampaignStore(tmp_path / "sim" / "campaign.sqlite", cfg, "square")
    pool = Pool.of_grid(cfg)
    y = _truth(pool.Z[:500], cfg.names)
    for key, ok in zip(pool.keys[:500], y, strict=True):
        store.add(*key, pool.z(key), {"success": int(ok), "partial_success": int(ok), "error": 0})
    store.close()
    right = _write_log(tmp_path / "real.tsv")
    flipped = _write_log(tmp_path / "flipped.tsv", flip=True)
    figures = {}
    for name, log in (("right", right), ("flipped", flipped)):
        argv = ["fingerprint", str(tmp_path / "sim"), "--real-log", str(log), "--top", "50", "--json"]
        assert main(argv) == 0
        figures[name] = json.loads(capsys.readouterr().out)["sim_to_real"]
    assert figures["right"]["roc_auc"] > 0.9 and figures["right"]["top_success"] >= 0.9
    assert figures["flipped"]["roc_auc"] < 0.1 and figures["flipped"]["top_success"] <= 0.1
    assert figures["right"]["trials"] == N_LOG and figures["right"]["top"] == 50
    assert main(["fingerprint", str(right), "--real-log", str(right)]) == 2
    assert "is not one" in capsys.readouterr().err


class _FaultyReplay(ReplayBackend):
    """The replay robot, whose trials of ``faulty`` keys fault ``times`` times before they run."""

    def __init__(self, log: ReplayLog, faulty: dict[tuple[int, int], int]) -> None:
        super().__init__(log)
        self.faulty = dict(faulty)

    def wait(self) -> list[tuple[int, int, dict[str, object]]]:
        cell, sample, row = super().wait()[0]
        if self.faulty.get((cell, sample), 0) > 0:
            self.faulty[(cell, sample)] -= 1
            return [(cell, sample, {"fault": "the controller's watchdog tripped"})]
        return [(cell, sample, row)]


def test_a_fault_is_stored_apart_run_again_and_never_learned(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from eda_ros.campaign.driver import run_campaign
    from eda_ros.campaign.strategy import GridStrategy
    from eda_ros.learn.data import load_dataset

    cfg = CampaignConfig.from_yaml()
    log = ReplayLog.load(_write_log(tmp_path / "real.tsv", n=40), cfg)
    pool = log.pool(cfg.seed)
    first, second = pool.keys[0], pool.keys[1]
    (tmp_path / "camp").mkdir()
    store = CampaignStore(tmp_path / "camp" / "campaign.sqlite", cfg, "square")
    backend = _FaultyReplay(log, {first: 1, second: 5})
    summary = run_campaign(cfg, "square", {"align_stiffness": [0.0] * 6, "align_damping": [0.0] * 6},
                           store, GridStrategy(cfg, 10, pool), backend, progress=False, pool=pool, retries=2)
    assert summary.faulted == 1 + 3 and summary.skipped == [second]
    keys = store.done_keys()
    assert first in keys and second not in keys and len(keys) == 9
    assert [f[:2] for f in store.faults()] == [first, second, second, second]
    store.close()
    assert len(load_dataset(tmp_path / "camp")) == 9  # what learns reads outcomes only
    from eda_ros.commands.campaign import status

    text = status(tmp_path / "camp")
    assert "4 faulted attempts (1 keys without an outcome yet)" in text, text
