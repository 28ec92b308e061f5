"""eda_ros.learn: parameter space and config validation, TSV import, store, classifier, feasible box."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml

from eda_ros.cli import main
from eda_ros.learn import (
    CampaignConfig,
    CampaignStore,
    Dataset,
    MalformedData,
    StoreMismatch,
    SuccessModel,
    TrainOptions,
    find_region,
    load_dataset,
    overrides_for,
    read_tsv,
    train,
)
from eda_ros.learn.model import ALPHA_GRID

HEADER = "k_x k_y k_z k_A k_B k_C damp_t damp_r success partialSuccess"
RANGES = {"k_x": (50.0, 1000.0), "k_A": (5.0, 200.0), "damp_r": (0.1, 0.9)}


def _cfg(**params: object) -> dict[str, object]:
    return {"campaign": {"parameters": params}}


def test_default_config_is_the_papers_grid() -> None:
    cfg = CampaignConfig.from_yaml()
    assert cfg.names == ["k_x", "k_y", "k_z", "k_A", "k_B", "k_C", "damp_t", "damp_r"]
    assert cfg.n_cells == 3**8 == 6561
    assert cfg.parameters[3].bins == ((5.0, 10.0), (11.0, 80.0), (81.0, 200.0))
    keys = cfg.keys()
    assert len(keys) == len(set(keys)) == 6561
    assert cfg.keys(5) == keys[:5]
    # stratified: each value inside its cell's bin; same key -> same Z and seed
    for cell, sample in keys[:50]:
        z, seed = cfg.sample(cell, sample)
        assert (z, seed) == cfg.sample(cell, sample)
        for p, b in zip(cfg.parameters, cfg.cell_bins(cell), strict=True):
            lo, hi = p.bins[b]
            assert lo <= z[p.name] <= hi
    assert cfg.config_hash("square") != cfg.config_hash("circle")


def test_z_maps_to_algorithm1_overrides() -> None:
    base = {"align_stiffness": [400.0, 400.0, 400.0, 5.0, 100.0, 100.0], "align_damping": [0.7] * 6}
    z = {"k_x": 1.0, "k_y": 2.0, "k_z": 3.0, "k_A": 4.0, "k_B": 5.0, "k_C": 6.0, "damp_t": 0.2, "damp_r": 0.9}
    o = overrides_for(z, base)
    assert o["align_stiffness"] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert o["align_damping"] == [0.2, 0.2, 0.2, 0.9, 0.9, 0.9]
    assert base["align_damping"] == [0.7] * 6  # not mutated


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (_cfg(k_q={"bins": [[1, 2]]}), "unknown parameter names k_q"),
        (_cfg(k_x={"bins": [[50, 300], [250, 700]]}), "overlap"),
        (_cfg(k_x={"bins": [[50, 300], [300, 700]]}), "overlap"),
        (_cfg(k_x={"bins": [[300, 50]]}), "empty bin"),
        (_cfg(k_x={"bins": []}), "non-empty list"),
        (_cfg(damp_t={"bins": [[0.1, 3.0]]}), "outside the allowed"),
        ({"campaign": {"parameters": {}}}, "non-empty mapping"),
        ({"campaign": {"parameters": {"k_x": {"bins": [[1, 2]]}}, "colour": 1}}, "unknown keys colour"),
        (_cfg(k_x={"bins": [["100", "200"]]}), r"bins\[0\]: not numbers"),
        (_cfg(k_x={"bins": [[False, True]]}), r"bins\[0\]: not numbers"),
        (_cfg(k_x={"bins": [[1, 2]], "sampels": 5}), "parameters.k_x: only bins is allowed, got sampels"),
        ({"campaign": {"parameters": {"k_x": {"bins": [[1, 2]]}}}, "bogus": 1}, "beside campaign: bogus"),
        (
            {"campaign": {"parameters": {"k_x": {"bins": [[1, 2]]}}, "overrides": []}},
            "overrides: need a mapping",
        ),
        (
            {"campaign": {"parameters": {"k_x": {"bins": [[1, 2]]}}, "samples_per_cell": 0}},
            "samples_per_cell",
        ),
    ],
)
def test_bad_config_is_refused(data: dict[str, object], message: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=message):
        CampaignConfig.from_dict(data)
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=str(f)):
        CampaignConfig.from_yaml(f)


def test_a_config_file_named_like_the_packaged_one_is_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("campaign.yaml").write_text(yaml.safe_dump(_cfg(k_x={"bins": [[50, 300]]})))
    for path in ("campaign.yaml", "./campaign.yaml"):
        assert CampaignConfig.from_yaml(Path(path)).n_trials == 1
    assert CampaignConfig.from_yaml().n_trials == 6561  # None: the packaged file


def test_store_refuses_a_file_that_is_not_sqlite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = CampaignConfig.from_dict(_cfg(k_x={"bins": [[50, 300]]}))
    path = tmp_path / "campaign.sqlite"
    path.write_text("not a database")
    with pytest.raises(ValueError, match="is not a campaign store"):
        CampaignStore(path, cfg, "square")
    assert path.read_text() == "not a database"
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["campaign", "--shape", "square", "--out", str(afile), "--limit", "1"]) == 2
    assert "is a file, not a campaign directory" in capsys.readouterr().err


def test_store_refuses_another_configuration_and_duplicates(tmp_path: Path) -> None:
    cfg = CampaignConfig.from_dict(_cfg(k_x={"bins": [[50, 300], [301, 700]]}))
    path = tmp_path / "campaign.sqlite"
    store = CampaignStore(path, cfg, "square")
    z, _ = cfg.sample(0, 0)
    store.add(0, 0, z, {"success": 1, "partial_success": 1, "reason": "ok", "error": 0})
    with pytest.raises(sqlite3.IntegrityError):
        store.add(0, 0, z, {"success": 0})
    store.close()
    assert CampaignStore(path, cfg, "square").done_keys() == {(0, 0)}
    with pytest.raises(StoreMismatch, match="another campaign configuration"):
        CampaignStore(path, cfg, "circle")
    other = CampaignConfig.from_dict(_cfg(k_x={"bins": [[50, 300], [301, 800]]}))
    with pytest.raises(StoreMismatch, match="another campaign configuration"):
        CampaignStore(path, other, "square")


def test_an_empty_store_takes_the_configuration_that_opens_it(tmp_path: Path) -> None:
    """A store that holds no trial and no fault (its first run stopped before a trial: no robot
    answering, another robot profile) is taken over by another configuration; one with a fault is not."""
    cfg = CampaignConfig.from_yaml()
    path = tmp_path / "campaign.sqlite"
    CampaignStore(path, cfg, "square").close()
    store = CampaignStore(path, cfg, "circle")
    store.add_fault(0, 0, "the controller's watchdog tripped")
    store.close()
    assert len(CampaignStore(path, cfg, "circle").faults()) == 1
    with pytest.raises(StoreMismatch, match="another campaign configuration"):
        CampaignStore(path, cfg, "square")


def test_store_mismatch_names_what_differs(tmp_path: Path) -> None:
    """The refusal dumped the whole stored configuration (~2 KB of JSON); now the values that differ."""
    import dataclasses

    from eda_ros.commands.campaign import effective_config

    cfg = effective_config(CampaignConfig.from_yaml(), {}, None)
    path = tmp_path / "campaign.sqlite"
    store = CampaignStore(path, cfg, "square")
    store.add(0, 0, cfg.sample(0, 0)[0], {"success": 0, "partial_success": 0, "reason": "stuck", "error": 0})
    store.close()

    def refusal(config: CampaignConfig, shape: str = "square") -> str:
        with pytest.raises(StoreMismatch) as err:
            CampaignStore(path, config, shape)
        text = str(err.value)
        assert text.startswith(f"{path}: made by another campaign configuration (")
        assert text.endswith("; use another --out or --force to start over") and len(text) < 600
        return text

    text = refusal(effective_config(cfg, {"touch_force": 20.0}, None))
    assert "(overrides.touch_force: store 10.0, now 20.0);" in text
    assert "(shape: store square, now circle);" in refusal(cfg, "circle")
    wider = ((5.0, 10.0), (11.0, 90.0), (91.0, 200.0))
    bins = [p if p.name != "k_A" else dataclasses.replace(p, bins=wider) for p in cfg.parameters]
    text = refusal(dataclasses.replace(cfg, parameters=tuple(bins)))
    assert "(parameters.k_A.bins[1][1]: store 80.0, now 90.0; parameters.k_A.bins[2][0]: store 81.0, " in text
    stiff = {**cfg.overrides, "align_stiffness": [400.0, 400.0, 400.0, 7.0, 100.0, 100.0]}
    text = refusal(dataclasses.replace(cfg, overrides=stiff, inputs={**cfg.inputs, "urdf": "0" * 16}))
    assert "inputs.urdf: store " in text and ", now 0000000000000000" in text
    assert "overrides.align_stiffness[3]: store 5.0, now 7.0" in text
    fewer = dataclasses.replace(cfg, parameters=cfg.parameters[:7], seed=3, samples_per_cell=2)
    text = refusal(fewer)
    assert 'parameters.damp_r: store {"bins": [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]}, now not set' in text
    assert "samples_per_cell: store 1, now 2" in text and "seed: store 0, now 3" in text
    text = refusal(dataclasses.replace(cfg, overrides={}))  # every Algorithm 1 value: six named
    assert text.count(": store ") == 6 and f"; and {len(cfg.overrides) - 6} more)" in text


def test_tsv_import_valid_and_malformed_lines(tmp_path: Path) -> None:
    good = tmp_path / "good.tsv"
    good.write_text(
        f"{HEADER}\n"
        "400\t400\t400\t5\t100\t100\t0.7\t0.7\ttrue\ttrue\n"
        "\n"
        "800 800 800 150 150 150 0.2 0.9 false true\n"
    )
    ds, errors = read_tsv(good)
    assert errors == []
    assert ds.names == ["k_x", "k_y", "k_z", "k_A", "k_B", "k_C", "damp_t", "damp_r"]
    assert ds.X.shape == (2, 8) and ds.X[1, 3] == 150.0
    assert ds.y is not None and ds.y.tolist() == [1, 0]
    assert ds.partial is not None and ds.partial.tolist() == [1, 1]

    bad = tmp_path / "bad.tsv"
    bad.write_text(
        f"{HEADER}\n"
        "400 400 400 5 100 100 0.7 0.7 true false\n"  # line 2 ok
        "400 400 400 5 100 100 0.7 true false\n"  # line 3: 9 fields
        "400 400 abc 5 100 100 0.7 0.7 true false\n"  # line 4: not a number
        "400 400 400 5 100 100 0.7 0.7 yes false\n"  # line 5: bad boolean
        "400 400 400 5 100 100 0.7 nan true false\n"  # line 6: not finite
    )
    with pytest.raises(MalformedData) as exc:
        read_tsv(bad)
    assert [n for n, _ in exc.value.errors] == [3, 4, 5, 6]
    msg = str(exc.value)
    assert "line 3: 9 fields, expected 10" in msg and "line 4: k_z: not a number" in msg
    assert "line 5: success: expected true/false" in msg and "line 6: damp_r: not finite" in msg
    ds, errors = read_tsv(bad, skip_bad=True)
    assert len(ds) == 1 and len(errors) == 4

    unknown = tmp_path / "unknown.tsv"
    unknown.write_text("k_x k_w success\n1 2 true\n")
    with pytest.raises(ValueError, match="line 1: unknown columns k_w"):
        read_tsv(unknown)


def _synthetic(n: int, seed: int = 0) -> Dataset:
    """Success iff K_A in [5, 20] and xi_r in [0.4, 0.8] (noise free); k_x irrelevant; ~4 % succeed."""
    names = list(RANGES)
    lo = np.array([RANGES[k][0] for k in names])
    hi = np.array([RANGES[k][1] for k in names])
    X = np.random.default_rng(seed).uniform(lo, hi, size=(n, len(names)))
    y = ((X[:, 1] <= 20.0) & (X[:, 2] >= 0.4) & (X[:, 2] <= 0.8)).astype(np.int64)
    return Dataset(names, X, y, None, "synthetic")


@pytest.fixture(scope="module")
def synthetic_model() -> SuccessModel:
    bins = {k: [list(v)] for k, v in RANGES.items()}
    return train(_synthetic(3000), TrainOptions(folds=2, seed=0), bins)


def test_noisy_labels_get_the_larger_penalty() -> None:
    data = _synthetic(1500, seed=2)
    assert data.y is not None
    flip = np.random.default_rng(3).random(len(data)) < 0.25  # a quarter of the outcomes flipped
    noisy = Dataset(data.names, data.X, np.where(flip, 1 - data.y, data.y), None, "noisy synthetic")
    m = train(noisy, TrainOptions(folds=2, seed=0)).metrics
    assert m["alpha"] == max(ALPHA_GRID), m["alpha_cv_auc"]
    fixed = train(noisy, TrainOptions(folds=2, seed=0, alpha=1e-4)).metrics
    assert fixed["alpha"] == 1e-4 and "alpha_cv_auc" not in fixed


def test_synthetic_feasible_box_is_recovered(synthetic_model: SuccessModel) -> None:
    m = synthetic_model.metrics
    assert m["folds"] == 2 and m["roc_auc"] > 0.98 and m["balanced_accuracy"] > 0.9
    # the penalty was chosen by cross-validation: noise-free labels do not want the largest one
    assert set(m["alpha_cv_auc"]) == {f"{a:g}" for a in ALPHA_GRID} and m["alpha"] < max(ALPHA_GRID)
    assert m["alpha_cv_auc"][f"{m['alpha']:g}"] == m["roc_auc"]
    # held-out data from another seed
    test = _synthetic(2000, seed=1)
    p = synthetic_model.predict(test.X)
    assert test.y is not None and np.mean((p >= 0.5) == test.y) > 0.97
    region = find_region(synthetic_model, 0.5, n_ticks=81)
    assert region.box is not None and region.min_probability >= 0.5
    (kx0, kx1), (ka0, ka1), (dr0, dr1) = region.box
    # the box is the model's inner approximation of the truth K_A in [5, 20], xi_r in [0.4, 0.8]
    assert ka0 == pytest.approx(5.0, abs=1.0) and ka1 == pytest.approx(20.0, abs=7.5)
    assert dr0 == pytest.approx(0.4, abs=0.06) and dr1 == pytest.approx(0.8, abs=0.06)
    assert kx1 - kx0 > 0.85 * (1000.0 - 50.0)  # the irrelevant parameter keeps (nearly) its whole range
    ka_runs = region.slice_intervals["k_A"]
    assert len(ka_runs) == 1 and ka_runs[0][1] == pytest.approx(20.0, abs=5.0)


def test_cli_train_predict_region_and_bad_input(
    tmp_path: Path, synthetic_model: SuccessModel, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "m.joblib"
    synthetic_model.save(model)
    assert main(["predict", str(model), "--set", "k_x=500", "k_A=10", "damp_r=0.6"]) == 0
    p_in = float(capsys.readouterr().out.split("=")[1])
    assert main(["predict", str(model), "--set", "k_x=500", "k_A=150", "damp_r=0.6"]) == 0
    p_out = float(capsys.readouterr().out.split("=")[1])
    assert p_in > 0.9 and p_out < 0.1
    assert main(["predict", str(model), "--set", "k_x=500", "k_Q=10", "k_W=1", "damp_r=0.6"]) == 2
    assert "unknown parameter(s) k_Q, k_W" in capsys.readouterr().err
    assert main(["predict", str(model), "--set", "k_x=500"]) == 2
    assert "missing parameter(s) k_A, damp_r" in capsys.readouterr().err

    # data whose parameters differ from the model's
    tsv = tmp_path / "robot.tsv"
    tsv.write_text(f"{HEADER}\n" + "400 400 400 5 100 100 0.7 0.7 true false\n" * 3)
    assert main(["predict", str(model), "--data", str(tsv)]) == 2
    assert "do not match the model's" in capsys.readouterr().err

    # labelled data with the model's parameters: metrics on it and a CSV
    test = _synthetic(400, seed=2)
    rows = "\n".join(
        " ".join(f"{v:.6g}" for v in x) + (" true" if t else " false")
        for x, t in zip(test.X, test.y, strict=True)
    )
    f = tmp_path / "syn.tsv"
    f.write_text("k_x k_A damp_r success\n" + rows + "\n")
    assert main(["predict", str(model), "--data", str(f), "--out", str(tmp_path / "p.csv")]) == 0
    out = capsys.readouterr().out
    assert f"on {f} (400 rows): ROC AUC" in out and "held out" not in out
    assert len((tmp_path / "p.csv").read_text().splitlines()) == 401

    # train from TSV: CV metrics printed, the model file carries names and bins
    assert main(["train", str(f), "--out", str(tmp_path / "t.joblib"), "--folds", "2", "--hidden", "8"]) == 0
    out = capsys.readouterr().out
    assert "2-fold stratified CV" in out and "ROC AUC" in out and "Brier" in out
    loaded = SuccessModel.load(tmp_path / "t.joblib")
    assert loaded.names == ["k_x", "k_A", "damp_r"] and loaded.bins["k_A"][0] == [5.0, 10.0]
    assert main(["train", str(f), "--out", str(tmp_path / "t.joblib")]) == 2  # no overwrite without --force
    assert "exists" in capsys.readouterr().err
    assert main(["train", str(tmp_path / "bad.tsv"), "--out", str(tmp_path / "u.joblib")]) == 2
    for flags, needle in ((["--hidden", "0"], "--hidden"), (["--max-iter", "0"], "--max-iter"),
                          (["--alpha", "inf"], "--alpha")):
        assert main(["train", str(f), "--out", str(tmp_path / "v.joblib"), *flags]) == 2
        assert needle in capsys.readouterr().err
    assert main(["train", str(f), "--out", str(tmp_path), "--force"]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["predict", str(tsv), "--set", "k_x=1"]) == 2
    assert "not a model file" in capsys.readouterr().err

    # region: box, intervals, slice PNGs
    out_dir = tmp_path / "region"
    assert main(["region", str(model), "--out", str(out_dir), "--pairs", "k_A,damp_r"]) == 0
    assert "largest feasible box" in capsys.readouterr().out
    assert (out_dir / "region.json").exists()
    assert (out_dir / "slice_k_A_damp_r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["region", str(model), "--pairs", "k_A,k_Q"]) == 2


def test_train_from_a_campaign_store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = CampaignConfig.from_dict(
        _cfg(
            k_A={"bins": [[5, 10], [11, 80], [81, 200]]},
            damp_r={"bins": [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]},
        )
    )
    out = tmp_path / "camp"
    out.mkdir()
    store = CampaignStore(out / "campaign.sqlite", cfg, "square")
    for cell in range(cfg.n_cells):
        for sample in range(12):
            z, _ = cfg.sample(cell, sample)
            ok = int(z["k_A"] <= 20.0 and 0.4 <= z["damp_r"] <= 0.8)
            store.add(cell, sample, z, {"success": ok, "partial_success": ok, "reason": "", "error": 0})
    # a trial that raised is stored but not trained on
    z, _ = cfg.sample(0, 99)
    store.add(0, 99, z, {"success": 0, "reason": "exception: boom", "error": 1})
    store.close()
    assert load_dataset(out).hole is None  # these records left the hole displacement out
    model = tmp_path / "m.joblib"
    assert main(["train", str(out), "--out", str(model), "--folds", "3", "--hidden", "16"]) == 0
    text = capsys.readouterr().out
    assert "108 trials" in text and "3-fold stratified CV" in text
    m = SuccessModel.load(model)
    assert m.names == ["k_A", "damp_r"]
    assert m.bins["damp_r"] == [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]
    assert m.metrics["roc_auc"] > 0.9
    # every trial failed: nothing to learn, said clearly
    empty = tmp_path / "fail"
    empty.mkdir()
    store = CampaignStore(empty / "campaign.sqlite", cfg, "square")
    for cell in range(cfg.n_cells):
        z, _ = cfg.sample(cell, 0)
        store.add(cell, 0, z, {"success": 0, "reason": "no contact", "error": 0})
    store.close()
    assert main(["train", str(empty), "--out", str(tmp_path / "n.joblib")]) == 2
    assert "every trial has the same outcome" in capsys.readouterr().err


def test_nothing_is_overwritten_without_force(
    tmp_path: Path, synthetic_model: SuccessModel, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "m.joblib"
    synthetic_model.save(model)
    data = tmp_path / "d.tsv"
    data.write_text("k_x k_A damp_r\n500 10 0.6\n500 150 0.6\n")
    csv_out = tmp_path / "p.csv"
    csv_out.write_text("keep me\n")
    assert main(["predict", str(model), "--data", str(data), "--out", str(csv_out)]) == 2
    assert "p.csv exists (use --force" in capsys.readouterr().err
    assert csv_out.read_text() == "keep me\n"
    assert main(["predict", str(model), "--data", str(data), "--out", str(csv_out), "--force"]) == 0
    assert len(csv_out.read_text().splitlines()) == 3

    region_dir = tmp_path / "region"
    region_dir.mkdir()
    (region_dir / "region.json").write_text("{}")
    args = ["region", str(model), "--out", str(region_dir), "--pairs", "k_A,damp_r", "--ticks", "9"]
    assert main(args) == 2
    assert "region.json exists (use --force" in capsys.readouterr().err
    assert (region_dir / "region.json").read_text() == "{}" and not list(region_dir.glob("*.png"))
    assert main([*args, "--force"]) == 0
    assert (region_dir / "region.json").read_text() != "{}"
    (region_dir / "region.json").unlink()
    (region_dir / "region.png").unlink()
    png = region_dir / "slice_k_A_damp_r.png"
    png.write_bytes(b"precious")  # a slice map alone is protected too
    assert main(args) == 2
    assert "slice_k_A_damp_r.png exists (use --force" in capsys.readouterr().err
    assert png.read_bytes() == b"precious" and not (region_dir / "region.json").exists()
    (tmp_path / "afile").write_text("x")
    assert main([*args[:3], str(tmp_path / "afile"), *args[4:]]) == 2
    assert "is a file, not a directory" in capsys.readouterr().err


def test_predict_set_rejects_repeated_and_non_finite_values(
    tmp_path: Path, synthetic_model: SuccessModel, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "m.joblib"
    synthetic_model.save(model)
    base = ["predict", str(model), "--set", "k_x=500", "k_A=10"]
    assert main([*base, "damp_r=0.6", "k_x=900"]) == 2
    assert "k_x: given twice" in capsys.readouterr().err
    assert main([*base, "damp_r=nan"]) == 2
    assert "damp_r: not finite" in capsys.readouterr().err
    assert main([*base, "damp_r=0.6", "--threshold", "7"]) == 2
    assert "--threshold" in capsys.readouterr().err
    assert main([*base, "damp_r=0.6", "--out", str(tmp_path / "p.csv")]) == 2
    assert "--out: only with --data" in capsys.readouterr().err


def test_tsv_comments_bom_form_feed_and_encoding(tmp_path: Path) -> None:
    """# lines are comments (also before the header), a UTF-8 BOM is skipped, a form feed inside a row
    does not shift the reported line numbers, 1_00 is not a number, non-UTF-8 text is named."""
    f = tmp_path / "log.tsv"
    f.write_bytes(b"\xef\xbb\xbf# exported from the robot\nk_x k_A damp_r success\n100 10 0.5 true\n"
                  b"# a note\n200 20 0.6\x0c false\n1_00 10 0.5 true\n")
    with pytest.raises(MalformedData) as err:
        read_tsv(f)
    assert err.value.errors == [(6, "k_x: not a number: '1_00'")]
    data, bad = read_tsv(f, skip_bad=True)
    assert len(data) == 2 and bad == [(6, "k_x: not a number: '1_00'")]
    latin = tmp_path / "latin.tsv"
    latin.write_bytes("k_x k_A damp_r\n100 10 0.5 # caf\xe9\n".encode("latin-1"))
    with pytest.raises(ValueError, match="latin.tsv: not UTF-8 text"):
        read_tsv(latin)


def test_a_log_outside_the_campaign_bins_keeps_its_own_range(tmp_path: Path) -> None:
    """A real-robot log beyond the packaged bins (k_x 1500-3000 N/m): the model's bins are the data's
    range, so eda-ros region cannot report a box where no trial was run."""
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(120):
        k_x, k_a, d = rng.uniform(1500, 3000), rng.uniform(5, 200), rng.uniform(0.1, 0.9)
        ok = "true" if k_a < 60 else "false"
        rows.append(f"{k_x:.1f} 400 400 {k_a:.1f} 100 100 0.7 {d:.3f} {ok} false")
    tsv = tmp_path / "robot.tsv"
    tsv.write_text(f"{HEADER}\n" + "\n".join(rows) + "\n")
    out = tmp_path / "m.joblib"
    assert main(["train", str(tsv), "--out", str(out), "--folds", "2"]) == 0
    lo, hi = SuccessModel.load(out).bins["k_x"][0][0], SuccessModel.load(out).bins["k_x"][-1][1]
    assert 1500 <= lo < 1600 and 2900 < hi <= 3000


class _Surface:
    """A stand-in for the fitted pipeline: P(success) = ``f(X)`` (predict_proba's second column)."""

    def __init__(self, f: object) -> None:
        self.f = f

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        p = np.asarray(self.f(X))  # type: ignore[operator]
        return np.column_stack([1.0 - p, p])


def _surface_model(f: object) -> SuccessModel:
    return SuccessModel(_Surface(f), ["k_x", "k_A"], {"k_x": [[-1.0, 1.0]], "k_A": [[-1.0, 1.0]]})  # type: ignore[arg-type]


def _check_box(model: SuccessModel, box: list[tuple[float, float]], threshold: float) -> float:
    """Minimum P over a dense grid of the box."""
    axes = [np.linspace(lo, hi, 41) for lo, hi in box]
    pts = np.array(np.meshgrid(*axes)).reshape(len(box), -1).T
    return float(model.predict(pts).min())


def test_region_of_a_feasible_set_that_is_not_a_box() -> None:
    """An L: the runs through its corner span both whole axes, whose middle (0, 0) is infeasible.
    Re-centring there once collapsed the box to that point, reported with P 0.1 < threshold."""
    def f(X: np.ndarray) -> np.ndarray:
        return np.where((X[:, 0] < -0.5) | (X[:, 1] < -0.5), 0.9 - 0.01 * (X[:, 0] + X[:, 1]), 0.1)

    model = _surface_model(f)
    region = find_region(model, 0.5)
    assert region.box is not None and region.min_probability >= 0.5
    (x0, x1), (y0, y1) = region.box
    assert x1 < -0.5 or y1 < -0.5  # one arm of the L
    assert (x1 - x0) * (y1 - y0) > 0.4 * 2.0  # most of the arm (0.5 x 2)
    assert _check_box(model, region.box, 0.5) >= 0.5


def test_region_check_excludes_an_infeasible_pocket_between_the_probe_points() -> None:
    """A pocket at (0.3, 0.3) that the probe grid (-1, 0, 1 per axis) misses: the random check points
    find it, and the box shrinks until it is out instead of being reported with min P 0.1."""
    def f(X: np.ndarray) -> np.ndarray:
        pocket = np.hypot(X[:, 0] - 0.3, X[:, 1] - 0.3) < 0.1
        return np.where(pocket, 0.1, 0.9 - 0.01 * (X[:, 0] + X[:, 1]))

    model = _surface_model(f)
    region = find_region(model, 0.5)
    assert region.box is not None and region.min_probability >= 0.5
    (x0, x1), (y0, y1) = region.box
    assert min(x1, y1) <= 0.2 + 1e-9 or max(x0, y0) >= 0.4 - 1e-9  # the pocket is outside
    assert (x1 - x0) * (y1 - y0) > 0.5 * 4.0
    assert _check_box(model, region.box, 0.5) >= 0.5
    # nothing feasible: no box, the best P found reported
    none = find_region(_surface_model(lambda X: np.full(len(X), 0.3)), 0.5)
    assert none.box is None and none.min_probability == pytest.approx(0.3)


def test_region_of_a_model_of_16_trials_is_feasible(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A model of 16 campaign trials (random outcomes): eda-ros region reported a box of single points
    with min P 0.041 < 0.5 (the re-centred point of the runs through the start was infeasible)."""
    cfg = CampaignConfig.from_yaml()
    keys = cfg.keys(16)
    X = np.array([[cfg.sample(c, s)[0][n] for n in cfg.names] for c, s in keys])
    y = (np.random.default_rng(0).random(16) < 0.3).astype(np.int64)
    bins = {p.name: [list(b) for b in p.bins] for p in cfg.parameters}
    model = train(Dataset(cfg.names, X, y, None, "16 trials"), TrainOptions(folds=2, seed=0), bins)
    path = tmp_path / "m.joblib"
    model.save(path)
    out = tmp_path / "region"
    code = main(["region", str(path), "--threshold", "0.5", "--out", str(out), "--pairs", "k_x,k_A"])
    text = capsys.readouterr().out
    saved = json.loads((out / "region.json").read_text())
    if saved["box"] is None:
        assert code == 1 and ("no feasible box" in text or "no Z with" in text)
        return
    assert code == 0 and "largest feasible box" in text
    assert saved["min_probability_in_box"] >= 0.5
    box = [tuple(saved["box"][n]) for n in cfg.names]
    assert any(hi > lo for lo, hi in box)  # not a single point
    centre = np.array([[saved["centre"][n] for n in cfg.names]])
    assert model.predict(centre)[0] >= 0.5
    corners = np.array([[b[(k >> i) & 1] for i, b in enumerate(box)] for k in range(2 ** len(box))])
    assert model.predict(corners).min() >= 0.5


def test_region_feasible_only_between_the_ticks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """P >= 0.5 only on a strip narrower than a tick (0.05 apart): no box, and the message says that the
    grid missed it (not that no Z is feasible)."""
    model = _surface_model(lambda X: np.where(np.abs(X[:, 0] - 0.0125) < 0.005, 0.9, 0.2))
    region = find_region(model, 0.5)
    assert region.box is None and region.best_sampled == pytest.approx(0.9)
    assert region.min_probability == pytest.approx(0.2)
    monkeypatch.setattr(SuccessModel, "load", classmethod(lambda cls, path: model))
    assert main(["region", str(tmp_path / "m.joblib")]) == 1
    out = capsys.readouterr().out
    assert "no feasible box on the grid of 41 ticks" in out and "best sampled 0.900" in out
    assert main(["region", str(tmp_path / "m.joblib"), "--threshold", "0.95"]) == 1
    assert "no Z with P(success) >= 0.95 found (best 0.900)" in capsys.readouterr().out


def test_predict_says_when_the_data_is_the_training_data(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """predict --data printed "held out: ROC AUC" for any data, the training file too."""
    test = _synthetic(300, seed=4)
    assert test.y is not None
    rows = "".join(
        " ".join(f"{v:.6g}" for v in x) + (" true\n" if t else " false\n")
        for x, t in zip(test.X, test.y, strict=True)
    )
    f = tmp_path / "train.tsv"
    f.write_text("k_x k_A damp_r success\n" + rows)
    model = tmp_path / "m.joblib"
    assert main(["train", str(f), "--out", str(model), "--folds", "2", "--hidden", "8"]) == 0
    capsys.readouterr()
    loaded = SuccessModel.load(model)
    assert loaded.trained_on == str(f) and loaded.trained_digest == load_dataset(f).digest()

    def metrics_line(data: Path) -> str:
        assert main(["predict", str(model), "--data", str(data)]) == 0
        (line,) = [ln for ln in capsys.readouterr().out.splitlines() if "ROC AUC" in ln]
        return line

    line = metrics_line(f)
    assert line.startswith(f"on {f} (300 rows; the data the model was trained on: not held out): ROC AUC")
    copy = tmp_path / "copy.tsv"
    copy.write_text("# the same rows\n" + f.read_text())
    assert "the data the model was trained on: not held out" in metrics_line(copy)
    other = tmp_path / "other.tsv"
    other.write_text("k_x k_A damp_r success\n" + rows.split("\n", 1)[1])
    assert metrics_line(other).startswith(f"on {other} (299 rows): ROC AUC")
    f.write_text(f.read_text() + "500 10 0.6 true\n")  # the training file grew
    line = metrics_line(f)
    assert "(301 rows; the file the model was trained on, changed since: its rows of then are not" in line
    # a model file from before the digest: the path alone tells
    loaded.trained_digest = ""
    loaded.save(model)
    assert "(301 rows; the file the model was trained on: not held out)" in metrics_line(f)
