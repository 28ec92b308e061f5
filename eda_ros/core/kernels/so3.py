"""SO(3) kernels: exp and log of rotations, the left Jacobian and its rate, Jlog3^T (angles in rad)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .linalg import cross3


@njit(cache=True)
def exp3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of the rotation vector ``w`` [rad] (Rodrigues; series below 1e-8 rad)."""
    out = np.empty((3, 3))
    exp3_into(w[0], w[1], w[2], out)
    return out


@njit(cache=True, inline="always")
def exp3_into(w0: float, w1: float, w2: float, out: np.ndarray) -> None:
    """:func:`exp3` of (w0, w1, w2) into ``out`` (3, 3)."""
    theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if theta < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / (theta * theta)
    rodrigues_into(w0, w1, w2, a, b, out)


@njit(cache=True)
def left_jacobian(w: np.ndarray) -> np.ndarray:
    """J_l(w) (3, 3): d/dt exp(w) exp(w)^T = [J_l(w) w_dot]x (series below 1e-5 rad)."""
    out = np.empty((3, 3))
    left_jacobian_into(w, out)
    return out


@njit(cache=True, inline="always")
def left_jacobian_into(w: np.ndarray, out: np.ndarray) -> None:
    """:func:`left_jacobian` into ``out`` (3, 3)."""
    w0, w1, w2 = w[0], w[1], w[2]
    theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if theta < 1e-5:
        a, b = 0.5, 1.0 / 6.0
    else:
        t2 = theta * theta
        a, b = (1.0 - math.cos(theta)) / t2, (theta - math.sin(theta)) / (t2 * theta)
    rodrigues_into(w0, w1, w2, a, b, out)


@njit(cache=True)
def left_jacobian_rate(w: np.ndarray, w_dot: np.ndarray) -> np.ndarray:
    """(d/dt J_l(w)) w_dot (3,): the angular acceleration of exp(w(t)) beyond J_l(w) w_ddot. With
    J_l = I + a [w]x + b [w]x^2, theta = |w|, u = w x w_dot: a'(theta) theta_dot u
    + b'(theta) theta_dot w x u + b w_dot x u (zero when w and w_dot are parallel; series below 0.05 rad)."""
    out = np.empty(3)
    left_jacobian_rate_into(w, w_dot, out)
    return out


@njit(cache=True, inline="always")
def left_jacobian_rate_into(w: np.ndarray, w_dot: np.ndarray, out: np.ndarray) -> None:
    """:func:`left_jacobian_rate` into ``out`` (3,)."""
    theta = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if theta < 0.05:
        t2 = theta * theta
        da, db, b = -1.0 / 12.0 + t2 / 180.0, -1.0 / 60.0 + t2 / 1260.0, 1.0 / 6.0 - t2 / 120.0
    else:  # a'(theta) / theta, b'(theta) / theta and b(theta)
        sn, cs = math.sin(theta), math.cos(theta)
        t4 = theta**4
        da = (theta * sn - 2.0 * (1.0 - cs)) / t4
        db = ((1.0 - cs) * theta - 3.0 * (theta - sn)) / (t4 * theta)
        b = (theta - sn) / (theta**3)
    c = w[0] * w_dot[0] + w[1] * w_dot[1] + w[2] * w_dot[2]  # theta theta_dot
    u0, u1, u2 = cross3(w[0], w[1], w[2], w_dot[0], w_dot[1], w_dot[2])
    wu = cross3(w[0], w[1], w[2], u0, u1, u2)
    wdu = cross3(w_dot[0], w_dot[1], w_dot[2], u0, u1, u2)
    u = (u0, u1, u2)
    for i in range(3):
        out[i] = da * c * u[i] + db * c * wu[i] + b * wdu[i]


@njit(cache=True, inline="always")
def rodrigues_into(w0: float, w1: float, w2: float, a: float, b: float, out: np.ndarray) -> None:
    """I + a [w]x + b [w]x^2 into ``out`` (3, 3)."""
    out[0, 0] = 1.0 - b * (w1 * w1 + w2 * w2)
    out[1, 1] = 1.0 - b * (w0 * w0 + w2 * w2)
    out[2, 2] = 1.0 - b * (w0 * w0 + w1 * w1)
    out[0, 1] = -a * w2 + b * w0 * w1
    out[1, 0] = a * w2 + b * w0 * w1
    out[0, 2] = a * w1 + b * w0 * w2
    out[2, 0] = -a * w1 + b * w0 * w2
    out[1, 2] = -a * w0 + b * w1 * w2
    out[2, 1] = a * w0 + b * w1 * w2


@njit(cache=True, inline="always")
def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of the rotation matrix ``R``; angle in [0, pi]."""
    cos_t = max(-1.0, min(1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.acos(cos_t)
    v = np.empty(3)
    v[0] = R[2, 1] - R[1, 2]
    v[1] = R[0, 2] - R[2, 0]
    v[2] = R[1, 0] - R[0, 1]
    if theta < 1e-6:
        return 0.5 * v
    if math.pi - theta < 1e-4:
        # near pi: the axis from the symmetric part (its largest diagonal entry), the sign from v
        i = 0
        for j in range(1, 3):
            if R[j, j] > R[i, i]:
                i = j
        axis = np.empty(3)
        for r in range(3):
            axis[r] = 0.5 * (R[r, i] + R[i, r]) - (cos_t if r == i else 0.0)
        if axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2] < 0.0:
            axis = -axis
        norm = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
        return (theta / norm) * axis
    return (theta / (2.0 * math.sin(theta))) * v


@njit(cache=True, inline="always")
def jlog3_transposed(w: np.ndarray) -> np.ndarray:
    """Jlog3(exp(w))^T (3, 3) = alpha I + beta w w^T - 1/2 [w]x, the map from the rotational spring
    moment to the exact negative gradient of V (alpha = theta/2 cot(theta/2), series below 1e-4 rad)."""
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    theta = math.sqrt(t2)
    if theta < 1e-4:
        alpha = 1.0 - t2 / 12.0 - t2 * t2 / 720.0
        beta = 1.0 / 12.0 + t2 / 720.0
    else:
        st_1mct = math.sin(theta) / (1.0 - math.cos(theta))
        alpha = 0.5 * theta * st_1mct
        beta = 1.0 / t2 - st_1mct / (2.0 * theta)
    G = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            G[i, j] = beta * w[i] * w[j] + (alpha if i == j else 0.0)
    G[0, 1] += 0.5 * w[2]
    G[1, 0] -= 0.5 * w[2]
    G[0, 2] -= 0.5 * w[1]
    G[2, 0] += 0.5 * w[1]
    G[1, 2] += 0.5 * w[0]
    G[2, 1] -= 0.5 * w[0]
    return G
