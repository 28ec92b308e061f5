"""The controller step in one compiled call: x0, the model state, the law, the motion checks and the break
conditions."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from .breaks import evaluate_breaks
from .codes import MODEL_OK, STATE_NOT_FINITE, X0_NOT_FINITE
from .law import law_step
from .linalg import finite
from .model import model_terms
from .trajectory import TrajectoryRows, compose_trajectory


@njit(cache=True, inline="always")
def path_deviation(e: np.ndarray, R0: np.ndarray, limit: np.ndarray) -> tuple[int, float]:
    """The first DOF whose deviation |[R0^T e_lin, R0^T e_rot]| (x0 axes) exceeds its ``limit`` > 0, and that
    deviation; (-1, 0.0) if none (a limit of 0 is off)."""
    for b in range(2):
        for a in range(3):
            i = 3 * b + a
            if limit[i] > 0.0:
                dev = abs(R0[0, a] * e[3 * b] + R0[1, a] * e[3 * b + 1] + R0[2, a] * e[3 * b + 2])
                if dev > limit[i]:
                    return i, dev
    return -1, 0.0


@njit(cache=True, inline="always")
def motion_checks(
    J: np.ndarray, dq: np.ndarray, e: np.ndarray, R0: np.ndarray, limits: np.ndarray, twist: np.ndarray
) -> tuple[int, float, bool]:
    """The controller's checks of one step: TCP twist J dq (6,) into ``twist``; :func:`path_deviation` of the
    pose error ``e`` against ``limits[:6]``; whether |v| > limits[6] [m/s] or |omega| > limits[7] [rad/s]
    (a limit of 0 is off). Returns (DOF or -1, its deviation, speed limit exceeded)."""
    for r in range(6):
        s = 0.0
        for j in range(dq.shape[0]):
            s += J[r, j] * dq[j]
        twist[r] = s
    dof, dev = path_deviation(e, R0, limits[:6])
    v = math.sqrt(twist[0] * twist[0] + twist[1] * twist[1] + twist[2] * twist[2])
    w = math.sqrt(twist[3] * twist[3] + twist[4] * twist[4] + twist[5] * twist[5])
    fast = (limits[6] > 0.0 and v > limits[6]) or (limits[7] > 0.0 and w > limits[7])
    return dof, dev, fast


@njit(cache=True)
def trajectory_law_step(
    rows: TrajectoryRows,
    x0: tuple[Any, ...],
    q: np.ndarray,
    dq: np.ndarray,
    body: np.ndarray,
    reg: float,
    st: tuple[Any, ...],
    impedance: tuple[Any, ...],
    law: np.ndarray,
    memory: tuple[Any, ...],
    limits: np.ndarray,
    t: float,
    breaks: np.ndarray,
    wrench: np.ndarray,
    tau: np.ndarray,
    F: np.ndarray,
    e: np.ndarray,
    twist: np.ndarray,
) -> tuple[int, int, float, int, float, bool, int]:
    """One controller step in one call: x0 by :func:`compose_trajectory` from ``rows`` into ``x0``, the
    model state at (q, dq) by :func:`model_terms` into ``st``, the law (:func:`law_step`, a diagonal
    impedance), :func:`motion_checks` and the break-condition rows ``breaks`` at time ``t`` [s] on the
    external ``wrench`` (6,) [N, Nm] (:func:`breaks.evaluate_breaks`). Every tuple is plain, in the order of
    its NamedTuple; ``law`` is :func:`law.law_params_dtype`'s record.

    Returns (status, flags, energy, DOF, deviation, speed exceeded, conditions fired). Status
    MASS_MATRIX_NOT_PD and TASK_INERTIA_NOT_PD are :func:`model_terms`' and stop after it; X0_NOT_FINITE:
    the law is not run; STATE_NOT_FINITE (q or dq): nothing is run. The conditions are evaluated whenever
    the model terms are."""
    if not (finite(q) and finite(dq)):
        return STATE_NOT_FINITE, 0, 0.0, -1, 0.0, False, 0
    p_base, R_base, subs, oscs = rows
    p0, R0, twist0, accel0 = x0
    compose_trajectory(p_base, R_base, subs, oscs, p0, R0, twist0, accel0)
    status = model_terms(q, dq, body, reg, st)
    if status != MODEL_OK:
        return status, 0, 0.0, -1, 0.0, False, 0
    fired = evaluate_breaks(breaks, t, wrench, st[1], st[2]) if breaks.shape[0] else 0
    if not (finite(p0) and finite(R0) and finite(twist0)):
        return X0_NOT_FINITE, 0, 0.0, -1, 0.0, False, fired
    flags, energy = law_step(st, q, dq, p0, R0, twist0, impedance, law, memory, tau, F, e)
    dof, dev, fast = motion_checks(st[2], dq, e, R0, limits, twist)
    return MODEL_OK, flags, energy, dof, dev, fast, fired
