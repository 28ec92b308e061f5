"""Model kernels: M^-1 and the task-space inertia Lambda of a robot state (Pinocchio layout)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from . import rigid_body
from .codes import MASS_MATRIX_NOT_PD, MODEL_OK, TASK_INERTIA_NOT_PD
from .linalg import spd_inverse


@njit(cache=True, inline="always")
def task_inertia(J: np.ndarray, Minv: np.ndarray, reg: float, Lambda: np.ndarray) -> bool:
    """Lambda = (J M^-1 J^T + reg I)^-1 (6, 6) into ``Lambda``; False if that is not positive definite."""
    n = J.shape[1]
    A = np.empty((6, n))
    for i in range(6):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += J[i, k] * Minv[k, j]
            A[i, j] = s
    S = np.empty((6, 6))
    for i in range(6):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += A[i, k] * J[j, k]
            S[i, j] = s
    for i in range(6):
        S[i, i] += reg
    return spd_inverse(S, Lambda)


class ModelBuffers(NamedTuple):
    """The arrays of a robot state that :func:`model_terms` writes (n joints), in the order the kernels
    unpack them: TCP position p (3,) [m] and orientation R (3, 3) in world, J (6, n) LOCAL_WORLD_ALIGNED,
    M (n, n), nle = C dq + g (n,) [Nm], g (n,) [Nm], C^T dq (n,) [Nm], M^-1 (n, n), Lambda (6, 6)."""

    p: np.ndarray
    R: np.ndarray
    J: np.ndarray
    M: np.ndarray
    nle: np.ndarray
    g: np.ndarray
    ctdq: np.ndarray
    Minv: np.ndarray
    Lambda: np.ndarray


@njit(cache=True)  # called, not inlined, by step.trajectory_law_step (docs/developing.md)
def model_terms(
    q: np.ndarray, dq: np.ndarray, body: np.ndarray, reg: float, st: tuple[Any, ...]
) -> int:
    """Every array of ``st`` (ModelBuffers) at (q, dq): the TCP pose, J, M, nle, g and C^T dq by
    :func:`rigid_body.rigid_body_terms` on the model ``body`` (:func:`rigid_body.rigid_body_record`), M^-1 and
    :func:`task_inertia` (regularisation ``reg``) into ``Minv`` and ``Lambda``. Returns MODEL_OK;
    MASS_MATRIX_NOT_PD (Minv and Lambda not set); TASK_INERTIA_NOT_PD if J M^-1 J^T + reg I is not
    positive definite (Lambda not set)."""
    b = body[0]
    p, R, J, M, nle, g, ctdq, Minv, Lambda = st
    rigid_body.rigid_body_terms(
        q, dq, b.parents, b.frames, b.axes, b.inertias, b.gravity, b.armature, p, R, J, M, nle, g, ctdq
    )
    if not spd_inverse(M, Minv):
        return MASS_MATRIX_NOT_PD
    if not task_inertia(J, Minv, reg, Lambda):
        return TASK_INERTIA_NOT_PD
    return MODEL_OK
