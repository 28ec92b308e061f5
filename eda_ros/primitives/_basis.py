"""Submovement bases: smooth position profiles s(tau) from 0 to 1 over tau = t/T in [0, 1].

Each basis has a unimodal speed profile with finite support; ``sigma_hat`` is the speed normalised
to peak 1, the paper's sigma-hat. All functions take the normalised time tau (dimensionless) and
return derivatives with respect to tau; divide by T, T**2 for time derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


def min_jerk(tau: float) -> tuple[float, float, float]:
    """Minimum-jerk profile: (s, ds/dtau, d2s/dtau2) at tau, clamped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    return (
        t3 * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
    )


def _bump_speed(tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """C-infinity bump exp(1 - 1/(1 - u^2)), u = 2 tau - 1: peak 1 at tau = 0.5, zero outside (0, 1)."""
    u = 2.0 * tau - 1.0
    out = np.zeros_like(u)
    inside = np.abs(u) < 1.0
    out[inside] = np.exp(1.0 - 1.0 / (1.0 - u[inside] ** 2))
    return out


class _BumpTable:
    """Position of the bump basis by Hermite interpolation of its tabulated integral (error < 1e-12)."""

    def __init__(self, n: int = 4096) -> None:
        self.n = n
        tau = np.linspace(0.0, 1.0, n + 1)
        # Integrate the speed on a grid 8x finer with Simpson's rule, keep every 8th node.
        fine = np.linspace(0.0, 1.0, 8 * n + 1)
        f = _bump_speed(fine)
        h = fine[1] - fine[0]
        cum = np.zeros(8 * n + 1)
        cum[2::2] = np.cumsum(h / 3.0 * (f[0:-2:2] + 4.0 * f[1:-1:2] + f[2::2]))
        cum[1::2] = cum[0:-1:2] + h / 2.0 * (f[0:-1:2] + f[1::2])
        self.area = float(cum[-1])
        self.s = cum[::8] / self.area
        self.ds = _bump_speed(tau) / self.area

    def __call__(self, tau: float) -> tuple[float, float, float]:
        if tau <= 0.0:
            return 0.0, 0.0, 0.0
        if tau >= 1.0:
            return 1.0, 0.0, 0.0
        u = 2.0 * tau - 1.0
        one_m = 1.0 - u * u
        speed = math.exp(1.0 - 1.0 / one_m) / self.area
        # d/dtau exp(1 - 1/(1-u^2)) = exp(...) * (-2u/(1-u^2)^2) * 2
        accel = speed * (-4.0 * u / (one_m * one_m))
        x = tau * self.n
        i = min(int(x), self.n - 1)
        r = x - i
        h = 1.0 / self.n
        h00 = 2 * r**3 - 3 * r**2 + 1
        h10 = r**3 - 2 * r**2 + r
        h01 = -2 * r**3 + 3 * r**2
        h11 = r**3 - r**2
        pos = h00 * self.s[i] + h10 * h * self.ds[i] + h01 * self.s[i + 1] + h11 * h * self.ds[i + 1]
        return float(pos), speed, accel


@dataclass(frozen=True)
class Basis:
    """A submovement basis: its profile and the peak of ds/dtau (to normalise sigma-hat to 1)."""

    name: str
    profile: Callable[[float], tuple[float, float, float]]
    peak_speed: float

    def sigma_hat(self, tau: float) -> float:
        """Normalised speed profile: peak 1 at tau = 0.5, zero outside [0, 1]."""
        return self.profile(tau)[1] / self.peak_speed


_bump = _BumpTable()

BASES: dict[str, Basis] = {
    "min_jerk": Basis("min_jerk", min_jerk, 1.875),
    "bump": Basis("bump", _bump, 1.0 / _bump.area),
}


def get_basis(name: str) -> Basis:
    """The basis called ``name``; raises ValueError naming the known ones."""
    try:
        return BASES[name]
    except KeyError:
        raise ValueError(f"basis: must be one of {', '.join(BASES)}; got {name!r}") from None
