"""The simulator's P(success | Z) as the prior of a campaign on a robot (``--prior``).

A prior is a simulated campaign's store (the classifier g(Z) is trained on it as ``eda-ros train`` does)
or a model file of ``eda-ros train``. It must be of the campaign's parameter space: the same parameters
and the same bins, so that its P(success | Z) speaks of the same Z.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eda_ros.learn.data import load_dataset
from eda_ros.learn.model import SuccessModel, TrainOptions, train
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.store import is_store, read_store_config


@dataclass(frozen=True)
class Prior:
    """The prior's model and where it came from (the path as given, and the training data's digest)."""

    model: SuccessModel
    source: str

    @property
    def digest(self) -> str:
        return self.model.trained_digest

    def predict(self, names: list[str], X: np.ndarray) -> np.ndarray:
        """P(success) of the prior at each row of X (columns in ``names`` order)."""
        return self.model.predict(self.model.columns(names, np.asarray(X, dtype=np.float64)))


def _check_space(
    what: str, names: list[str], bins: dict[str, list[list[float]]], cfg: CampaignConfig
) -> None:
    """ValueError unless ``names`` and ``bins`` are the campaign's parameters and bins."""
    if sorted(names) != sorted(cfg.names):
        raise ValueError(
            f"--prior: {what}: from another parameter space: its parameters {', '.join(names)}, "
            f"the campaign's {', '.join(cfg.names)}"
        )
    for p in cfg.parameters:
        theirs = [[float(v) for v in b] for b in bins.get(p.name, [])]
        ours = [[float(lo), float(hi)] for lo, hi in p.bins]
        if theirs != ours:
            raise ValueError(
                f"--prior: {what}: from another parameter space: {p.name} bins {theirs}, "
                f"the campaign's {ours}"
            )


def load_prior(path: Path, cfg: CampaignConfig, seed: int = 0) -> Prior:
    """The prior at ``path`` (a store, its directory, or a model file) for campaign ``cfg``."""
    file = path / "campaign.sqlite" if path.is_dir() else path
    if not file.exists():
        raise ValueError(f"--prior: {path}: no such store or model file")
    if is_store(file):
        stored = read_store_config(file)
        bins = {n: spec["bins"] for n, spec in stored["parameters"].items()}
        data = load_dataset(file)
        _check_space(str(path), data.names, bins, cfg)
        if data.y is None or len(np.unique(data.y)) < 2:
            raise ValueError(f"--prior: {path}: every trial has the same outcome; it ranks no Z")
        return Prior(train(data, TrainOptions(seed=seed), bins), str(path))
    model = SuccessModel.load(file)
    _check_space(str(path), model.names, model.bins, cfg)
    return Prior(model, str(path))


@dataclass(frozen=True)
class SimToReal:
    """How a simulator's ranking fares on a real campaign: ROC AUC of its P(success) over the real
    trials and the real success rate of the ``top`` trials it ranks highest."""

    log: str
    trials: int
    real_success: float  # share of the log's trials that succeeded
    roc_auc: float
    top: int
    top_success: float

    def to_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


def sim_to_real(prior: Prior, log_path: Path, top: int = 100) -> SimToReal:
    """The prior's ranking of the real trials of ``log_path`` (a labelled TSV or store)."""
    from sklearn.metrics import roc_auc_score

    data = load_dataset(log_path)
    if data.y is None:
        raise ValueError(f"--real-log: {log_path}: no success column")
    prior.model.check_names(data.names, f"--real-log {log_path}")
    if not 1 <= top <= len(data):
        raise ValueError(f"--top: must be within 1 .. {len(data)} (the log's trials), got {top}")
    p = prior.predict(data.names, data.X)
    both = len(np.unique(data.y)) == 2
    order = np.argsort(-p, kind="stable")[:top]
    return SimToReal(
        str(log_path), len(data), float(data.y.mean()),
        float(roc_auc_score(data.y, p)) if both else float("nan"), top, float(data.y[order].mean()),
    )
