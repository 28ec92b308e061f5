"""Rigid-body terms of a fixed-base tree of 1-DoF joints in one compiled pass (Numba).

The law needs, at every step, the TCP pose and Jacobian, M(q), C(q, dq) dq + g(q), g(q) and, for the
momentum observer, C(q, dq)^T dq. Pinocchio computes each in its own call (four or five calls through its
Python bindings, about half the controller's cycle); this pass computes all of them at once on the same
model: :class:`RobotModel` reads the arrays below from its Pinocchio model once
(:func:`eda_ros.core.robot_model.rigid_body_params`), and test/test_rigid_body.py checks every output
against Pinocchio's own algorithms at random states.

Spatial vectors are [linear, angular] in world axes at the world origin (Pluecker coordinates, as
Featherstone's world-frame algorithms): a joint's motion axis S = [p x w, w] (revolute, unit axis w
through the point p) or [w, 0] (prismatic). With v_i the velocity of body i, S_dot_i = v_i x S_i, h_i its
momentum and H_i the summed momentum of body i and its descendants, (C^T dq)_i = S_dot_i . H_i (the
derivative of the kinetic energy with respect to q_i).

Layout of the model arrays (n joints, indices 0..n-1 in Pinocchio's order, parents before children):
- ``parents`` int64 (n + 1,): parent joint of each joint (-1 = the fixed base); the last entry is the joint
  that carries the TCP frame.
- ``frames`` (n + 1, 3, 4): [R | p] placement of each joint in its parent's frame at q = 0 [m]; the last
  entry is the TCP frame in its joint's frame.
- ``axes`` (n, 4): unit axis in the joint frame and 1.0 for a prismatic joint, 0.0 for a revolute one.
- ``inertias`` (n, 10): mass [kg], centre of mass (3,) [m] in the joint frame, rotational inertia about it
  (Ixx, Ixy, Ixz, Iyy, Iyz, Izz) [kg m^2] in the joint frame.
- ``gravity`` (3,) [m/s^2] in world axes; ``armature`` (n,) [kg m^2 or kg] added to M's diagonal.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .so3 import rodrigues_into

PRISMATIC = 1.0  # axes[:, 3]


class RigidBody(NamedTuple):
    """The model arrays above, in the order of :func:`rigid_body_terms`' arguments."""

    parents: np.ndarray
    frames: np.ndarray
    axes: np.ndarray
    inertias: np.ndarray
    gravity: np.ndarray
    armature: np.ndarray


def rigid_body_record(body: RigidBody) -> np.ndarray:
    """``body`` as a structured array of one record with the same fields, as ``model.model_terms`` takes it
    (one argument that Numba types on its fast path, not six arrays at every call)."""
    n = body.armature.shape[0]
    dtype = np.dtype(
        [
            ("parents", np.int64, (n + 1,)),
            ("frames", np.float64, (n + 1, 3, 4)),
            ("axes", np.float64, (n, 4)),
            ("inertias", np.float64, (n, 10)),
            ("gravity", np.float64, (3,)),
            ("armature", np.float64, (n,)),
        ],
        align=True,
    )
    record = np.zeros(1, dtype=dtype)
    for name in RigidBody._fields:
        record[0][name] = getattr(body, name)
    return record


@njit(cache=True, inline="always")
def _motion_cross(v: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
    """out = v x s for spatial motion vectors [linear, angular] (6,)."""
    out[0] = v[4] * s[2] - v[5] * s[1] + v[1] * s[5] - v[2] * s[4]
    out[1] = v[5] * s[0] - v[3] * s[2] + v[2] * s[3] - v[0] * s[5]
    out[2] = v[3] * s[1] - v[4] * s[0] + v[0] * s[4] - v[1] * s[3]
    out[3] = v[4] * s[5] - v[5] * s[4]
    out[4] = v[5] * s[3] - v[3] * s[5]
    out[5] = v[3] * s[4] - v[4] * s[3]


@njit(cache=True, inline="always")
def _force_cross(v: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:
    """out += v x* f for a motion vector v and a force vector f [force, moment] (6,)."""
    out[0] += v[4] * f[2] - v[5] * f[1]
    out[1] += v[5] * f[0] - v[3] * f[2]
    out[2] += v[3] * f[1] - v[4] * f[0]
    out[3] += v[4] * f[5] - v[5] * f[4] + v[1] * f[2] - v[2] * f[1]
    out[4] += v[5] * f[3] - v[3] * f[5] + v[2] * f[0] - v[0] * f[2]
    out[5] += v[3] * f[4] - v[4] * f[3] + v[0] * f[1] - v[1] * f[0]


@njit(cache=True, inline="always")
def _inertia_apply(m: float, h: np.ndarray, Ib: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = I x for the spatial inertia I at the world origin given by mass ``m`` [kg], first moment
    ``h`` = m c (3,) [kg m] and rotational inertia about the origin ``Ib`` (3, 3) [kg m^2], world axes:
    I = [[m E, -[h]x], [[h]x, Ib]]."""
    out[0] = m * x[0] - (h[1] * x[5] - h[2] * x[4])
    out[1] = m * x[1] - (h[2] * x[3] - h[0] * x[5])
    out[2] = m * x[2] - (h[0] * x[4] - h[1] * x[3])
    for r in range(3):
        out[3 + r] = Ib[r, 0] * x[3] + Ib[r, 1] * x[4] + Ib[r, 2] * x[5]
    out[3] += h[1] * x[2] - h[2] * x[1]
    out[4] += h[2] * x[0] - h[0] * x[2]
    out[5] += h[0] * x[1] - h[1] * x[0]


@njit(cache=True, inline="always")
def _place(R_par: np.ndarray, p_par: np.ndarray, frame: np.ndarray, R: np.ndarray, p: np.ndarray) -> None:
    """(R, p) = (R_par, p_par) * frame, with ``frame`` = [R_f | p_f] (3, 4)."""
    for r in range(3):
        s = p_par[r]
        for k in range(3):
            s += R_par[r, k] * frame[k, 3]
            R[r, k] = R_par[r, 0] * frame[0, k] + R_par[r, 1] * frame[1, k] + R_par[r, 2] * frame[2, k]
        p[r] = s


@njit(cache=True, inline="always")
def rigid_body_terms(
    q: np.ndarray,
    dq: np.ndarray,
    parents: np.ndarray,
    frames: np.ndarray,
    axes: np.ndarray,
    inertias: np.ndarray,
    gravity: np.ndarray,
    armature: np.ndarray,
    p: np.ndarray,
    R: np.ndarray,
    J: np.ndarray,
    M: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    ct: np.ndarray,
) -> None:
    """At (q [rad or m], dq): TCP position ``p`` (3,) [m] and rotation ``R`` (3, 3) in world, its Jacobian
    ``J`` (6, n) LOCAL_WORLD_ALIGNED, M (n, n), nle = C dq + g (n,) [Nm], g (n,) [Nm] and ct = C^T dq (n,)
    [Nm], each written into its argument (model arrays: see the module docstring)."""
    n = q.shape[0]
    # scratch in one allocation: per joint 67 values, then 72 more
    buf = np.empty(67 * n + 72)
    Rw = buf[: 9 * n].reshape((n, 3, 3))  # joint frames in world
    pw = buf[9 * n : 12 * n].reshape((n, 3))
    S = buf[12 * n : 18 * n].reshape((n, 6))
    S_dot = buf[18 * n : 24 * n].reshape((n, 6))
    v = buf[24 * n : 30 * n].reshape((n, 6))
    a = buf[30 * n : 36 * n].reshape((n, 6))  # bias acceleration (ddq = 0), gravity included
    f = buf[36 * n : 42 * n].reshape((n, 6))  # bias force of body i, then summed over its subtree
    fg = buf[42 * n : 48 * n].reshape((n, 6))  # gravity force, likewise
    h = buf[48 * n : 54 * n].reshape((n, 6))  # momentum, likewise
    # spatial inertia (mass, first moment, rotational inertia about the world origin), likewise summed
    # over the subtree (composite inertia)
    mass = buf[54 * n : 55 * n]
    hc = buf[55 * n : 58 * n].reshape((n, 3))
    Ib = buf[58 * n : 67 * n].reshape((n, 3, 3))
    o = 67 * n
    a_base = buf[o : o + 6]
    zero6 = buf[o + 6 : o + 12]
    zero3 = buf[o + 12 : o + 15]
    c = buf[o + 15 : o + 18]
    w = buf[o + 18 : o + 21]
    F = buf[o + 21 : o + 27]
    eye3 = buf[o + 27 : o + 36].reshape((3, 3))
    A = buf[o + 36 : o + 45].reshape((3, 3))
    Rq = buf[o + 45 : o + 54].reshape((3, 3))
    RI = buf[o + 54 : o + 63].reshape((3, 3))
    Iw = buf[o + 63 : o + 72].reshape((3, 3))
    for r in range(6):
        a_base[r] = -gravity[r] if r < 3 else 0.0  # gravity as an upward acceleration of the base
        zero6[r] = 0.0
    for r in range(3):
        zero3[r] = 0.0
        for k in range(3):
            eye3[r, k] = 1.0 if r == k else 0.0
    for i in range(n):
        par = parents[i]
        Rp = eye3 if par < 0 else Rw[par]
        pp = zero3 if par < 0 else pw[par]
        vp = zero6 if par < 0 else v[par]
        ap = a_base if par < 0 else a[par]
        _place(Rp, pp, frames[i], A, pw[i])
        for r in range(3):
            w[r] = A[r, 0] * axes[i, 0] + A[r, 1] * axes[i, 1] + A[r, 2] * axes[i, 2]
        if axes[i, 3] == PRISMATIC:
            Rw[i] = A
            for r in range(3):
                pw[i, r] += w[r] * q[i]
                S[i, r] = w[r]
                S[i, 3 + r] = 0.0
        else:
            # exp([axis]x q): Rodrigues with a = sin q, b = 1 - cos q for a unit axis
            rodrigues_into(
                axes[i, 0], axes[i, 1], axes[i, 2], math.sin(q[i]), 1.0 - math.cos(q[i]), Rq
            )
            for r in range(3):
                for k in range(3):
                    Rw[i, r, k] = A[r, 0] * Rq[0, k] + A[r, 1] * Rq[1, k] + A[r, 2] * Rq[2, k]
            S[i, 0] = pw[i, 1] * w[2] - pw[i, 2] * w[1]
            S[i, 1] = pw[i, 2] * w[0] - pw[i, 0] * w[2]
            S[i, 2] = pw[i, 0] * w[1] - pw[i, 1] * w[0]
            S[i, 3], S[i, 4], S[i, 5] = w[0], w[1], w[2]
        for r in range(6):
            v[i, r] = vp[r] + S[i, r] * dq[i]
        _motion_cross(v[i], S[i], S_dot[i])
        for r in range(6):
            a[i, r] = ap[r] + S_dot[i, r] * dq[i]
        # the body's inertia at the world origin: centre of mass and rotational inertia in world axes
        body = inertias[i]
        Ri = Rw[i]
        for r in range(3):
            c[r] = pw[i, r] + Ri[r, 0] * body[1] + Ri[r, 1] * body[2] + Ri[r, 2] * body[3]
            # R I_local, I_local = [[4, 5, 6], [5, 7, 8], [6, 8, 9]] of body
            RI[r, 0] = Ri[r, 0] * body[4] + Ri[r, 1] * body[5] + Ri[r, 2] * body[6]
            RI[r, 1] = Ri[r, 0] * body[5] + Ri[r, 1] * body[7] + Ri[r, 2] * body[8]
            RI[r, 2] = Ri[r, 0] * body[6] + Ri[r, 1] * body[8] + Ri[r, 2] * body[9]
        for r in range(3):
            for k in range(3):
                Iw[r, k] = RI[r, 0] * Ri[k, 0] + RI[r, 1] * Ri[k, 1] + RI[r, 2] * Ri[k, 2]
        m = body[0]
        cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        mass[i] = m
        for r in range(3):
            hc[i, r] = m * c[r]
            for k in range(3):
                Ib[i, r, k] = Iw[r, k] - m * c[r] * c[k]
            Ib[i, r, r] += m * cc
        _inertia_apply(m, hc[i], Ib[i], v[i], h[i])
        _inertia_apply(m, hc[i], Ib[i], a[i], f[i])
        _force_cross(v[i], h[i], f[i])
        _inertia_apply(m, hc[i], Ib[i], a_base, fg[i])
    for r in range(n):
        for k in range(n):
            M[r, k] = 0.0
    for i in range(n - 1, -1, -1):  # children have larger indices: body i's subtree sums are complete
        sf = sg = sc = 0.0
        for r in range(6):
            sf += S[i, r] * f[i, r]
            sg += S[i, r] * fg[i, r]
            sc += S_dot[i, r] * h[i, r]
        nle[i], g[i], ct[i] = sf, sg, sc
        _inertia_apply(mass[i], hc[i], Ib[i], S[i], F)
        j = i
        while j >= 0:
            s = 0.0
            for r in range(6):
                s += S[j, r] * F[r]
            M[j, i] = s
            M[i, j] = s
            j = parents[j]
        M[i, i] += armature[i]
        par = parents[i]
        if par >= 0:
            for r in range(6):
                f[par, r] += f[i, r]
                fg[par, r] += fg[i, r]
                h[par, r] += h[i, r]
            mass[par] += mass[i]
            for r in range(3):
                hc[par, r] += hc[i, r]
                for k in range(3):
                    Ib[par, r, k] += Ib[i, r, k]
    par = parents[n]
    _place(Rw[par], pw[par], frames[n], R, p)
    for r in range(6):
        for k in range(n):
            J[r, k] = 0.0
    col = par
    while col >= 0:
        J[0, col] = S[col, 0] + S[col, 4] * p[2] - S[col, 5] * p[1]
        J[1, col] = S[col, 1] + S[col, 5] * p[0] - S[col, 3] * p[2]
        J[2, col] = S[col, 2] + S[col, 3] * p[1] - S[col, 4] * p[0]
        J[3, col] = S[col, 3]
        J[4, col] = S[col, 4]
        J[5, col] = S[col, 5]
        col = parents[col]
