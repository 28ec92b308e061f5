"""Joint velocity derived from joint positions, for robots whose joint states carry none (kuka_drivers).

A first-order low-pass of the backward finite difference, on the states' own stamps:

    v_raw[k] = (q[k] - q[k-1]) / (t[k] - t[k-1])
    v[k] = v[k-1] + alpha (v_raw[k] - v[k-1]),   alpha = 1 - exp(-2 pi f_c dt)

``f_c`` is the cut-off [Hz] (the profile's ``state.velocity_cutoff_hz``); the filter lags by about
1 / (2 pi f_c) (1.6 ms at 100 Hz), which the damping of the impedance tolerates at 1 kHz. A state with the
same stamp as the last (a re-publication) leaves the estimate as it is.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .validation import positive


class FilteredDifference:
    """Velocity [rad/s] of n joints from positions [rad] at stamps [s]."""

    def __init__(self, n: int, cutoff_hz: float) -> None:
        self.cutoff_hz = positive("velocity_cutoff_hz", cutoff_hz)
        self._q = np.zeros(n)
        self._v = np.zeros(n)
        self._t: float | None = None

    def reset(self) -> None:
        """Forget the history: the next position gives velocity 0."""
        self._t = None
        self._v[:] = 0.0

    def update(self, q: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """The filtered velocity after position ``q`` at stamp ``t`` (a copy). A stamp that does not
        advance keeps the estimate; the first sample after :meth:`reset` gives zeros."""
        if self._t is not None and t > self._t:
            dt = t - self._t
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            self._v += alpha * ((q - self._q) / dt - self._v)
        if self._t is None or t > self._t:
            self._q[:] = q
            self._t = t
        return self._v.copy()
