"""g_theta(Z): a neural-network binary classifier of trial success (scikit-learn MLP, log-loss = BCE).

Inputs are standardised by a scaler inside the saved Pipeline; the model file also carries the
parameter names and their bins. Class imbalance (real robots succeed in 1.5-10 % of trials) is handled
by random oversampling of the minority class of the *training* part only (MLPClassifier has no
class_weight). Oversampling shifts predicted probabilities toward 0.5, so the Brier score reported is
that of the rebalanced model, not a calibrated probability of success.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import joblib
import numpy as np
from sklearn.metrics import balanced_accuracy_score, brier_score_loss, f1_score, roc_auc_score
from sklearn.model_selection import StratifiedKFold
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from eda_ros.learn.data import Dataset

MODEL_FORMAT = "eda_ros.learn.model/1"
# Campaign and real-robot labels are noisy (random hole offset, unmodelled effects): 1e-4 fits the noise
# (held-out AUC 0.74 on two 1.6-1.8k-trial campaign stores, 1.0: 0.80-0.81, and 4x faster to train),
# while a noise-free sharp boundary wants a small penalty (1.0 blurs a synthetic box by 0.1 in xi_r).
ALPHA_GRID = (1e-4, 1e-2, 1.0)
REFIT_ALPHA = 1.0  # the refits of active learning (no time for a selection per batch)


@dataclass
class TrainOptions:
    hidden: tuple[int, ...] = (32, 32)
    max_iter: int = 2000
    # L2 penalty of the MLP (sklearn scales it by 1/n_samples); None: :func:`train` picks it from
    # ALPHA_GRID by cross-validated ROC AUC and :func:`fit` uses REFIT_ALPHA
    alpha: float | None = None
    folds: int = 5
    seed: int = 0
    oversample: bool = True


@dataclass
class SuccessModel:
    """The fitted pipeline with the parameter names (input order), their ranges/bins and metrics."""

    pipeline: Pipeline
    names: list[str]
    bins: dict[str, list[list[float]]]
    metrics: dict[str, Any] = field(default_factory=dict)
    trained_on: str = ""  # the training data's source (a path as given to eda-ros train)
    trained_digest: str = ""  # Dataset.digest() of the training data ("" in model files before it)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """P(success) per row of X (columns in ``names`` order)."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != len(self.names):
            raise ValueError(
                f"need rows of {len(self.names)} values ({', '.join(self.names)}), got {X.shape}"
            )
        return np.asarray(self.pipeline.predict_proba(X)[:, 1])

    def check_names(self, names: list[str], what: str) -> None:
        """ValueError if ``names`` (of data) are not the model's parameters."""
        if sorted(names) != sorted(self.names):
            missing = [n for n in self.names if n not in names]
            extra = [n for n in names if n not in self.names]
            raise ValueError(
                f"{what}: parameters do not match the model's ({', '.join(self.names)}); "
                f"missing: {', '.join(missing) or '-'}; not in the model: {', '.join(extra) or '-'}"
            )

    def columns(self, names: list[str], X: np.ndarray) -> np.ndarray:
        """X reordered from ``names`` order to the model's order."""
        return X[:, [names.index(n) for n in self.names]]

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        joblib.dump(
            {
                "format": MODEL_FORMAT,
                "pipeline": self.pipeline,
                "names": self.names,
                "bins": self.bins,
                "metrics": self.metrics,
                "trained_on": self.trained_on,
                "trained_digest": self.trained_digest,
            },
            path,
        )

    @classmethod
    def load(cls, path: Path) -> SuccessModel:
        try:
            blob = joblib.load(path)
        except FileNotFoundError:
            raise ValueError(f"{path}: no such model file") from None
        except Exception as exc:  # noqa: BLE001 - anything unpicklable is "not a model"
            raise ValueError(f"{path}: not a model file ({type(exc).__name__}: {exc})") from None
        if not isinstance(blob, dict) or blob.get("format") != MODEL_FORMAT:
            raise ValueError(f"{path}: not an eda-ros model file (format {MODEL_FORMAT})")
        return cls(
            blob["pipeline"],
            list(blob["names"]),
            blob["bins"],
            blob["metrics"],
            blob["trained_on"],
            blob.get("trained_digest", ""),
        )

    def trained_on_data(self, data: Dataset) -> str | None:
        """How ``data`` relates to the training data: "same" (the same rows and labels), "changed" (the
        file trained on, which holds other rows since), "file" (the file trained on, by a model file that
        recorded no digest), None (other data as far as the model file tells)."""
        if self.trained_digest and self.trained_digest == data.digest():
            return "same"
        if self.trained_on and data.source:
            try:
                same_file = Path(self.trained_on).resolve() == Path(data.source).resolve()
            except OSError:
                return None
            if same_file:
                return "changed" if self.trained_digest else "file"
        return None


def oversample(X: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Minority class repeated (random with replacement) up to the majority's count."""
    counts = np.bincount(y, minlength=2)
    if counts.min() == 0 or counts[0] == counts[1]:
        return X, y
    minority = int(np.argmin(counts))
    idx = np.flatnonzero(y == minority)
    extra = rng.choice(idx, size=int(counts.max() - counts.min()), replace=True)
    keep = np.concatenate([np.arange(len(y)), extra])
    rng.shuffle(keep)
    return X[keep], y[keep]


def _pipeline(opts: TrainOptions) -> Pipeline:
    return Pipeline(
        [
            ("scale", StandardScaler()),
            (
                "mlp",
                MLPClassifier(
                    hidden_layer_sizes=opts.hidden,
                    alpha=REFIT_ALPHA if opts.alpha is None else opts.alpha,
                    max_iter=opts.max_iter,
                    early_stopping=False,
                    random_state=opts.seed,
                ),
            ),
        ]
    )


def _fit(X: np.ndarray, y: np.ndarray, opts: TrainOptions) -> Pipeline:
    rng = np.random.default_rng(opts.seed)
    if opts.oversample:
        X, y = oversample(X, y, rng)
    pipe = _pipeline(opts)
    pipe.fit(X, y)
    return pipe


def scores(y: np.ndarray, p: np.ndarray, threshold: float = 0.5) -> dict[str, float]:
    """ROC AUC (nan with one class only), balanced accuracy, F1 and Brier score of P(success) ``p``."""
    pred = (p >= threshold).astype(int)
    both = len(np.unique(y)) == 2
    return {
        "roc_auc": float(roc_auc_score(y, p)) if both else float("nan"),
        "balanced_accuracy": float(balanced_accuracy_score(y, pred)) if both else float("nan"),
        "f1": float(f1_score(y, pred, zero_division=0.0)),
        "brier": float(brier_score_loss(y, p, labels=[0, 1])),
        "n": int(len(y)),
        "positives": int(y.sum()),
    }


def out_of_fold(X: np.ndarray, y: np.ndarray, opts: TrainOptions) -> tuple[int, np.ndarray | None]:
    """(k, P(success) of each trial from the model of the k - 1 folds without it), stratified k-fold
    with k reduced to the minority count; (0, None) below 2."""
    k = min(opts.folds, int(np.bincount(y, minlength=2).min()))
    if k < 2:
        return 0, None
    p = np.zeros(len(y))
    for train, test in StratifiedKFold(k, shuffle=True, random_state=opts.seed).split(X, y):
        p[test] = _fit(X[train], y[train], opts).predict_proba(X[test])[:, 1]
    return k, p


def cross_validate(X: np.ndarray, y: np.ndarray, opts: TrainOptions) -> dict[str, Any]:
    """Stratified k-fold out-of-fold scores (k reduced to the minority count; none below 2)."""
    k, p = out_of_fold(X, y, opts)
    if p is None:
        return {"folds": 0, "note": "fewer than 2 trials of a class: no cross-validation"}
    return {"folds": k, **scores(y, p)}


def _labels(data: Dataset) -> np.ndarray:
    """The success labels; ValueError if there are none or only one class."""
    if data.y is None:
        raise ValueError(f"{data.source}: no success labels to train on")
    if len(np.unique(data.y)) < 2:
        raise ValueError(f"{data.source}: every trial has the same outcome; nothing to learn")
    return data.y


def fit(data: Dataset, opts: TrainOptions, bins: dict[str, list[list[float]]] | None = None) -> SuccessModel:
    """The model fitted on all of ``data``, no cross-validation (active learning refits with this)."""
    pipe = _fit(data.X, _labels(data), opts)
    if bins is None:
        bins = {n: [[float(data.X[:, i].min()), float(data.X[:, i].max())]] for i, n in enumerate(data.names)}
    return SuccessModel(pipe, list(data.names), bins, {}, data.source, data.digest())


def train(
    data: Dataset, opts: TrainOptions, bins: dict[str, list[list[float]]] | None = None
) -> SuccessModel:
    """Cross-validated metrics, then the model fitted on all the data.

    With ``opts.alpha`` None the penalty is the one of ALPHA_GRID with the best out-of-fold ROC AUC (on
    the same folds: the reported metrics are those of the winner, slightly optimistic for it);
    ``metrics["alpha"]`` is the penalty used, ``metrics["alpha_cv_auc"]`` what each candidate scored.
    """
    y = _labels(data)
    if opts.alpha is not None:
        metrics = {**cross_validate(data.X, y, opts), "alpha": opts.alpha}
    else:
        tried = {a: cross_validate(data.X, y, replace(opts, alpha=a)) for a in ALPHA_GRID}
        auc = {a: m.get("roc_auc", float("nan")) for a, m in tried.items()}
        valid = [a for a in ALPHA_GRID if not math.isnan(auc[a])]
        best = max(valid, key=lambda a: auc[a]) if valid else REFIT_ALPHA
        opts = replace(opts, alpha=best)
        metrics = {**tried[best], "alpha": best, "alpha_cv_auc": {f"{a:g}": auc[a] for a in ALPHA_GRID}}
    model = fit(data, opts, bins)
    model.metrics = metrics
    return model
