"""Impedance kernels: world-axes (K, D) of a diagonal spring-damper, the pose error and the wrench."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .so3 import jlog3_transposed, log3


@njit(cache=True, inline="always")
def diagonal_matrices(
    k: np.ndarray,
    xi: np.ndarray,
    R0: np.ndarray,
    Lambda: np.ndarray,
    tool: bool,
    K: np.ndarray,
    D: np.ndarray,
) -> None:
    """World-axes (K, D) of a diagonal spring-damper: K = A diag(k) A^T, D = A diag(2 xi sqrt(k lam_f)) A^T.

    ``tool``: the diagonal is in x0 axes, A = diag(R0, R0); else in world axes (A = I). lambda_f is the
    diagonal of A^T Lambda A (the inertia each spring sees along its own axis).
    """
    for i in range(6):
        for j in range(6):
            K[i, j] = 0.0
            D[i, j] = 0.0
    for b in range(2):
        o = 3 * b
        for a in range(3):
            kk = k[o + a]
            if tool:
                lam = 0.0
                for r in range(3):
                    s = 0.0
                    for c in range(3):
                        s += Lambda[o + r, o + c] * R0[c, a]
                    lam += R0[r, a] * s
            else:
                lam = Lambda[o + a, o + a]
            d = 2.0 * xi[o + a] * math.sqrt(kk * max(lam, 0.0))
            if tool:
                for r in range(3):
                    for c in range(3):
                        u = R0[r, a] * R0[c, a]
                        K[o + r, o + c] += kk * u
                        D[o + r, o + c] += d * u
            else:
                K[o + a, o + a] = kk
                D[o + a, o + a] = d


@njit(cache=True, inline="always")
def impedance_wrench(
    K: np.ndarray, D: np.ndarray, e: np.ndarray, G: np.ndarray, twist_error: np.ndarray, F: np.ndarray
) -> float:
    """F = [f, G m] + D twist_error with [f, m] = K e (the exact -dV/dx of V = 1/2 e^T K e) into ``F``;
    returns V [J]."""
    spring = np.empty(6)
    energy = 0.0
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += K[i, j] * e[j]
        spring[i] = s
        energy += 0.5 * e[i] * s
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += D[i, j] * twist_error[j]
        F[i] = s
    for i in range(3):
        F[i] += spring[i]
        s = 0.0
        for j in range(3):
            s += G[i, j] * spring[3 + j]
        F[3 + i] += s
    return energy


@njit(cache=True, inline="always")
def pose_error(
    p0: np.ndarray, R0: np.ndarray, p: np.ndarray, R: np.ndarray, e: np.ndarray, G: np.ndarray
) -> None:
    """e = [p0 - p, log(R0 R^T)] (6,) [m, rad] and G = Jlog3(R0 R^T)^T (3, 3) into ``e`` and ``G``."""
    R_err = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R_err[i, j] = R0[i, 0] * R[j, 0] + R0[i, 1] * R[j, 1] + R0[i, 2] * R[j, 2]
    w = log3(R_err)
    for i in range(3):
        e[i] = p0[i] - p[i]
        e[3 + i] = w[i]
    G[:, :] = jlog3_transposed(w)
