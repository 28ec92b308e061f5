"""Compiled (Numba) kernels of the 1 kHz hot path: task-space inertia, impedance matrices, wrench, torque.

Each function is the only implementation of its formula; the Python classes (``RobotModel``,
``CartesianImpedance``, ``ImpedanceLaw``) validate inputs and call these. Arrays are float64 of any
layout (Pinocchio returns column-major matrices). Compiled once per machine (``cache=True``: the
machine code is stored next to this file, or in Numba's user cache dir when that is not writable).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import _rigid_body  # a module, not its names: _rigid_body imports this module too

# Flags returned by law_torque (bit mask).
FORCE_LIMITED = 1
JOINT_LIMIT_ACTIVE = 2
TORQUE_RATE_LIMITED = 4
TORQUE_LIMITED = 8
NON_FINITE = 16


@njit(cache=True)
def all_finite(q: np.ndarray, dq: np.ndarray, p0: np.ndarray, R0: np.ndarray, twist0: np.ndarray) -> bool:
    """True if no element of the law's inputs is NaN or infinite."""
    return _finite(q) and _finite(dq) and _finite(p0) and _finite(R0) and _finite(twist0)


@njit(cache=True)
def _finite(a: np.ndarray) -> bool:
    for x in a.flat:
        if not math.isfinite(x):
            return False
    return True


@njit(cache=True)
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


@njit(cache=True)
def spd_inverse(S: np.ndarray, out: np.ndarray) -> bool:
    """S^-1 of a symmetric positive-definite S (lower triangle used) into ``out``, by Cholesky
    (S = L L^T, S^-1 = L^-T L^-1); False if S is not positive definite."""
    m = S.shape[0]
    L = np.zeros((m, m))
    if not _cholesky(S, L):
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


@njit(cache=True)
def model_terms(
    q: np.ndarray,
    dq: np.ndarray,
    parents: np.ndarray,
    frames: np.ndarray,
    axes: np.ndarray,
    inertias: np.ndarray,
    gravity: np.ndarray,
    armature: np.ndarray,
    reg: float,
    p: np.ndarray,
    R: np.ndarray,
    J: np.ndarray,
    M: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    ctdq: np.ndarray,
    Minv: np.ndarray,
    Lambda: np.ndarray,
) -> int:
    """Every array of a RobotState at (q, dq): the TCP pose, J, M, nle, g and C^T dq by
    ``_rigid_body.rigid_body_terms`` (model arrays ``parents`` .. ``armature``), M^-1 into ``Minv`` and
    :func:`task_inertia` into ``Lambda``. Returns 0; 1 if M is not positive definite (Minv and Lambda not
    set); 2 if J M^-1 J^T + reg I is not (Lambda not set)."""
    _rigid_body.rigid_body_terms(
        q, dq, parents, frames, axes, inertias, gravity, armature, p, R, J, M, nle, g, ctdq
    )
    if not spd_inverse(M, Minv):
        return 1
    if not task_inertia(J, Minv, reg, Lambda):
        return 2
    return 0


@njit(cache=True)
def _cholesky(S: np.ndarray, L: np.ndarray) -> bool:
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


@njit(cache=True)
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
    if not _cholesky(S, L):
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def law_torque(
    J: np.ndarray,
    g: np.ndarray,
    nle: np.ndarray,
    M: np.ndarray,
    Minv: np.ndarray,
    Lambda: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    F: np.ndarray,
    R0: np.ndarray,
    force_limit_on: bool,
    force_high: np.ndarray,
    compensate_coriolis: bool,
    compensate_gravity: bool,
    nullspace_on: bool,
    q_nullspace: np.ndarray,
    nullspace_k: np.ndarray,
    nullspace_xi: float,
    joint_limit_on: bool,
    lower_margin: np.ndarray,
    upper_margin: np.ndarray,
    joint_limit_k: float,
    tau_prev: np.ndarray,
    has_prev: bool,
    rate_step: np.ndarray,
    torque_limit: np.ndarray,
    tau: np.ndarray,
) -> int:
    """tau = J^T F + g (+ C dq) + null-space posture + joint-limit avoidance, then limited, into ``tau``.

    ``F`` is clipped in place per DOF in x0 axes to +-force_high where force_high > 0 (when
    ``force_limit_on``). The null-space torque tau0 = K (q_ns - q) - D dq (D = 2 xi sqrt(K M_ii)) enters
    as (I - J^T Lambda J M^-1) tau0. Joint-limit avoidance: a spring of ``joint_limit_k`` [Nm/rad] beyond
    the margins, damped with ratio 0.7. Then the per-cycle rate step around ``tau_prev`` and the absolute
    limit. Returns the flag bits; NON_FINITE means ``tau`` is unusable (nothing was limited).
    """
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
                tau[i] += push - 2.0 * 0.7 * math.sqrt(joint_limit_k * M[i, i]) * dq[i]
    for i in range(n):
        if not math.isfinite(tau[i]):
            return flags | NON_FINITE
    return flags | limit_torque(tau, tau_prev, has_prev, rate_step, torque_limit)


@njit(cache=True)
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
    if not _finite(tau):
        return NON_FINITE
    out[:] = tau
    return limit_torque(out, out, False, torque_limit, torque_limit)


@njit(cache=True)
def exp3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of the rotation vector ``w`` [rad] (Rodrigues; series below 1e-8 rad)."""
    out = np.empty((3, 3))
    _exp3_into(w[0], w[1], w[2], out)
    return out


@njit(cache=True)
def _exp3_into(w0: float, w1: float, w2: float, out: np.ndarray) -> None:
    """:func:`exp3` of (w0, w1, w2) into ``out`` (3, 3)."""
    theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if theta < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / (theta * theta)
    _rodrigues_into(w0, w1, w2, a, b, out)


@njit(cache=True)
def left_jacobian(w: np.ndarray) -> np.ndarray:
    """J_l(w) (3, 3): d/dt exp(w) exp(w)^T = [J_l(w) w_dot]x (series below 1e-5 rad)."""
    out = np.empty((3, 3))
    _left_jacobian_into(w, out)
    return out


@njit(cache=True)
def _left_jacobian_into(w: np.ndarray, out: np.ndarray) -> None:
    """:func:`left_jacobian` into ``out`` (3, 3)."""
    w0, w1, w2 = w[0], w[1], w[2]
    theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if theta < 1e-5:
        a, b = 0.5, 1.0 / 6.0
    else:
        t2 = theta * theta
        a, b = (1.0 - math.cos(theta)) / t2, (theta - math.sin(theta)) / (t2 * theta)
    _rodrigues_into(w0, w1, w2, a, b, out)


@njit(cache=True)
def left_jacobian_rate(w: np.ndarray, w_dot: np.ndarray) -> np.ndarray:
    """(d/dt J_l(w)) w_dot (3,): the angular acceleration of exp(w(t)) beyond J_l(w) w_ddot. With
    J_l = I + a [w]x + b [w]x^2, theta = |w|, u = w x w_dot: a'(theta) theta_dot u
    + b'(theta) theta_dot w x u + b w_dot x u (zero when w and w_dot are parallel; series below 0.05 rad)."""
    out = np.empty(3)
    _left_jacobian_rate_into(w, w_dot, out)
    return out


@njit(cache=True)
def _left_jacobian_rate_into(w: np.ndarray, w_dot: np.ndarray, out: np.ndarray) -> None:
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
    u0, u1, u2 = _cross3(w[0], w[1], w[2], w_dot[0], w_dot[1], w_dot[2])
    wu = _cross3(w[0], w[1], w[2], u0, u1, u2)
    wdu = _cross3(w_dot[0], w_dot[1], w_dot[2], u0, u1, u2)
    u = (u0, u1, u2)
    for i in range(3):
        out[i] = da * c * u[i] + db * c * wu[i] + b * wdu[i]


@njit(cache=True)
def _rodrigues(w0: float, w1: float, w2: float, a: float, b: float) -> np.ndarray:
    """I + a [w]x + b [w]x^2."""
    out = np.empty((3, 3))
    _rodrigues_into(w0, w1, w2, a, b, out)
    return out


@njit(cache=True)
def _rodrigues_into(w0: float, w1: float, w2: float, a: float, b: float, out: np.ndarray) -> None:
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


@njit(cache=True)
def _mv(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.empty(3)
    _mv_into(A, v, out)
    return out


@njit(cache=True)
def _mv_into(A: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """out = A v (3,); ``out`` must not be ``v``."""
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]


@njit(cache=True)
def _mm_into(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """out = A B (3, 3); ``out`` must be neither ``A`` nor ``B``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True)
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(3)
    out[0], out[1], out[2] = _cross3(a[0], a[1], a[2], b[0], b[1], b[2])
    return out


@njit(cache=True)
def _cross3(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float) -> tuple[float, float, float]:
    """a x b of two 3-vectors given by their components."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# Oscillation rows of compose_trajectory / oscillation_offset: the envelope at t and the time since the
# start, then the oscillation's constant parameters (Oscillation.kernel_row builds them).
OSC_ENVELOPE = 0  # 3 columns: E, dE/dt [1/s], d2E/dt2 [1/s^2]
OSC_TAU = 3  # [s] since the start
OSC_PATTERN = 4  # PATTERN_* code
OSC_OMEGA = 5  # [rad/s]
OSC_RATIO = 6
OSC_GROWTH = 7  # [1/s]
OSC_AXIS_A = 8  # OSC_AXIS_A + 1: axis b
OSC_FRAME = 10  # 1 tool, 0 world
OSC_AMPLITUDE = 11  # 6 columns [m, rad]
OSC_PHASE = 17  # 6 columns [rad]
OSC_COLUMNS = 23
PATTERN_SINE, PATTERN_LISSAJOUS, PATTERN_SPIRAL = 0, 1, 2


@njit(cache=True)
def _sinusoid(
    row: np.ndarray, i: int, w: float, tau: float, p: np.ndarray, dp: np.ndarray, ddp: np.ndarray
) -> None:
    """DOF i of an oscillation row: A_i sin(w tau + phi_i) into p[i], its first and second time
    derivatives into dp[i], ddp[i] (w [rad/s], tau [s])."""
    A = row[OSC_AMPLITUDE + i]
    arg = w * tau + row[OSC_PHASE + i]
    sn, cs = math.sin(arg), math.cos(arg)
    p[i] = A * sn
    dp[i] = A * w * cs
    ddp[i] = -A * w * w * sn


@njit(cache=True)
def oscillation_offset(row: np.ndarray, o: np.ndarray, do: np.ndarray, ddo: np.ndarray) -> None:
    """Offset o(t) = E(t) P(tau) of one oscillation (6,) [m, rad] and its first and second time derivatives
    into ``o``, ``do``, ``ddo``, from a row of (OSC_COLUMNS,): E, dE/dt, d2E/dt2 (columns 0-2), tau [s],
    pattern code, omega = 2 pi f [rad/s], ratio, growth [1/s], axes a and b, frame (1 tool, 0 world),
    amplitude (6,) [m, rad] and phase (6,) [rad]. Patterns: sine A_i sin(omega tau + phi_i) on every DOF;
    lissajous A_a sin(omega tau + phi_a), A_b sin(ratio omega tau + phi_b); spiral radius A (1 + g tau),
    A_a (1 + g tau) cos(omega tau + phi_a), A_b (1 + g tau) sin(omega tau + phi_a)."""
    e, de, dde = row[OSC_ENVELOPE], row[OSC_ENVELOPE + 1], row[OSC_ENVELOPE + 2]
    tau = row[OSC_TAU]
    pattern = int(row[OSC_PATTERN])
    om = row[OSC_OMEGA]
    # the pattern P(tau) and its derivatives first, in the outputs, then times the envelope
    p, dp, ddp = o, do, ddo
    for i in range(6):
        p[i] = dp[i] = ddp[i] = 0.0
    if pattern == PATTERN_SINE:
        for i in range(6):
            _sinusoid(row, i, om, tau, p, dp, ddp)
    elif pattern == PATTERN_LISSAJOUS:
        _sinusoid(row, int(row[OSC_AXIS_A]), om, tau, p, dp, ddp)
        _sinusoid(row, int(row[OSC_AXIS_A + 1]), om * row[OSC_RATIO], tau, p, dp, ddp)
    else:
        growth = row[OSC_GROWTH]
        a = int(row[OSC_AXIS_A])
        g = 1.0 + growth * tau
        arg = om * tau + row[OSC_PHASE + a]
        c, sn = math.cos(arg), math.sin(arg)
        for k in range(2):
            # radius r = A g, angle arg: x = r cos, y = r sin (each axis with its own amplitude)
            i = int(row[OSC_AXIS_A + k])
            f, df = (c, -sn) if k == 0 else (sn, c)
            A = row[OSC_AMPLITUDE + i]
            p[i] = A * g * f
            dp[i] = A * (growth * f + g * om * df)
            ddp[i] = A * (2.0 * growth * om * df - g * om * om * f)
    for i in range(6):
        ddo[i] = dde * p[i] + 2.0 * de * dp[i] + e * ddp[i]
        do[i] = de * p[i] + e * dp[i]
        o[i] = e * p[i]


@njit(cache=True)
def compose_trajectory(
    p_base: np.ndarray,
    R_base: np.ndarray,
    subs: np.ndarray,
    oscs: np.ndarray,
    p: np.ndarray,
    R: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
) -> None:
    """x0 = base (+) submovements (+) oscillations into (p, R, twist, accel), LOCAL_WORLD_ALIGNED.

    ``subs`` (m, 9), in start-time order: s, ds/dt, d2s/dt2 of the profile, displacement D (3,) [m] and
    rotation omega (3,) [rad] in world axes; x0 += s D, R = exp(s omega) R. ``oscs`` (k, OSC_COLUMNS), rows
    of :func:`oscillation_offset`: the offset o is in tool axes (those of the base and submovements, and
    their motion, whatever other oscillations add) or world axes (OSC_FRAME); p += o_lin,
    R = exp(o_rot) R in row order. Twist and acceleration are exact.
    """
    # accumulated in the outputs: x0 of the base, then each submovement and oscillation on top
    p[:] = p_base
    R[:, :] = R_base
    v, w = twist[:3], twist[3:]
    a, alpha = accel[:3], accel[3:]
    for j in range(6):
        twist[j] = accel[j] = 0.0
    E = np.empty((3, 3))
    RR = np.empty((3, 3))  # E R before it is copied into R
    Jl = np.empty((3, 3))
    vec = np.empty((6, 3))  # 3-vector scratch
    for i in range(subs.shape[0]):
        s, ds, dds = subs[i, 0], subs[i, 1], subs[i, 2]
        if s == 0.0 and ds == 0.0:
            continue
        D = subs[i, 3:6]
        rot = subs[i, 6:9]
        for j in range(3):
            p[j] += s * D[j]
            v[j] += ds * D[j]
            a[j] += dds * D[j]
        # left-multiplying by E = exp(s omega): the previous angular velocity is rotated, the new one adds
        _exp3_into(s * rot[0], s * rot[1], s * rot[2], E)
        _mm_into(E, R, RR)
        R[:, :] = RR
        w_prev, E_alpha = vec[0], vec[1]
        _mv_into(E, w, w_prev)
        _mv_into(E, alpha, E_alpha)
        c = _cross3(ds * rot[0], ds * rot[1], ds * rot[2], w_prev[0], w_prev[1], w_prev[2])
        for j in range(3):
            alpha[j] = E_alpha[j] + c[j] + dds * rot[j]
            w[j] = w_prev[j] + ds * rot[j]
    o = np.empty(6)
    do = np.empty(6)
    ddo = np.empty(6)
    # tool axes of the oscillations: x0 of the base and submovements, turning at (w_sub, alpha_sub)
    R_sub, w_sub, alpha_sub = R.copy(), w.copy(), alpha.copy()
    for i in range(oscs.shape[0]):
        oscillation_offset(oscs[i], o, do, ddo)
        if oscs[i, OSC_FRAME] != 0.0:
            # tool-frame offset: express it (and its derivatives) in world axes
            ow, dow, ddow = vec[0], vec[1], vec[2]
            for b in range(2):
                sl = slice(3 * b, 3 * b + 3)
                _mv_into(R_sub, o[sl], ow)
                _mv_into(R_sub, do[sl], dow)
                _mv_into(R_sub, ddo[sl], ddow)
                c1 = _cross3(w_sub[0], w_sub[1], w_sub[2], dow[0], dow[1], dow[2])
                c2 = _cross3(alpha_sub[0], alpha_sub[1], alpha_sub[2], ow[0], ow[1], ow[2])
                c3 = _cross3(w_sub[0], w_sub[1], w_sub[2], ow[0], ow[1], ow[2])
                c4 = _cross3(w_sub[0], w_sub[1], w_sub[2], c3[0], c3[1], c3[2])
                for j in range(3):
                    o[3 * b + j] = ow[j]
                    do[3 * b + j] = dow[j] + c3[j]
                    ddo[3 * b + j] = ddow[j] + 2.0 * c1[j] + c2[j] + c4[j]
        o_rot, do_rot, ddo_rot = o[3:], do[3:], ddo[3:]
        _exp3_into(o_rot[0], o_rot[1], o_rot[2], E)
        _left_jacobian_into(o_rot, Jl)
        w_osc, w_rot, Jl_ddo, rate, E_alpha = vec[0], vec[1], vec[2], vec[3], vec[4]
        _mv_into(Jl, do_rot, w_osc)
        _mv_into(E, w, w_rot)
        _mm_into(E, R, RR)
        R[:, :] = RR
        _mv_into(Jl, ddo_rot, Jl_ddo)
        _left_jacobian_rate_into(o_rot, do_rot, rate)
        _mv_into(E, alpha, E_alpha)
        c = _cross3(w_osc[0], w_osc[1], w_osc[2], w_rot[0], w_rot[1], w_rot[2])
        for j in range(3):
            p[j] += o[j]
            alpha[j] = Jl_ddo[j] + rate[j] + E_alpha[j] + c[j]
            a[j] += ddo[j]
            v[j] += do[j]
            w[j] = w_osc[j] + w_rot[j]


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def law_step(
    J: np.ndarray,
    g: np.ndarray,
    nle: np.ndarray,
    M: np.ndarray,
    Minv: np.ndarray,
    Lambda: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    p: np.ndarray,
    R: np.ndarray,
    p0: np.ndarray,
    R0: np.ndarray,
    twist0: np.ndarray,
    impedance_mode: int,
    stiffness: np.ndarray,
    damping_ratio: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    config: np.ndarray,
    switches: np.ndarray,
    q_nullspace: np.ndarray,
    tau_prev: np.ndarray,
    has_prev: bool,
    tau: np.ndarray,
    F: np.ndarray,
    e: np.ndarray,
) -> tuple[int, float]:
    """One evaluation of the law at the TCP pose (p, R) and x0 = (p0, R0, twist0): pose error into ``e``,
    wrench into ``F``, torque into ``tau``; returns (flag bits, stored energy [J]).

    ``impedance_mode``: 0 = one diagonal impedance in x0 axes (``stiffness``, ``damping_ratio``), 1 = the
    same in world axes, 2 = world-axes matrices ``K``, ``D`` given (overwritten in modes 0 and 1).
    ``config`` (7, n): force_high (first 6 entries of row 0), rate_step, lower and upper margins,
    null-space stiffness, torque limit, and in row 6 [null-space damping ratio, joint-limit stiffness].
    ``switches`` (5,) bool: force limit on, compensate Coriolis, compensate gravity, null space on,
    joint-limit avoidance on. ``has_prev``: ``tau_prev`` holds the last torque (for the rate limit).
    """
    G = np.empty((3, 3))
    pose_error(p0, R0, p, R, e, G)
    te = np.empty(6)
    for r in range(6):
        s = twist0[r]
        for j in range(q.shape[0]):
            s -= J[r, j] * dq[j]
        te[r] = s
    if impedance_mode < 2:
        diagonal_matrices(stiffness, damping_ratio, R0, Lambda, impedance_mode == 0, K, D)
    energy = impedance_wrench(K, D, e, G, te, F)
    flags = law_torque(
        J, g, nle, M, Minv, Lambda, q, dq, F, R0,
        switches[0], config[0], switches[1], switches[2],
        switches[3], q_nullspace, config[4], config[6, 0],
        switches[4], config[2], config[3], config[6, 1],
        tau_prev, has_prev, config[1], config[5], tau,
    )  # fmt: skip
    return flags, energy


@njit(cache=True)
def momentum_observer(
    M: np.ndarray,
    ctdq: np.ndarray,
    g: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    dt: float,
    gain: float,
    p0: np.ndarray,
    integral: np.ndarray,
    tau_ext_prev: np.ndarray,
    tau_ext: np.ndarray,
) -> None:
    """One step of r = K_O (M dq - integral(tau - g + C^T dq + r) dt - p0), ``ctdq`` = C(q, dq)^T dq:
    ``integral`` is advanced in place with the previous residual ``tau_ext_prev`` (explicit Euler), the new
    residual goes into ``tau_ext``."""
    n = dq.shape[0]
    for i in range(n):
        mom = 0.0
        for j in range(n):
            mom += M[i, j] * dq[j]
        integral[i] += (tau[i] - g[i] + ctdq[i] + tau_ext_prev[i]) * dt
        tau_ext[i] = gain * (mom - integral[i] - p0[i])


@njit(cache=True)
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
    dq: np.ndarray,
    tau: np.ndarray,
    dt: float,
    gain: float,
    p0: np.ndarray,
    integral: np.ndarray,
    tau_ext_prev: np.ndarray,
    tau_ext: np.ndarray,
    J: np.ndarray,
    damping2: float,
    alpha: float,
    wrench: np.ndarray,
) -> int:
    """:func:`momentum_observer`, then the filtered wrench of :func:`damped_wrench` and :func:`low_pass`
    into ``wrench``. Returns 0; 1 if ``tau`` is not finite (nothing changed); 2 if the pseudo-inverse is
    singular (observer advanced, ``wrench`` unchanged: the caller solves it another way)."""
    if not _finite(tau):
        return 1
    momentum_observer(M, ctdq, g, dq, tau, dt, gain, p0, integral, tau_ext_prev, tau_ext)
    raw = np.empty(6)
    if not damped_wrench(J, tau_ext, damping2, raw):
        return 2
    low_pass(raw, alpha, wrench)
    return 0


@njit(cache=True)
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


@njit(cache=True)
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
    p_base: np.ndarray,
    R_base: np.ndarray,
    subs: np.ndarray,
    oscs: np.ndarray,
    p0: np.ndarray,
    R0: np.ndarray,
    twist0: np.ndarray,
    accel0: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    parents: np.ndarray,
    frames: np.ndarray,
    axes: np.ndarray,
    inertias: np.ndarray,
    gravity: np.ndarray,
    armature: np.ndarray,
    reg: float,
    p: np.ndarray,
    R: np.ndarray,
    J: np.ndarray,
    M: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    ctdq: np.ndarray,
    Minv: np.ndarray,
    Lambda: np.ndarray,
    stiffness: np.ndarray,
    damping_ratio: np.ndarray,
    tool_frame: bool,
    config: np.ndarray,
    switches: np.ndarray,
    q_nullspace: np.ndarray,
    tau_prev: np.ndarray,
    has_prev: bool,
    limits: np.ndarray,
    tau: np.ndarray,
    F: np.ndarray,
    e: np.ndarray,
    twist: np.ndarray,
) -> tuple[int, int, float, int, float, bool]:
    """One controller step in one call: x0 by :func:`compose_trajectory` into (p0, R0, twist0, accel0), the
    model state at (q, dq) by :func:`model_terms`, the law (:func:`law_step`, one diagonal impedance in x0
    axes if ``tool_frame`` else world axes) and :func:`motion_checks`.

    Returns (status, flags, energy, DOF, deviation, speed exceeded). Status 1 and 2 are
    :func:`model_terms`' and stop after it; 3: x0 is not finite, the law is not run; 4: q or dq is not
    finite, nothing is run."""
    if not (_finite(q) and _finite(dq)):
        return 4, 0, 0.0, -1, 0.0, False
    compose_trajectory(p_base, R_base, subs, oscs, p0, R0, twist0, accel0)
    status = model_terms(
        q, dq, parents, frames, axes, inertias, gravity, armature, reg, p, R, J, M, nle, g, ctdq, Minv, Lambda
    )
    if status != 0:
        return status, 0, 0.0, -1, 0.0, False
    if not (_finite(p0) and _finite(R0) and _finite(twist0)):
        return 3, 0, 0.0, -1, 0.0, False
    K = np.empty((6, 6))
    D = np.empty((6, 6))
    flags, energy = law_step(
        J, g, nle, M, Minv, Lambda, q, dq, p, R, p0, R0, twist0, 0 if tool_frame else 1, stiffness,
        damping_ratio, K, D, config, switches, q_nullspace, tau_prev, has_prev, tau, F, e,
    )  # fmt: skip
    dof, dev, fast = motion_checks(J, dq, e, R0, limits, twist)
    return 0, flags, energy, dof, dev, fast
