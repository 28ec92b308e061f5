"""Recommendations a programmer applies: the K best Z with P(success) and its uncertainty, the
impedance families among the feasible Z, and each recommendation as files.

The robot model (:class:`RobotModel`) is :mod:`eda_ros.learn.transfer` fitted to a campaign's outcomes
(a replayed or real robot campaign, or a simulated one), with the simulator's prior when one is given.
A model file of ``eda-ros train`` recommends too, without an uncertainty.

Families (the authors' follow-up, Divide et Impera): K-means over the feasible Z in the unit cube of
:func:`eda_ros.learn.transfer.unit`, the number of families chosen by the silhouette score, each
family's centre the mean of its Z, and a PCA of the same points for the picture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from eda_ros.learn.prior import Prior
from eda_ros.learn.space import CampaignConfig
from eda_ros.learn.transfer import TransferModel, fit, prior_logit, unit

MAX_FAMILIES = 6
KMEANS_STARTS = 4  # K-means runs from seeded starts per number of families; the best is kept
FAMILY_SAMPLE = 2000  # feasible Z used for the silhouette score at most (it is quadratic in them)


@dataclass(frozen=True)
class RobotModel:
    """P(success | Z) on the robot fitted to ``n_trials`` of its outcomes (``n_success`` succeeded)."""

    cfg: CampaignConfig
    model: TransferModel
    prior: Prior | None
    n_trials: int
    n_success: int

    @property
    def names(self) -> list[str]:
        return self.cfg.names

    @property
    def bins(self) -> dict[str, list[list[float]]]:
        return {p.name: [list(b) for b in p.bins] for p in self.cfg.parameters}

    def _inputs(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        X = np.asarray(X, dtype=np.float64)
        s = None if self.prior is None else prior_logit(self.prior.predict(self.names, X))
        return unit(self.cfg, X), s

    def predict(self, X: np.ndarray) -> np.ndarray:
        """P(success) at each row of X (columns in ``names`` order)."""
        return self.predict_sd(X)[0]

    def predict_sd(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """P(success) and its standard deviation at each row of X."""
        U, s = self._inputs(X)
        return self.model.predict(U, s)


def fit_robot_model(cfg: CampaignConfig, X: np.ndarray, y: np.ndarray, prior: Prior | None) -> RobotModel:
    """The robot model of the trials (Z rows ``X`` in ``cfg.names`` order, outcomes ``y``). ValueError
    when no trial succeeded: then nothing can be recommended but a guess."""
    y = np.asarray(y, dtype=np.int64)
    if len(y) == 0:
        raise ValueError("no finished trials to recommend from")
    if not y.any():
        raise ValueError(
            f"none of the {len(y)} trials succeeded: no Z can be recommended from them (run more trials, "
            "or widen the campaign's parameter space)"
        )
    X = np.asarray(X, dtype=np.float64)
    s = None if prior is None else prior_logit(prior.predict(cfg.names, X))
    return RobotModel(cfg, fit(unit(cfg, X), y.astype(np.float64), s), prior, len(y), int(y.sum()))


@dataclass(frozen=True)
class Recommendation:
    """One Z by name, its P(success) and the standard deviation of that P (None: not known)."""

    z: dict[str, float]
    p: float
    sd: float | None

    def to_dict(self) -> dict[str, Any]:
        return {**self.z, "p": self.p, "p_sd": self.sd}


def best(
    names: list[str], X: np.ndarray, p: np.ndarray, sd: np.ndarray | None, k: int
) -> list[Recommendation]:
    """The ``k`` rows of X with the highest P(success), best first (ties: the smaller uncertainty)."""
    p = np.asarray(p, dtype=np.float64)
    tie = np.zeros(len(p)) if sd is None else np.asarray(sd)
    order = np.lexsort((tie, -p))[:k]
    return [
        Recommendation(
            {n: float(v) for n, v in zip(names, X[i], strict=True)},
            float(p[i]),
            None if sd is None else float(sd[i]),
        )
        for i in order
    ]


@dataclass(frozen=True)
class Families:
    """K-means families of the feasible Z: centres (by name), sizes, each point's family and its PCA
    coordinates (for the picture), and the share of variance the two components explain."""

    centres: list[dict[str, float]]
    sizes: list[int]
    labels: np.ndarray
    pca: np.ndarray
    explained: tuple[float, float]
    silhouette: float

    def to_dict(self) -> list[dict[str, Any]]:
        return [
            {"centre": c, "size": n, "share": n / max(len(self.labels), 1)}
            for c, n in zip(self.centres, self.sizes, strict=True)
        ]


def families(cfg: CampaignConfig, X: np.ndarray, seed: int = 0) -> Families | None:
    """Families of the feasible Z rows ``X`` (None with fewer than 3 points); the number of families
    (2 .. MAX_FAMILIES) is the one with the best silhouette score in the unit cube."""
    from sklearn.cluster import KMeans
    from sklearn.decomposition import PCA
    from sklearn.metrics import silhouette_score

    X = np.asarray(X, dtype=np.float64)
    if len(X) < 3:
        return None
    U = unit(cfg, X)
    rng = np.random.default_rng(seed)
    sample = rng.choice(len(U), size=min(len(U), FAMILY_SAMPLE), replace=False)
    best_fit: tuple[float, Any] | None = None
    for k in range(2, min(MAX_FAMILIES, len(U) - 1) + 1):
        km = KMeans(k, n_init=KMEANS_STARTS, random_state=seed).fit(U)
        labels = km.labels_[sample]
        if len(np.unique(labels)) < 2:
            continue
        score = float(silhouette_score(U[sample], labels))
        if best_fit is None or score > best_fit[0]:
            best_fit = (score, km)
    if best_fit is None:
        return None
    score, km = best_fit
    sizes = np.bincount(km.labels_, minlength=len(km.cluster_centers_))
    centres_z = np.array([X[km.labels_ == i].mean(axis=0) for i in range(len(sizes))])
    order = np.argsort(-sizes, kind="stable")  # the largest family first
    relabel = np.empty_like(order)
    relabel[order] = np.arange(len(order))
    pca = PCA(2, random_state=seed).fit(U)
    ratio = pca.explained_variance_ratio_
    return Families(
        [{n: float(v) for n, v in zip(cfg.names, centres_z[i], strict=True)} for i in order],
        [int(sizes[i]) for i in order],
        relabel[km.labels_],
        pca.transform(U),
        (float(ratio[0]), float(ratio[1]) if len(ratio) > 1 else 0.0),
        score,
    )


def sequence_parameters(z: dict[str, float], base: dict[str, Any]) -> dict[str, Any]:
    """The sequences' ``align_stiffness`` / ``align_damping`` for Z over ``base`` (the sequence's
    values of the entries Z does not set)."""
    from eda_ros.learn.space import overrides_for

    out = overrides_for(z, base)
    return {k: out[k] for k in ("align_stiffness", "align_damping") if k in out}


def impedance_message(params: dict[str, Any], frame: str = "tool") -> dict[str, Any]:
    """A CartesianImpedance message (eda_ros_msgs) as a mapping for ``ros2 topic pub``: the stiffness
    X, Y, Z [N/m], A, B, C [Nm/rad] and damping ratios of ``params``, in ``frame``."""
    stiffness = [float(v) for v in params["align_stiffness"]]
    damping = [float(v) for v in params["align_damping"]]
    if len(stiffness) != 6 or len(damping) != 6 or not all(map(math.isfinite, stiffness + damping)):
        raise ValueError(f"impedance: need 6 finite stiffness and damping values, got {params}")
    return {"header": {"frame_id": frame}, "stiffness": stiffness, "damping_ratio": damping}
