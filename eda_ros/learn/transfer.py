"""P(success | Z) on a robot from few trials, with a simulator's P(success | Z) as the prior.

Two Bayesian logistic models of the robot's outcomes over the features phi(u) = [1, u, u^2, the
products (u_i - 1/2)(u_j - 1/2)], with u = Z in the campaign's unit cube (:func:`unit`: stiffnesses on a
log scale, damping ratios linear):

- ``real``:  logit P = w . phi(u)
- ``prior``: logit P = a * s(Z) + w . phi(u), where s(Z) is the simulator's logit (clipped to
  +-``LOGIT_CLIP``); a ~ N(1, ``A_SD``^2), so the simulator is trusted as it is until the robot's trials
  say otherwise, and w corrects it.

Each is fitted by its maximum a posteriori (Newton's method) with a Laplace approximation of the
posterior, which gives the uncertainty of every prediction and each model's evidence (marginal
likelihood). Predictions average the two models by their posterior probability (Bayesian model
averaging, equal prior odds): a prior that the robot's trials contradict loses its weight after a few
trials, and the real-only model takes over, so a wrong simulator costs little. A prior whose fitted
weight a is not positive (the robot ranks the Z the other way round) is left out. Without a prior only
the ``real`` model is used.

The next trial is the untried Z whose P(success) is the most uncertain (the largest standard deviation
of P under the posterior): it lies where the model's boundary is least known, which is what moves the
ranking of the rest. One trial at a time, as a robot runs them.

The constants were chosen on the authors' real square campaign (``bench/real_budget.py``,
docs/benchmarks.md): log-scaled stiffnesses (the campaign's bins are about geometric: 5-10, 11-80,
81-200 Nm/rad) and the pairwise products raised the real-only model's held-out ROC AUC, and ``W_SD`` 2
was the best of 1.5, 2, 3 and 5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eda_ros.learn.active import to_unit
from eda_ros.learn.space import KNOWN_PARAMETERS, CampaignConfig

STIFFNESS_UNITS = ("N/m", "Nm/rad")

LOGIT_CLIP = 6.0  # |s(Z)| at most this: a simulator's 0 or 1 is not certainty on the robot
A_SD = 1.0  # prior standard deviation of the simulator's weight a (mean 1)
W_SD = 2.0  # prior standard deviation of each weight of phi(u) (logit per unit of u, u^2 or a product)
BIAS_MEAN = -2.2  # prior mean of the constant: logit(0.1), robots succeed in 1.5-10 % of trials
BIAS_SD = 3.0
NEWTON_STEPS = 50
P_FLOOR = 1e-6  # probabilities clipped to [P_FLOOR, 1 - P_FLOOR] before a logit


def logit(p: np.ndarray) -> np.ndarray:
    """log(p / (1 - p)) of probabilities clipped to [P_FLOOR, 1 - P_FLOOR]."""
    q = np.clip(np.asarray(p, dtype=np.float64), P_FLOOR, 1.0 - P_FLOOR)
    return np.asarray(np.log(q) - np.log1p(-q))


def sigmoid(x: np.ndarray) -> np.ndarray:
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64))))


def unit(cfg: CampaignConfig, X: np.ndarray) -> np.ndarray:
    """Rows of Z (``cfg.names`` order) in the campaign's unit cube: a stiffness [N/m or Nm/rad] with a
    positive low end by log(k / low) / log(high / low), any other parameter linearly."""
    X = np.asarray(X, dtype=np.float64)
    lo, hi = cfg.bounds()
    U = to_unit(X, lo, hi)
    for i, name in enumerate(cfg.names):
        if KNOWN_PARAMETERS[name][2] in STIFFNESS_UNITS and lo[i] > 0.0 and hi[i] > lo[i]:
            U[:, i] = np.log(np.maximum(X[:, i], lo[i]) / lo[i]) / math.log(hi[i] / lo[i])
    return U


def features(U: np.ndarray) -> np.ndarray:
    """phi(u) = [1, u, u^2, (u_i - 1/2)(u_j - 1/2) for i < j] per row of U (Z in the unit cube)."""
    U = np.asarray(U, dtype=np.float64)
    i, j = np.triu_indices(U.shape[1], 1)
    c = U - 0.5
    return np.column_stack([np.ones(len(U)), U, U * U, c[:, i] * c[:, j]])


def prior_logit(p_sim: np.ndarray) -> np.ndarray:
    """s(Z): the simulator's P(success) as a logit, clipped to +-LOGIT_CLIP."""
    return np.clip(logit(p_sim), -LOGIT_CLIP, LOGIT_CLIP)


@dataclass(frozen=True)
class Posterior:
    """One model's Laplace posterior: weights (MAP) and covariance over [a, w] (``with_prior``) or [w]."""

    with_prior: bool
    mean: np.ndarray
    cov: np.ndarray
    log_evidence: float

    def design(self, U: np.ndarray, s: np.ndarray | None) -> np.ndarray:
        F = features(U)
        if not self.with_prior:
            return F
        assert s is not None
        return np.column_stack([s, F])

    def logit_moments(self, U: np.ndarray, s: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Mean and variance of the logit at each row of U."""
        D = self.design(U, s)
        return D @ self.mean, np.sum((D @ self.cov) * D, axis=1)


def _prior_moments(d_phi: int, with_prior: bool) -> tuple[np.ndarray, np.ndarray]:
    mean = np.zeros(d_phi)
    mean[0] = BIAS_MEAN
    sd = np.full(d_phi, W_SD)
    sd[0] = BIAS_SD
    if with_prior:
        mean = np.concatenate([[1.0], mean])
        sd = np.concatenate([[A_SD], sd])
    return mean, sd**2


def fit_posterior(U: np.ndarray, y: np.ndarray, s: np.ndarray | None) -> Posterior:
    """The Laplace posterior of the model with the prior's logit ``s`` (per row of U), or of the
    real-only model when ``s`` is None, on outcomes ``y`` (0/1)."""
    y = np.asarray(y, dtype=np.float64)
    with_prior = s is not None
    F = features(U)
    D = F if s is None else np.column_stack([s, F])
    m0, var0 = _prior_moments(F.shape[1], with_prior)
    prec0 = 1.0 / var0

    def objective(t: np.ndarray) -> float:  # negative log posterior, up to a constant
        eta = D @ t
        return float(np.sum(np.logaddexp(0.0, eta) - y * eta) + 0.5 * np.sum(prec0 * (t - m0) ** 2))

    theta = m0.copy()
    value = objective(theta)
    for _ in range(NEWTON_STEPS):  # Newton's method with step halving: the objective is convex
        mu = sigmoid(D @ theta)
        grad = D.T @ (mu - y) + prec0 * (theta - m0)
        H = (D * (mu * (1.0 - mu))[:, None]).T @ D + np.diag(prec0)
        step = np.linalg.solve(H, grad)
        for _ in range(30):
            trial = theta - step
            trial_value = objective(trial)
            if trial_value <= value:
                break
            step = 0.5 * step
        theta, value = trial, trial_value
        if float(np.max(np.abs(step))) < 1e-9:
            break
    eta = D @ theta
    mu = sigmoid(eta)
    H = (D * (mu * (1.0 - mu))[:, None]).T @ D + np.diag(prec0)
    # log p(y | theta) + log N(theta; m0, var0) + d/2 log 2pi - 1/2 log|H|  (Laplace evidence)
    loglik = float(np.sum(y * eta - np.logaddexp(0.0, eta)))
    logprior = float(-0.5 * np.sum(prec0 * (theta - m0) ** 2) - 0.5 * np.sum(np.log(2 * math.pi * var0)))
    _, logdet = np.linalg.slogdet(H)
    evidence = loglik + logprior + 0.5 * len(theta) * math.log(2 * math.pi) - 0.5 * float(logdet)
    return Posterior(with_prior, theta, np.linalg.inv(H), evidence)


@dataclass(frozen=True)
class TransferModel:
    """The fitted models and their posterior weights; predicts P(success) with its uncertainty."""

    models: tuple[Posterior, ...]
    weights: np.ndarray  # posterior probability of each model

    @property
    def prior_weight(self) -> float:
        """Posterior probability of the model that uses the simulator (0 without a prior)."""
        return float(sum(w for m, w in zip(self.models, self.weights, strict=True) if m.with_prior))

    def predict(self, U: np.ndarray, s: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """P(success) and its standard deviation at each row of U (``s``: the prior's logit there).
        Each model's probability is its logit's Gaussian pushed through the sigmoid (probit
        approximation); the mixture's mean and spread combine the models by their weights."""
        means, second = np.zeros(len(U)), np.zeros(len(U))
        for m, w in zip(self.models, self.weights, strict=True):
            mu, var = m.logit_moments(U, s)
            p = sigmoid(mu / np.sqrt(1.0 + math.pi * var / 8.0))
            # spread of P from the spread of the logit (delta method), added to the mixture's
            sd = p * (1.0 - p) * np.sqrt(var)
            means += w * p
            second += w * (sd**2 + p**2)
        return means, np.sqrt(np.maximum(second - means**2, 0.0))


def fit(U: np.ndarray, y: np.ndarray, s: np.ndarray | None) -> TransferModel:
    """The real-only model and, with the prior's logit ``s`` at the labelled rows, the prior model,
    weighted by their evidence; the prior model only while its weight a of the simulator is positive."""
    models = [fit_posterior(U, y, None)]
    if s is not None:
        with_prior = fit_posterior(U, y, s)
        if with_prior.mean[0] > 0.0:  # a simulator whose ranking the robot turns around is not used
            models.append(with_prior)
    ev = np.array([m.log_evidence for m in models])
    w = np.exp(ev - ev.max())
    return TransferModel(tuple(models), w / w.sum())


def choose(model: TransferModel, U: np.ndarray, s: np.ndarray | None) -> int:
    """Index of the next trial among the candidate rows U (untried): the largest uncertainty of P."""
    return int(np.argmax(model.predict(U, s)[1]))
