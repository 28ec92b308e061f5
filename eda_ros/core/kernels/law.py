"""Law kernels: tau = J^T F + g (+ C dq) + null-space posture + joint-limit avoidance, limited."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from .codes import (
    FORCE_LIMITED,
    IMPEDANCE_MATRICES,
    IMPEDANCE_TOOL_DIAGONAL,
    JOINT_LIMIT_ACTIVE,
    NON_FINITE,
    TORQUE_LIMITED,
    TORQUE_RATE_LIMITED,
)
from .impedance import diagonal_matrices, impedance_wrench, pose_error
from .linalg import finite


def law_params_dtype(n: int) -> np.dtype:
    """The record of the law's constants for ``n`` joints (x0 axes for the 6 DOF). The kernels take a
    structured array of one such record (``law``): its fields by name, and one argument that Numba types
    on its fast path (a tuple would cost each of its arrays there at every call)."""
    return np.dtype(
        [
            ("force_limit_on", np.bool_),
            ("force_high", np.float64, (6,)),  # [N, Nm] per DOF in x0 axes, 0 = no limit
            ("compensate_coriolis", np.bool_),  # add C(q, dq) dq
            ("compensate_gravity", np.bool_),  # add g(q)
            ("nullspace_k", np.float64, (n,)),  # [Nm/rad] posture stiffness
            ("nullspace_xi", np.float64),  # posture damping ratio
            ("joint_limit_on", np.bool_),
            ("lower_margin", np.float64, (n,)),  # [rad] avoidance starts below it (lower limit + margin)
            ("upper_margin", np.float64, (n,)),  # [rad] and above it (upper limit - margin)
            ("joint_limit_k", np.float64),  # [Nm/rad] avoidance stiffness
            ("joint_limit_xi", np.float64),  # avoidance damping ratio
            ("rate_step", np.float64, (n,)),  # [Nm] largest torque change per cycle
            ("torque_limit", np.float64, (n,)),  # [Nm]
        ],
        align=True,
    )


class LawMemory(NamedTuple):
    """What the law carries from one cycle to the next, in the order the kernels unpack it."""

    nullspace_on: bool  # the posture term is active (its posture is set)
    q_nullspace: np.ndarray  # (n,) [rad] posture (any (n,) array when off)
    tau_prev: np.ndarray  # (n,) [Nm] the last torque (any (n,) array when there is none)
    has_prev: bool  # ``tau_prev`` holds the last torque (for the rate limit)


class ImpedanceArgs(NamedTuple):
    """The impedance of one law evaluation, in the order the kernels unpack it: ``mode`` (codes.IMPEDANCE_*);
    the diagonal's stiffness (6,) [N/m, Nm/rad] and damping ratio (6,) (modes TOOL/WORLD_DIAGONAL); world-axes
    K, D (6, 6), given in mode IMPEDANCE_MATRICES, written in the diagonal modes."""

    mode: int
    stiffness: np.ndarray
    damping_ratio: np.ndarray
    K: np.ndarray
    D: np.ndarray


@njit(cache=True, inline="always")
def law_torque(
    st: tuple[Any, ...],
    q: np.ndarray,
    dq: np.ndarray,
    F: np.ndarray,
    R0: np.ndarray,
    law: np.ndarray,
    memory: tuple[Any, ...],
    tau: np.ndarray,
) -> int:
    """tau = J^T F + g (+ C dq) + null-space posture + joint-limit avoidance, then limited, into ``tau``.

    ``st``: the model's arrays (model.ModelBuffers, a plain tuple in that order); ``law``: the law's
    constants (:func:`law_params_dtype`); ``memory``: LawMemory (a plain tuple). ``F`` is clipped in place
    per DOF in x0 axes to +-force_high where force_high > 0 (when ``force_limit_on``). The null-space
    torque tau0 = K (q_ns - q) - D dq (D = 2 xi sqrt(K M_ii)) enters as (I - J^T Lambda J M^-1) tau0.
    Joint-limit avoidance: a spring of ``joint_limit_k`` [Nm/rad] beyond the margins, damped with ratio
    ``joint_limit_xi``. Then the per-cycle rate step around ``tau_prev`` and the absolute limit. Returns
    the flag bits; NON_FINITE means ``tau`` is unusable (nothing was limited).
    """
    _, _, J, M, nle, g, _, Minv, Lambda = st
    c = law[0]
    force_limit_on, force_high = c.force_limit_on, c.force_high
    compensate_coriolis, compensate_gravity = c.compensate_coriolis, c.compensate_gravity
    nullspace_k, nullspace_xi = c.nullspace_k, c.nullspace_xi
    joint_limit_on, lower_margin, upper_margin = c.joint_limit_on, c.lower_margin, c.upper_margin
    joint_limit_k, joint_limit_xi = c.joint_limit_k, c.joint_limit_xi
    rate_step, torque_limit = c.rate_step, c.torque_limit
    nullspace_on, q_nullspace, tau_prev, has_prev = memory
    n = q.shape[0]
    flags = 0
    if force_limit_on:
        local = np.empty(6)
        clipped = False
        for b in range(2):
            o = 3 * b
            for a in range(3):
                s = 0.0
                for r in range(3):
                    s += R0[r, a] * F[o + r]
                lim = force_high[o + a]
                if lim > 0.0 and (s > lim or s < -lim):
                    s = lim if s > lim else -lim
                    clipped = True
                local[o + a] = s
        if clipped:
            flags |= FORCE_LIMITED
            for b in range(2):
                o = 3 * b
                for r in range(3):
                    s = 0.0
                    for a in range(3):
                        s += R0[r, a] * local[o + a]
                    F[o + r] = s
    for i in range(n):
        s = nle[i] if compensate_coriolis else g[i]
        if not compensate_gravity:
            s -= g[i]
        for r in range(6):
            s += J[r, i] * F[r]
        tau[i] = s
    if nullspace_on:
        tau0 = np.empty(n)
        for i in range(n):
            kk = nullspace_k[i]
            d = 2.0 * nullspace_xi * math.sqrt(kk * M[i, i])
            tau0[i] = kk * (q_nullspace[i] - q[i]) - d * dq[i]
        u = np.empty(n)
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += Minv[i, j] * tau0[j]
            u[i] = s
        v = np.empty(6)
        for r in range(6):
            s = 0.0
            for j in range(n):
                s += J[r, j] * u[j]
            v[r] = s
        w = np.empty(6)
        for r in range(6):
            s = 0.0
            for c in range(6):
                s += Lambda[r, c] * v[c]
            w[r] = s
        for i in range(n):
            s = tau0[i]
            for r in range(6):
                s -= J[r, i] * w[r]
            tau[i] += s
    if joint_limit_on:
        for i in range(n):
            lo = lower_margin[i] - q[i]
            hi = q[i] - upper_margin[i]
            push = 0.0
            if lo > 0.0:
                push = joint_limit_k * lo
            elif hi > 0.0:
                push = -joint_limit_k * hi
            if push != 0.0:
                flags |= JOINT_LIMIT_ACTIVE
                tau[i] += push - 2.0 * joint_limit_xi * math.sqrt(joint_limit_k * M[i, i]) * dq[i]
    for i in range(n):
        if not math.isfinite(tau[i]):
            return flags | NON_FINITE
    return flags | limit_torque(tau, tau_prev, has_prev, rate_step, torque_limit)


@njit(cache=True, inline="always")
def limit_torque(
    tau: np.ndarray, tau_prev: np.ndarray, has_prev: bool, rate_step: np.ndarray, torque_limit: np.ndarray
) -> int:
    """Clamp ``tau`` in place to tau_prev +- rate_step (when ``has_prev``), then to +-torque_limit [Nm]."""
    flags = 0
    for i in range(tau.shape[0]):
        t = tau[i]
        if has_prev:
            lo = tau_prev[i] - rate_step[i]
            hi = tau_prev[i] + rate_step[i]
            if t < lo or t > hi:
                flags |= TORQUE_RATE_LIMITED
                t = min(max(t, lo), hi)
        lim = torque_limit[i]
        if t > lim or t < -lim:
            flags |= TORQUE_LIMITED
            t = min(max(t, -lim), lim)
        tau[i] = t
    return flags


@njit(cache=True)
def clamped_copy(tau: np.ndarray, torque_limit: np.ndarray, out: np.ndarray) -> int:
    """``tau`` clamped to +-torque_limit [Nm] into ``out``: TORQUE_LIMITED if it clamped, NON_FINITE (``out``
    unspecified) if an element of ``tau`` is NaN or infinite."""
    if not finite(tau):
        return NON_FINITE
    out[:] = tau
    return limit_torque(out, out, False, torque_limit, torque_limit)


@njit(cache=True)  # called, not inlined, by step.trajectory_law_step (docs/developing.md)
def law_step(
    st: tuple[Any, ...],
    q: np.ndarray,
    dq: np.ndarray,
    p0: np.ndarray,
    R0: np.ndarray,
    twist0: np.ndarray,
    impedance: tuple[Any, ...],
    law: np.ndarray,
    memory: tuple[Any, ...],
    tau: np.ndarray,
    F: np.ndarray,
    e: np.ndarray,
) -> tuple[int, float]:
    """One evaluation of the law at the TCP pose of ``st`` (model.ModelBuffers) and x0 = (p0, R0, twist0):
    pose error into ``e``, wrench into ``F``, torque into ``tau``; returns (flag bits, stored energy [J]).

    ``impedance``: ImpedanceArgs and ``memory``: LawMemory (plain tuples in those orders); ``law``: the
    law's constants (:func:`law_params_dtype`).
    """
    p, R, J, _, _, _, _, _, Lambda = st
    mode, stiffness, damping_ratio, K, D = impedance
    G = np.empty((3, 3))
    pose_error(p0, R0, p, R, e, G)
    te = np.empty(6)
    for r in range(6):
        s = twist0[r]
        for j in range(q.shape[0]):
            s -= J[r, j] * dq[j]
        te[r] = s
    if mode != IMPEDANCE_MATRICES:
        diagonal_matrices(stiffness, damping_ratio, R0, Lambda, mode == IMPEDANCE_TOOL_DIAGONAL, K, D)
    energy = impedance_wrench(K, D, e, G, te, F)
    return law_torque(st, q, dq, F, R0, law, memory, tau), energy
