"""Small dense linear algebra of the kernels: finiteness, Cholesky, SPD inverse, 3-vector and 3x3 products."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def finite(a: np.ndarray) -> bool:
    for x in a.flat:
        if not math.isfinite(x):
            return False
    return True


@njit(cache=True)
def all_finite(q: np.ndarray, dq: np.ndarray, p0: np.ndarray, R0: np.ndarray, twist0: np.ndarray) -> bool:
    """True if no element of the law's inputs is NaN or infinite."""
    return finite(q) and finite(dq) and finite(p0) and finite(R0) and finite(twist0)


@njit(cache=True, inline="always")
def cholesky(S: np.ndarray, L: np.ndarray) -> bool:
    """L L^T = S (lower triangle of S used) into ``L``; False if S is not positive definite."""
    m = S.shape[0]
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return True


@njit(cache=True, inline="always")
def spd_inverse(S: np.ndarray, out: np.ndarray) -> bool:
    """S^-1 of a symmetric positive-definite S (lower triangle used) into ``out``, by Cholesky
    (S = L L^T, S^-1 = L^-T L^-1); False if S is not positive definite."""
    m = S.shape[0]
    L = np.zeros((m, m))
    if not cholesky(S, L):
        return False
    Li = np.zeros((m, m))
    for j in range(m):
        Li[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, m):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Li[k, j]
            Li[i, j] = s / L[i, i]
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(i, m):
                s += Li[k, i] * Li[k, j]
            out[i, j] = s
            out[j, i] = s
    return True


@njit(cache=True, inline="always")
def mv_into(A: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """out = A v (3,); ``out`` must not be ``v``."""
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]


@njit(cache=True, inline="always")
def mm_into(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """out = A B (3, 3); ``out`` must be neither ``A`` nor ``B``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True, inline="always")
def cross3(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float) -> tuple[float, float, float]:
    """a x b of two 3-vectors given by their components."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
