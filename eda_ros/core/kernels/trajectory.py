"""Trajectory kernels: x0 = base (+) submovements (+) oscillations, with exact twist and acceleration."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .codes import PATTERN_LISSAJOUS, PATTERN_SINE
from .linalg import cross3, mm_into, mv_into
from .so3 import exp3_into, left_jacobian_into, left_jacobian_rate_into

#: What :func:`compose_trajectory` composes x0 from at one instant (a plain tuple, built at every step):
#: base position p_base (3,) [m] and orientation R_base (3, 3), submovement rows (m, 9), oscillation rows
#: (k, OSC_COLUMNS)
TrajectoryRows = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass
class TrajectoryPoint:
    """x0 at one instant, world frame: position p (3,) [m], orientation R (3, 3), twist (6,) [m/s, rad/s],
    acceleration (6,) [m/s^2, rad/s^2]; twists are LOCAL_WORLD_ALIGNED (at x0, world axes). The kernels
    write into its arrays (:meth:`buffers`). A dataclass: created at every step, faster than a NamedTuple."""

    p: np.ndarray
    R: np.ndarray
    twist: np.ndarray
    accel: np.ndarray

    def buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(p, R, twist, accel) as a plain tuple."""
        return self.p, self.R, self.twist, self.accel


# Oscillation rows of compose_trajectory / oscillation_offset: the envelope at t and the time since the
# start, then the oscillation's constant parameters (Oscillation.kernel_row builds them).
OSC_ENVELOPE = 0  # 3 columns: E, dE/dt [1/s], d2E/dt2 [1/s^2]
OSC_TAU = 3  # [s] since the start
OSC_PATTERN = 4  # codes.PATTERN_* code
OSC_OMEGA = 5  # [rad/s]
OSC_RATIO = 6
OSC_GROWTH = 7  # [1/s]
OSC_AXIS_A = 8  # OSC_AXIS_A + 1: axis b
OSC_FRAME = 10  # 1 tool, 0 world
OSC_AMPLITUDE = 11  # 6 columns [m, rad]
OSC_PHASE = 17  # 6 columns [rad]
OSC_COLUMNS = 23


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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
        exp3_into(s * rot[0], s * rot[1], s * rot[2], E)
        mm_into(E, R, RR)
        R[:, :] = RR
        w_prev, E_alpha = vec[0], vec[1]
        mv_into(E, w, w_prev)
        mv_into(E, alpha, E_alpha)
        c = cross3(ds * rot[0], ds * rot[1], ds * rot[2], w_prev[0], w_prev[1], w_prev[2])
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
                mv_into(R_sub, o[sl], ow)
                mv_into(R_sub, do[sl], dow)
                mv_into(R_sub, ddo[sl], ddow)
                c1 = cross3(w_sub[0], w_sub[1], w_sub[2], dow[0], dow[1], dow[2])
                c2 = cross3(alpha_sub[0], alpha_sub[1], alpha_sub[2], ow[0], ow[1], ow[2])
                c3 = cross3(w_sub[0], w_sub[1], w_sub[2], ow[0], ow[1], ow[2])
                c4 = cross3(w_sub[0], w_sub[1], w_sub[2], c3[0], c3[1], c3[2])
                for j in range(3):
                    o[3 * b + j] = ow[j]
                    do[3 * b + j] = dow[j] + c3[j]
                    ddo[3 * b + j] = ddow[j] + 2.0 * c1[j] + c2[j] + c4[j]
        o_rot, do_rot, ddo_rot = o[3:], do[3:], ddo[3:]
        exp3_into(o_rot[0], o_rot[1], o_rot[2], E)
        left_jacobian_into(o_rot, Jl)
        w_osc, w_rot, Jl_ddo, rate, E_alpha = vec[0], vec[1], vec[2], vec[3], vec[4]
        mv_into(Jl, do_rot, w_osc)
        mv_into(E, w, w_rot)
        mm_into(E, R, RR)
        R[:, :] = RR
        mv_into(Jl, ddo_rot, Jl_ddo)
        left_jacobian_rate_into(o_rot, do_rot, rate)
        mv_into(E, alpha, E_alpha)
        c = cross3(w_osc[0], w_osc[1], w_osc[2], w_rot[0], w_rot[1], w_rot[2])
        for j in range(3):
            p[j] += o[j]
            alpha[j] = Jl_ddo[j] + rate[j] + E_alpha[j] + c[j]
            a[j] += ddo[j]
            v[j] += do[j]
            w[j] = w_osc[j] + w_rot[j]
