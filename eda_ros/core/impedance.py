"""Mechanical impedances Z of the Norton network: Cartesian and joint (null-space) springs and dampers.

Cartesian 6-vectors are ``[x, y, z, rx, ry, rz]``; wrenches and twists are LOCAL_WORLD_ALIGNED (at the
TCP, world axes). The pose error is ``e = [p0 - p, log(R0 R^T)]`` [m, rad] and the stored potential is
``V = 1/2 e^T K e`` [J], K in world axes. The spring wrench ``[f, G m]`` with ``[f, m] = K e`` (see
:class:`PoseError`) is the exact negative gradient of V with respect to the TCP pose, so tau = J^T F is
conservative. Every term reduces to world-axes matrices (K, D); the arithmetic is in
:mod:`eda_ros.core.kernels.impedance`.

Damping from a damping ratio (the way KUKA interprets its dimensionless damping): in the stiffness
frame, ``D_ii = 2 xi_i sqrt(K_ii Lambda_ii)`` with Lambda the task-space inertia
``(J M^-1 J^T)^-1`` at the current configuration. Documented range of xi: [0, 2] (KUKA accepts 0.1-1.0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .kernels import impedance as compiled
from .validation import array_in_range, in_range, non_negative_array, one_of, spd_matrix

DAMPING_RATIO_RANGE = (0.0, 2.0)
STIFFNESS_FRAMES = ("tool", "world")
MAX_TRANSLATIONAL_STIFFNESS = 20000.0  # [N/m], iiwa's Cartesian impedance accepts up to 5000
MAX_ROTATIONAL_STIFFNESS = 2000.0  # [Nm/rad], iiwa's accepts up to 300

Mat6 = NDArray[np.float64]
Vec6 = NDArray[np.float64]



@dataclass
class PoseError:
    """e = [p0 - p, log(R0 R^T)] (6,) [m, rad] in world axes, and G = Jlog3(R0 R^T)^T (3, 3), the map that
    turns the rotational spring moment K e into the exact negative gradient of V."""

    e: Vec6
    G: NDArray[np.float64]


def pose_error(
    p0: NDArray[np.float64], R0: NDArray[np.float64], p: NDArray[np.float64], R: NDArray[np.float64]
) -> PoseError:
    """The pose error of the TCP (p, R) with respect to x0 (p0, R0)."""
    err = PoseError(np.empty(6), np.empty((3, 3)))
    compiled.pose_error(p0, R0, p, R, err.e, err.G)
    return err


def potential_energy(K: Mat6, e: Vec6) -> float:
    """V = 1/2 e^T K e [J]."""
    return 0.5 * float(e @ K @ e)


def _frame_adjoint(R: NDArray[np.float64]) -> Mat6:
    A = np.zeros((6, 6))
    A[:3, :3] = R
    A[3:, 3:] = R
    return A


def wrench_from_matrices(
    K: Mat6, D: Mat6, err: PoseError, twist_error: Vec6
) -> tuple[Vec6, float]:
    """(F, V) of world-axes (K, D): the gradient-exact spring wrench + D twist_error [N, Nm], and V [J]."""
    F = np.empty(6)
    V = compiled.impedance_wrench(K, D, err.e, err.G, twist_error, F)
    return F, V


@dataclass(frozen=True)
class CartesianImpedance:
    """One Cartesian spring-damper of the network.

    Args:
        stiffness: diagonal, shape (6,) [N/m x3, Nm/rad x3] in ``frame`` axes.
        damping_ratio: shape (6,), each in DAMPING_RATIO_RANGE.
        stiffness_matrix: optional full (6, 6) symmetric PSD stiffness (overrides ``stiffness``).
        damping_matrix: optional full (6, 6) symmetric PSD damping [Ns/m, Nms/rad] (overrides the ratio).
        frame: ``tool`` (axes of x0, as KUKA's tool-frame impedance) or ``world``.
    """

    stiffness: NDArray[np.float64]
    damping_ratio: NDArray[np.float64] = field(default_factory=lambda: np.full(6, 0.7))
    stiffness_matrix: NDArray[np.float64] | None = None
    damping_matrix: NDArray[np.float64] | None = None
    frame: str = "tool"

    def __post_init__(self) -> None:
        k = non_negative_array("impedance.stiffness", self.stiffness, (6,))
        limits = np.array([MAX_TRANSLATIONAL_STIFFNESS] * 3 + [MAX_ROTATIONAL_STIFFNESS] * 3)
        over = np.flatnonzero(k > limits)
        if over.size:
            i = int(over[0])
            raise ValueError(f"impedance.stiffness[{i}]: must be <= {limits[i]}, got {k[i]}")
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(
            self,
            "damping_ratio",
            array_in_range("impedance.damping_ratio", self.damping_ratio, (6,), *DAMPING_RATIO_RANGE),
        )
        if self.stiffness_matrix is not None:
            object.__setattr__(
                self, "stiffness_matrix", spd_matrix("impedance.stiffness_matrix", self.stiffness_matrix, 6)
            )
        if self.damping_matrix is not None:
            object.__setattr__(
                self, "damping_matrix", spd_matrix("impedance.damping_matrix", self.damping_matrix, 6)
            )
        object.__setattr__(self, "frame", one_of("impedance.frame", self.frame, STIFFNESS_FRAMES))

    @property
    def is_diagonal(self) -> bool:
        """True without full stiffness or damping matrices (stiffness and damping ratio per DOF)."""
        return self.stiffness_matrix is None and self.damping_matrix is None

    @property
    def K_frame(self) -> Mat6:
        """Stiffness (6, 6) in its own frame."""
        return self.stiffness_matrix if self.stiffness_matrix is not None else np.diag(self.stiffness)

    def matrices(self, R0: NDArray[np.float64], Lambda: Mat6) -> tuple[Mat6, Mat6]:
        """(K, D) in world axes, given x0's orientation R0 and the task-space inertia Lambda (world axes)."""
        if self.is_diagonal:
            K, D = np.empty((6, 6)), np.empty((6, 6))
            compiled.diagonal_matrices(
                self.stiffness, self.damping_ratio, R0, Lambda, self.frame == "tool", K, D
            )
            return K, D
        K = self.K_frame
        if self.frame == "tool":
            A = _frame_adjoint(R0)
            K_w = A @ K @ A.T
            if self.damping_matrix is not None:
                return K_w, A @ self.damping_matrix @ A.T
            lam_f = np.einsum("ji,jk,ki->i", A, Lambda, A)
            return K_w, A @ np.diag(
                2.0 * self.damping_ratio * np.sqrt(np.diag(K) * np.maximum(lam_f, 0.0))
            ) @ A.T
        if self.damping_matrix is not None:
            return K, self.damping_matrix
        return K, np.diag(2.0 * self.damping_ratio * np.sqrt(np.diag(K) * np.maximum(np.diag(Lambda), 0.0)))

    def wrench(
        self, err: PoseError, twist_error: Vec6, R0: NDArray[np.float64], Lambda: Mat6
    ) -> tuple[Vec6, float]:
        """(F, V): wrench K e (gradient-exact) + D twist_error [N, Nm], world axes, and stored energy [J]."""
        return wrench_from_matrices(*self.matrices(R0, Lambda), err, twist_error)

    def __add__(self, other: CartesianImpedance | ImpedanceSum) -> ImpedanceSum:
        return ImpedanceSum((self,)) + other


@dataclass(frozen=True)
class ImpedanceSum:
    """Superposition Z = sum of Z_i: stiffness and damping matrices add (all share the same x0)."""

    terms: tuple[CartesianImpedance, ...]

    def matrices(self, R0: NDArray[np.float64], Lambda: Mat6) -> tuple[Mat6, Mat6]:
        """(K, D) in world axes: the sums of the terms' matrices."""
        K = np.zeros((6, 6))
        D = np.zeros((6, 6))
        for z in self.terms:
            k, d = z.matrices(R0, Lambda)
            K += k
            D += d
        return K, D

    def wrench(
        self, err: PoseError, twist_error: Vec6, R0: NDArray[np.float64], Lambda: Mat6
    ) -> tuple[Vec6, float]:
        """(F, V): the sums of the terms' wrenches [N, Nm] and energies [J] (F and V are linear in K, D)."""
        return wrench_from_matrices(*self.matrices(R0, Lambda), err, twist_error)

    def __add__(self, other: CartesianImpedance | ImpedanceSum) -> ImpedanceSum:
        more = other.terms if isinstance(other, ImpedanceSum) else (other,)
        return ImpedanceSum(self.terms + more)


def interpolate(a: CartesianImpedance, b: CartesianImpedance, s: float) -> CartesianImpedance:
    """The impedance a fraction s in [0, 1] of the way from a to b (stiffness and damping blend linearly).

    Used to blend a change over its transition time; frames must agree.
    """
    if a.frame != b.frame:
        raise ValueError(f"impedance.frame: cannot blend {a.frame!r} into {b.frame!r}")
    if s >= 1.0:
        return b
    s = max(0.0, s)
    full = a.stiffness_matrix is not None or b.stiffness_matrix is not None
    explicit_d = a.damping_matrix is not None or b.damping_matrix is not None
    return CartesianImpedance(
        stiffness=(1 - s) * a.stiffness + s * b.stiffness,
        damping_ratio=(1 - s) * a.damping_ratio + s * b.damping_ratio,
        stiffness_matrix=(1 - s) * a.K_frame + s * b.K_frame if full else None,
        damping_matrix=(1 - s) * _explicit_d(a) + s * _explicit_d(b) if explicit_d else None,
        frame=a.frame,
    )


def _explicit_d(z: CartesianImpedance) -> Mat6:
    if z.damping_matrix is None:
        raise ValueError(
            "impedance.damping_matrix: cannot blend an explicit damping matrix with a damping ratio"
        )
    return z.damping_matrix


@dataclass(frozen=True)
class JointImpedance:
    """Joint-space spring-damper towards a posture, used in the null space of the TCP task: the law adds
    tau0 = K (q_ref - q) - D dq [Nm] projected into that null space (``kernels.law.law_torque``).

    Args:
        stiffness: scalar or shape (n,) [Nm/rad].
        damping_ratio: scalar; D_i = 2 xi sqrt(K_i M_ii) [Nms/rad].
    """

    stiffness: NDArray[np.float64] | float
    damping_ratio: float = 0.7

    def __post_init__(self) -> None:
        k = np.asarray(self.stiffness, dtype=np.float64)
        if k.ndim > 1:
            raise ValueError(f"nullspace_stiffness: a scalar or a vector, got shape {k.shape}")
        object.__setattr__(self, "stiffness", non_negative_array("nullspace_stiffness", k, k.shape))
        object.__setattr__(
            self,
            "damping_ratio",
            in_range("nullspace_damping_ratio", self.damping_ratio, *DAMPING_RATIO_RANGE),
        )
