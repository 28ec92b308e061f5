"""``eda-ros region --trials``: the feasible region as 2-D slices with the trials as points, on a small store
made here (success iff k_A <= 20 Nm/rad and 0.4 <= damp_r <= 0.8, whatever k_x)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eda_ros.cli import main
from eda_ros.learn.data import load_dataset
from eda_ros.learn.model import SuccessModel
from eda_ros.learn.region import find_region
from eda_ros.learn.region_plot import axis_label, slice_grid, trial_points
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import CampaignStore

SUCCESS_RGB = (0, 160, 0)  # marker face colours of region_plot
FAILURE_RGB = (255, 64, 255)


def _feasible(z: dict[str, float]) -> bool:
    return z["k_A"] <= 20.0 and 0.4 <= z["damp_r"] <= 0.8


@pytest.fixture(scope="module")
def store_and_model(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("region")
    cfg = CampaignConfig.from_dict({"campaign": {"parameters": {
        "k_x": {"bins": [[100, 1000], [1001, 3000]]},
        "k_A": {"bins": [[5, 10], [11, 80], [81, 200]]},
        "damp_r": {"bins": [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]},
    }}})
    out = tmp / "camp"
    out.mkdir()
    store = CampaignStore(out / "campaign.sqlite", cfg, "square")
    for cell in range(cfg.n_cells):
        for sample in range(8):
            z, _ = cfg.sample(cell, sample)
            ok = int(_feasible(z))
            part = int(not ok and z["k_A"] <= 40.0)
            result = {"success": ok, "partial_success": ok or part, "reason": "", "error": 0}
            store.add(cell, sample, z, result)
    store.close()
    model = tmp / "m.joblib"
    assert main(["train", str(out), "--out", str(model), "--folds", "2", "--hidden", "16"]) == 0
    return out, model


def _colour_pixels(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 6) -> int:
    px = (img[..., :3] * 255.0).round().astype(int)
    return int(np.count_nonzero(np.all(np.abs(px - np.array(rgb)) <= tol, axis=-1)))


def test_region_figures_show_the_slices_and_the_trials(store_and_model: tuple[Path, Path],
                                                        tmp_path: Path) -> None:
    import matplotlib.image

    store, model_path = store_and_model
    out = tmp_path / "fig"
    assert main(["region", str(model_path), "--out", str(out), "--trials", str(store)]) == 0
    names = ["k_x", "k_A", "damp_r"]
    files = {"region.json", "region.png", *(f"slice_{a}_{b}.png" for a, b in
                                           [("k_x", "k_A"), ("k_x", "damp_r"), ("k_A", "damp_r")])}
    assert {p.name for p in out.iterdir()} == files
    overview = matplotlib.image.imread(out / "region.png")
    one = matplotlib.image.imread(out / "slice_k_A_damp_r.png")
    for img in (overview, one):  # successes and failures are drawn as points
        assert _colour_pixels(img, SUCCESS_RGB) > 20 and _colour_pixels(img, FAILURE_RGB) > 20
    # the overview is one figure with a panel per pair: wider than one slice
    assert overview.shape[1] > 1.5 * one.shape[1]
    # without trials: no points
    assert main(["region", str(model_path), "--out", str(tmp_path / "bare"), "--pairs", "k_A,damp_r"]) == 0
    bare = matplotlib.image.imread(tmp_path / "bare" / "slice_k_A_damp_r.png")
    assert _colour_pixels(bare, SUCCESS_RGB) == 0
    assert names == SuccessModel.load(model_path).names


def test_slices_are_the_model_and_the_points_are_the_store(store_and_model: tuple[Path, Path]) -> None:
    store, model_path = store_and_model
    model = SuccessModel.load(model_path)
    region = find_region(model, 0.5, 41)
    A, B, P = slice_grid(model, region, "k_A", "damp_r", resolution=41)
    inside = (A <= 15.0) & (B >= 0.5) & (B <= 0.7)
    outside = (A >= 60.0) | (B <= 0.25)
    assert P[inside].mean() > 0.8 and P[outside].mean() < 0.2
    data = load_dataset(store)
    Z, ok, part = trial_points(model, data)
    assert len(Z) == 2 * 3 * 3 * 8  # every cell's samples (k_x: 2 bins, k_A, damp_r: 3)
    for z, s in zip(Z, ok, strict=True):
        assert s == int(_feasible(dict(zip(model.names, z, strict=True))))
    assert part[ok == 1].all()
    assert axis_label("k_A") == "k_A [Nm/rad]" and axis_label("k_x") == "k_x [N/m]"
    assert axis_label("damp_r") == "damp_r [-]"


def test_region_trials_are_checked(store_and_model: tuple[Path, Path], tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    store, model_path = store_and_model
    assert main(["region", str(model_path), "--trials", str(store)]) == 2
    assert "--trials: draws on the slice maps, give --out too" in capsys.readouterr().err
    tsv = tmp_path / "other.tsv"
    tsv.write_text("k_x k_B damp_r success\n500 10 0.5 true\n")
    assert main(["region", str(model_path), "--out", str(tmp_path / "o"), "--trials", str(tsv)]) == 2
    assert "parameters do not match" in capsys.readouterr().err
