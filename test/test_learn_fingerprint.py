"""eda-ros fingerprint and eda_ros.learn.fingerprint: success per bin of a store, distance to a reference."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml

from eda_ros.cli import main
from eda_ros.config_paths import config_file
from eda_ros.learn import CampaignConfig, CampaignStore
from eda_ros.learn.fingerprint import fingerprint, load_reference, reference_from_dict

SAMPLES = 4
BINS_KX = [[50, 300], [301, 700], [701, 1000]]
BINS_KB = [[5, 10], [11, 80], [81, 200]]


def _outcome(i: int, j: int, s: int) -> tuple[int, int]:
    """(success, partial_success) of sample s of the cell with k_x bin i, k_B bin j; partial success
    includes success, as the trial runner records it."""
    ok = int(j == 2 or (j == 1 and s == 0) or (i == 0 and j == 0))
    return ok, int(ok or (j == 0 and s == 1))


def _store(path: Path) -> Path:
    """A store of k_x x k_B, 4 samples per cell, outcomes by :func:`_outcome`, one trial that raised.

    By hand: k_B bins 4/12, 3/12, 12/12 succeeded = 33.33 / 25 / 100 %; k_x bins 9/12, 5/12, 5/12 =
    75 / 41.67 / 41.67 %; overall 19/36 = 52.78 %. Partial only (partial, not success): the k_B low bin
    of sample 1 with k_x not low: 2 trials, k_B 16.67 / 0 / 0 %, k_x 0 / 8.33 / 8.33 %, overall 5.56 %.
    """
    cfg = CampaignConfig.from_dict({"parameters": {"k_x": {"bins": BINS_KX}, "k_B": {"bins": BINS_KB}}})
    path.mkdir()
    store = CampaignStore(path / "campaign.sqlite", cfg, "square")
    for cell in range(cfg.n_cells):
        i, j = cfg.cell_bins(cell)
        for s in range(SAMPLES):
            z, _ = cfg.sample(cell, s)
            ok, part = _outcome(i, j, s)
            store.add(cell, s, z, {"success": ok, "partial_success": part, "reason": "", "error": 0})
    z, _ = cfg.sample(0, 99)  # raised: left out
    store.add(0, 99, z, {"success": 1, "partial_success": 1, "reason": "exception: boom", "error": 1})
    store.close()
    return path


def _ref(tmp_path: Path, params: dict[str, object], **top: object) -> Path:
    path = tmp_path / "ref.yaml"
    body = {"source": "a test", "success_pct": 50.0, **top, "parameters": params}
    path.write_text(yaml.safe_dump({"fingerprint": body}))
    return path


def test_fingerprint_of_a_store_with_known_outcomes(tmp_path: Path) -> None:
    fp = fingerprint(_store(tmp_path / "camp"))
    assert fp.names == ["k_x", "k_B"] and fp.trials == 36 and fp.shape == "square"
    assert fp.success_pct == pytest.approx(100 * 19 / 36)
    assert fp.partial_pct == pytest.approx(100 * 2 / 36)
    kx, kb = fp["k_x"], fp["k_B"]
    assert kx.bins == ((50, 300), (301, 700), (701, 1000)) and kx.trials == kb.trials == (12, 12, 12)
    assert kx.success_pct == pytest.approx((75.0, 100 * 5 / 12, 100 * 5 / 12))
    assert kb.success_pct == pytest.approx((100 / 3, 25.0, 100.0))
    assert kx.partial_pct == pytest.approx((0.0, 100 / 12, 100 / 12))
    assert kb.partial_pct == pytest.approx((100 / 6, 0.0, 0.0))
    assert kb.trend == pytest.approx(100 - 100 / 3)


def test_distance_to_a_reference_by_hand(tmp_path: Path) -> None:
    fp = fingerprint(_store(tmp_path / "camp"))
    ref = load_reference(
        _ref(
            tmp_path,
            {
                "k_x": {"bins": BINS_KX, "success_pct": [45, 40, 40]},
                "k_A": {"bins": BINS_KB, "success_pct": [10, 10, 10]},
                "k_B": {"bins": BINS_KB, "success_pct": [0, 20, 100], "partial_pct": [10, 0, 5]},
            },
        )
    )
    cmp = fp.distance(ref)
    # partial only, where both give it (k_B): |16.67-10| + |0-0| + |0-5| over 3 bins
    assert list(cmp.partial_differences) == ["k_B"] and cmp.partial_bins_compared == 3
    assert cmp.partial_mean_abs_diff == pytest.approx((100 / 6 - 10 + 5) / 3)
    # |75-45| + |41.67-40| * 2 + |33.33-0| + |25-20| + |100-100|, over 6 bins
    assert cmp.mean_abs_diff == pytest.approx((30 + 2 * (500 / 12 - 40) + 100 / 3 + 5) / 6)
    assert cmp.bins_compared == 6 and cmp.only_reference == ["k_A"] and cmp.only_here == []
    trends = {t.name: (t.label, t.reference_label, t.agree) for t in cmp.trends}
    # k_x: store 41.67 - 75 = -33.3 (falling), reference 40 - 45 = -5 (flat); k_B both rising
    assert trends == {"k_x": ("falling", "flat", False), "k_B": ("rising", "rising", True)}
    assert cmp.agreeing == ["k_B"]
    # a threshold above 66.7 points makes the store's k_B trend flat too
    assert [t.label for t in fp.distance(ref, trend_threshold=70).trends] == ["flat", "flat"]


def test_the_square_reference_loads_and_is_at_distance_zero_from_itself() -> None:
    ref = load_reference(config_file("fingerprint_square_real.yaml"))
    assert ref.names == ["k_x", "k_y", "k_z", "k_A", "k_B", "k_C", "damp_t", "damp_r"]
    assert ref.success_pct == 9.8 and ref.trials == 6561 and ref.shape == "square"
    assert "KUKA LBR iiwa 14" in ref.provenance and "6,561" in ref.provenance
    assert ref["k_z"].success_pct == (0.3, 9.1, 20.1) and ref["k_C"].trials == (2187, 2187, 2187)
    # the bins are the packaged campaign's
    cfg = CampaignConfig.from_yaml()
    assert [ref[p.name].bins for p in cfg.parameters] == [p.bins for p in cfg.parameters]
    assert ref.partial_pct == 24.6 and ref["k_B"].partial_pct == (0.0, 30.4, 43.3)
    cmp = ref.distance(ref)
    assert cmp.mean_abs_diff == 0.0 and cmp.bins_compared == 24 and len(cmp.agreeing) == 8
    assert cmp.partial_mean_abs_diff == 0.0 and cmp.partial_bins_compared == 24
    # strong trends at the default 10 points: k_z, k_B, k_C rising, the rest flat
    assert {t.name for t in cmp.trends if t.label == "rising"} == {"k_z", "k_B", "k_C"}
    assert {t.label for t in cmp.trends if t.name not in {"k_z", "k_B", "k_C"}} == {"flat"}
    # its own dictionary form reads back the same
    assert reference_from_dict(ref.to_dict(), ref.source) == ref


def test_cli_table_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = _store(tmp_path / "camp")
    ref = _ref(tmp_path, {"k_B": {"bins": BINS_KB, "success_pct": [0, 20, 100]}})
    out = tmp_path / "fp"
    assert main(["fingerprint", str(store), "--reference", str(ref), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "36 trials, success 52.8 % (19 succeeded), partial only 5.6 %" in text
    assert "k_B" in text and "81-200" in text and "+33.3" in text
    assert "trends agree on 1 of 1 parameters" in text and "not in the reference: k_x" in text
    # (33.33 + 5 + 0) / 3
    assert "mean |store - reference| = 12.8 points over 3 of 3 bins" in text
    assert "partial only: mean" not in text  # the reference gives no partial-only rates
    assert (out / "fingerprint.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads((out / "fingerprint.json").read_text())
    assert saved["comparison"]["mean_abs_diff_points"] == pytest.approx((100 / 3 + 5) / 3, abs=1e-3)
    # --json prints the same document; nothing is overwritten without --force
    assert main(["fingerprint", str(store), "--reference", str(ref), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == saved
    assert main(["fingerprint", str(store), "--out", str(out)]) == 2
    assert "exist(s) (use --force" in capsys.readouterr().err
    assert main(["fingerprint", str(store / "campaign.sqlite"), "--out", str(out), "--force"]) == 0
    alone = capsys.readouterr().out
    assert "reference" not in alone and "k_B +66.7 (rising)" in alone
    assert main(["fingerprint", str(store), "--trend-threshold", "70"]) == 0
    assert "k_B +66.7 (flat)" in capsys.readouterr().out
    # the packaged square reference by its short name: k_x and k_B have the campaign's bins
    assert main(["fingerprint", str(store), "--reference", "square"]) == 0
    text = capsys.readouterr().out
    assert "over 6 of 6 bins" in text
    # partial only against the real log's: k_x 0 / 8.3 / 8.3 and k_B 16.7 / 0 / 0 % here
    assert ("partial only: mean |store - reference| = 24.6 points over 6 bins (reference partial only "
            "24.6 %)") in text


def test_a_real_robot_log_is_binned_by_value(tmp_path: Path) -> None:
    tsv = tmp_path / "robot.tsv"
    rows = ["k_z k_B success partialSuccess"]
    # 300.5 lies between the bins 50-300 and 301-700: it counts to the lower one
    rows += ["100 7 false false", "300.5 50 true true", "500 60 false true", "900 150 true true"]
    tsv.write_text("\n".join(rows) + "\n")
    fp = fingerprint(tsv)
    assert fp.trials == 4 and fp.success_pct == 50.0 and fp.partial_pct == 25.0
    assert fp["k_z"].trials == (2, 1, 1) and fp["k_z"].success_pct == (50.0, 0.0, 100.0)
    assert fp["k_B"].trials == (1, 2, 1) and fp["k_B"].partial_pct == (0.0, 50.0, 0.0)
    tsv.write_text("k_z success\n20 true\n")
    with pytest.raises(ValueError, match=r"k_z: 1 value\(s\) outside its bins 50-300 \| 301-700"):
        fingerprint(tsv)


@pytest.mark.parametrize(
    ("params", "top", "message"),
    [
        ({"k_Q": {"bins": BINS_KB, "success_pct": [1, 2, 3]}}, {}, "unknown parameter k_Q"),
        ({"k_B": {"success_pct": [1, 2, 3]}}, {}, "fingerprint.parameters.k_B.bins: missing"),
        ({"k_B": {"bins": BINS_KB}}, {}, "fingerprint.parameters.k_B.success_pct: missing"),
        (
            {"k_B": {"bins": BINS_KB, "success_pct": [1, 120, 3]}},
            {},
            r"k_B.success_pct\[1\]: 120 outside \[0, 100\]",
        ),
        ({"k_B": {"bins": BINS_KB, "success_pct": [-1, 2, 3]}}, {}, r"success_pct\[0\]: -1 outside"),
        ({"k_B": {"bins": BINS_KB, "success_pct": [1, 2]}}, {}, "need a list of 3 rates .* got 2 values"),
        (
            {"k_B": {"bins": [[5, 10], [11, 80]], "success_pct": [1, 2, 3]}},
            {},
            "need a list of 2 rates",
        ),
        ({"k_B": {"bins": [[5, 10], [8, 80]], "success_pct": [1, 2]}}, {}, "overlap"),
        ({"k_B": {"bins": [[11, 80], [5, 10]], "success_pct": [1, 2]}}, {}, "increasing order"),
        ({"k_B": {"bins": BINS_KB, "success_pct": ["a", 2, 3]}}, {}, r"success_pct\[0\]: need a number"),
        ({"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3], "rate": 1}}, {}, "unknown keys rate"),
        ({"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3]}}, {"success_pct": 101}, "success_pct: 101"),
        (
            {"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3], "trials": [10, 10, 10]}},
            {"success_pct": 9.0},
            "trial-weighted mean 2.00 % contradicts fingerprint.success_pct 9 %",
        ),
        (
            {"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3], "trials": [10, 10, 10],
                     "partial_pct": [20, 30, 40]}},
            {"success_pct": 2.0, "partial_pct": 10.0},
            "k_B.partial_pct: its trial-weighted mean 30.00 % contradicts fingerprint.partial_pct 10 %",
        ),
        (
            {"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3], "trials": [10, 10, 0]}},
            {"success_pct": 2.0},
            r"trials\[2\]: need an integer >= 1",
        ),
        ({}, {}, "fingerprint.parameters: need a non-empty mapping"),
        (
            {"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3]}},
            {"source": ""},
            "fingerprint.source: need text",
        ),
        ({"k_B": {"bins": BINS_KB, "success_pct": [1, 2, 3]}}, {"seed": 1}, "unknown keys seed"),
    ],
)
def test_a_malformed_reference_is_refused(
    params: dict[str, object],
    top: dict[str, object],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    store = _store(tmp_path / "camp")
    ref = _ref(tmp_path, params, **top)
    assert main(["fingerprint", str(store), "--reference", str(ref)]) == 2
    err = capsys.readouterr().err
    assert str(ref) in err
    assert re.search(message, err), err


def test_bad_stores_and_files_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = CampaignConfig.from_dict({"parameters": {"k_B": {"bins": BINS_KB}}})
    empty = tmp_path / "empty"
    empty.mkdir()
    CampaignStore(empty / "campaign.sqlite", cfg, "square").close()
    cases = [
        ([str(empty)], "campaign.sqlite: the store holds no finished trials"),
        ([str(tmp_path / "nowhere")], "nowhere: no such file"),
        ([str(tmp_path / "none.sqlite")], "none.sqlite: no such file"),
        ([str(empty), "--reference", str(tmp_path / "no.yaml")], "no.yaml: cannot read the reference"),
        ([str(empty), "--trend-threshold", "0"], "--trend-threshold: must be finite and > 0"),
    ]
    (tmp_path / "bad.yaml").write_text("fingerprint: [1, 2\n")
    cases.append(([str(empty), "--reference", str(tmp_path / "bad.yaml")], "bad.yaml: not YAML"))
    (tmp_path / "top.yaml").write_text("campaign: {}\n")
    cases.append(([str(empty), "--reference", str(tmp_path / "top.yaml")], "one top-level key fingerprint"))
    for args, message in cases:
        assert main(["fingerprint", *args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("eda-ros fingerprint: ") and message in err, err
    # a reference whose bins differ from the store's: the rates would measure different things
    store = _store(tmp_path / "camp")
    ref = _ref(tmp_path, {"k_B": {"bins": [[5, 10], [11, 100], [101, 200]], "success_pct": [1, 2, 3]}})
    assert main(["fingerprint", str(store), "--reference", str(ref)]) == 2
    assert "k_B: the bins differ (5-10 | 11-80 | 81-200 in" in capsys.readouterr().err
    ref = _ref(tmp_path, {"k_z": {"bins": BINS_KX, "success_pct": [1, 2, 3]}})
    assert main(["fingerprint", str(store), "--reference", str(ref)]) == 2
    assert "share no parameter" in capsys.readouterr().err


def test_success_per_pair_of_bins_by_hand_and_on_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from eda_ros.learn.fingerprint import pair_rates

    store = _store(tmp_path / "camp")
    pair = pair_rates(store, "k_x", "k_B")  # by _outcome: k_B high always, mid 1 of 4, low only with k_x low
    assert pair.trials == ((4, 4, 4), (4, 4, 4), (4, 4, 4))  # the trial that raised is left out
    assert pair.success_pct == ((100.0, 25.0, 100.0), (0.0, 25.0, 100.0), (0.0, 25.0, 100.0))
    assert main(["fingerprint", str(store), "--pair", "k_B", "k_x", "--json"]) == 0
    blob = json.loads(capsys.readouterr().out)["pair"][0]
    assert blob["rows"]["name"] == "k_B" and blob["success_pct"][0] == [100.0, 0.0, 0.0]
    assert main(["fingerprint", str(store), "--pair", "k_x", "k_B"]) == 0
    out = capsys.readouterr().out
    assert "success % (trials) by k_x bin (rows) and k_B bin (columns)" in out
    assert re.search(r"50-300\s+100\.0 \(4\)\s+25\.0 \(4\)\s+100\.0 \(4\)", out), out
    assert main(["fingerprint", str(store), "--pair", "k_x", "k_q"]) == 2
    assert "--pair: columns: 'k_q' is not a parameter of" in capsys.readouterr().err


def test_the_real_square_campaigns_lateral_corner() -> None:
    """The real robot's falling k_x and k_y bins come from one corner: both lateral springs soft."""
    from eda_ros.learn.fingerprint import pair_rates

    real = Path(__file__).resolve().parents[2] / "shared" / "data" / "real_square_campaign.tsv"
    pair = pair_rates(real, "k_x", "k_y")
    assert pair.trials[0][0] == 729
    assert [round(x, 1) for x in pair.success_pct[0]] == [21.1, 13.6, 4.9]


def test_the_packaged_square_reference_is_the_real_log_rounded() -> None:
    """Every rate of config/fingerprint_square_real.yaml, success and partial only, is the real log's to
    0.1 %; the calibrated simulator is compared on both."""
    real = Path(__file__).resolve().parents[2] / "shared" / "data" / "real_square_campaign.tsv"
    fp, ref = fingerprint(real), load_reference(config_file("fingerprint_square_real.yaml"))
    assert fp.trials == ref.trials and round(fp.partial_pct, 1) == ref.partial_pct
    for p in ref.parameters:
        assert tuple(round(r, 1) for r in fp[p.name].success_pct) == p.success_pct, p.name
        assert tuple(round(r, 1) for r in fp[p.name].partial_pct) == p.partial_pct, p.name
