"""SO(3) helpers: exp/log maps, quaternions and KUKA A/B/C angles (exp3 and log3 are
the compiled ones of :mod:`eda_ros.core.kernels.so3`).

Rotation vectors are axis * angle [rad]. Quaternions are ``(x, y, z, w)`` (ROS order).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .kernels import so3 as compiled

Vec3 = NDArray[np.float64]
Mat3 = NDArray[np.float64]



def exp3(w: Vec3) -> Mat3:
    """Rotation matrix of the rotation vector ``w`` [rad] (Rodrigues)."""
    return compiled.exp3(np.asarray(w, dtype=np.float64))


def log3(R: Mat3) -> Vec3:
    """Rotation vector [rad] of the rotation matrix ``R``; angle in [0, pi]."""
    return compiled.log3(np.asarray(R, dtype=np.float64))


def quat_to_matrix(q: NDArray[np.float64]) -> Mat3:
    """Rotation matrix of a unit quaternion ``(x, y, z, w)`` (normalised here)."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: Mat3) -> NDArray[np.float64]:
    """Unit quaternion ``(x, y, z, w)`` with w >= 0 of the rotation matrix ``R``."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax([R[0, 0], R[1, 1], R[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        q = np.empty(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    if q[3] < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def kuka_abc_to_matrix(a: float, b: float, c: float) -> Mat3:
    """KUKA A/B/C [rad] (rotations about Z, then Y, then X of the rotated frame) to a rotation matrix."""
    return exp3(np.array([0.0, 0.0, a])) @ exp3(np.array([0.0, b, 0.0])) @ exp3(np.array([c, 0.0, 0.0]))


def matrix_to_kuka_abc(R: Mat3) -> NDArray[np.float64]:
    """Inverse of :func:`kuka_abc_to_matrix`: ``(A, B, C)`` [rad], B in [-pi/2, pi/2]."""
    b = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    a = math.atan2(R[1, 0], R[0, 0])
    c = math.atan2(R[2, 1], R[2, 2])
    return np.array([a, b, c])
