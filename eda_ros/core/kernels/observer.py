"""Observer kernels: momentum observer of the external joint torque and its filtered TCP wrench."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .codes import ESTIMATE_OK, PSEUDO_INVERSE_SINGULAR, TORQUE_NOT_FINITE
from .linalg import cholesky, finite


@njit(cache=True, inline="always")
def damped_wrench(J: np.ndarray, tau_ext: np.ndarray, damping2: float, F: np.ndarray) -> bool:
    """F = (J J^T + damping2 I)^-1 J tau_ext (6,) into ``F`` (damped pseudo-inverse of J^T); False if the
    matrix is not positive definite (``damping2`` = 0 at a singularity)."""
    n = J.shape[1]
    S = np.empty((6, 6))
    b = np.empty(6)
    for i in range(6):
        s = 0.0
        for k in range(n):
            s += J[i, k] * tau_ext[k]
        b[i] = s
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            S[i, j] = s
        S[i, i] += damping2
    L = np.zeros((6, 6))
    if not cholesky(S, L):
        return False
    y = np.empty(6)
    for i in range(6):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * F[k]
        F[i] = s / L[i, i]
    return True


class ObserverParams(NamedTuple):
    """The observer's constants of one step, in the order the kernels unpack them."""

    dt: float  # [s] since the last step
    gain: float  # K_O [1/s]
    damping2: float  # lambda^2 of the damped pseudo-inverse
    alpha: float  # low-pass coefficient (1 = none)


class ObserverMemory(NamedTuple):
    """What the observer carries from one step to the next, in the order the kernels unpack it."""

    p0: np.ndarray  # (n,) M dq at the start [Nms]
    integral: np.ndarray  # (n,) advanced in place [Nms]
    tau_ext_prev: np.ndarray  # (n,) the last residual [Nm]


@njit(cache=True, inline="always")
def momentum_observer(
    M: np.ndarray,
    ctdq: np.ndarray,
    g: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    params: tuple[float, float, float, float],
    memory: tuple[np.ndarray, np.ndarray, np.ndarray],
    tau_ext: np.ndarray,
) -> None:
    """One step of r = K_O (M dq - integral(tau - g + C^T dq + r) dt - p0), ``ctdq`` = C(q, dq)^T dq:
    ``params`` and ``memory`` are ObserverParams and ObserverMemory (plain tuples); ``integral`` is
    advanced in place with the previous residual ``tau_ext_prev`` (explicit Euler), the new residual goes
    into ``tau_ext``."""
    dt, gain, _, _ = params
    p0, integral, tau_ext_prev = memory
    n = dq.shape[0]
    for i in range(n):
        mom = 0.0
        for j in range(n):
            mom += M[i, j] * dq[j]
        integral[i] += (tau[i] - g[i] + ctdq[i] + tau_ext_prev[i]) * dt
        tau_ext[i] = gain * (mom - integral[i] - p0[i])


@njit(cache=True, inline="always")
def low_pass(raw: np.ndarray, alpha: float, y: np.ndarray) -> None:
    """First-order low-pass in place: y += alpha (raw - y); alpha >= 1 passes ``raw`` through."""
    if alpha >= 1.0:
        y[:] = raw
    else:
        for i in range(y.shape[0]):
            y[i] += alpha * (raw[i] - y[i])


@njit(cache=True)
def estimate_wrench(
    M: np.ndarray,
    ctdq: np.ndarray,
    g: np.ndarray,
    J: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    params: tuple[float, float, float, float],
    memory: tuple[np.ndarray, np.ndarray, np.ndarray],
    tau_ext: np.ndarray,
    wrench: np.ndarray,
) -> int:
    """:func:`momentum_observer`, then the filtered wrench of :func:`damped_wrench` and :func:`low_pass`
    into ``wrench``. Returns ESTIMATE_OK; TORQUE_NOT_FINITE (nothing changed); PSEUDO_INVERSE_SINGULAR if
    the pseudo-inverse is singular (observer advanced, ``wrench`` unchanged: the caller solves it another
    way)."""
    if not finite(tau):
        return TORQUE_NOT_FINITE
    momentum_observer(M, ctdq, g, dq, tau, params, memory, tau_ext)
    raw = np.empty(6)
    if not damped_wrench(J, tau_ext, params[2], raw):
        return PSEUDO_INVERSE_SINGULAR
    low_pass(raw, params[3], wrench)
    return ESTIMATE_OK
