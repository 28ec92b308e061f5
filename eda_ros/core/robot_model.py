"""Robot model: a thin Pinocchio wrapper over one URDF, with a configurable TCP frame.

Free functions take (model, data, ...) in Pinocchio style; :class:`RobotModel` bundles them for the
control loop and returns a :class:`RobotState` with everything the law needs in one pass.
Jacobians are LOCAL_WORLD_ALIGNED: rows [v_tcp (world axes), omega (world axes)].
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import _kernels
from .validation import finite_array

DEFAULT_TCP_FRAME = "peg_tip"
LAMBDA_REGULARISATION = 1e-6  # added to J M^-1 J^T before inversion, [1/kg] / [1/(kg m^2)]
_REG6 = LAMBDA_REGULARISATION * np.eye(6)
_REG6.setflags(write=False)


def default_urdf_path() -> Path:
    """The iiwa 14 URDF shipped with eda_ros (also loaded by sim_bridge)."""
    return Path(str(resources.files("eda_ros") / "resources" / "urdf" / "iiwa14.urdf"))


def frame_pose(model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int) -> pin.SE3:
    """oMf: pose of frame ``frame_id`` in the world at configuration q."""
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[frame_id].copy()


def frame_jacobian(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int
) -> NDArray[np.float64]:
    """J (6, nv) of frame ``frame_id``, LOCAL_WORLD_ALIGNED."""
    return pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)


class RawTerms(NamedTuple):
    """Pinocchio's outputs at one (q, dq), in the argument order of ``_kernels.model_terms``: J (6, n)
    LOCAL_WORLD_ALIGNED, M (n, n), nle (n,) [Nm], g (n,) [Nm], TCP position (3,) [m] and rotation (3, 3)."""

    J: NDArray[np.float64]
    M: NDArray[np.float64]
    nle: NDArray[np.float64]
    g: NDArray[np.float64]
    p: NDArray[np.float64]
    R: NDArray[np.float64]


@dataclass
class RobotState:
    """Model quantities at (q, dq). Shapes: n = number of joints.

    p (3,) [m] and R (3, 3): TCP pose in world (oMtcp); J (6, n) LOCAL_WORLD_ALIGNED; g (n,) gravity
    torque [Nm]; nle (n,) = C(q, dq) dq + g [Nm]; M, Minv (n, n); Lambda (6, 6) task-space inertia.
    """

    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    p: NDArray[np.float64]
    R: NDArray[np.float64]
    J: NDArray[np.float64]
    g: NDArray[np.float64]
    nle: NDArray[np.float64]
    M: NDArray[np.float64]
    Minv: NDArray[np.float64]
    Lambda: NDArray[np.float64]

    @property
    def twist(self) -> NDArray[np.float64]:
        """TCP twist J dq, shape (6,) [m/s, rad/s]."""
        return self.J @ self.dq


class RobotModel:
    """A fixed-base serial robot with a TCP frame.

    Args:
        model: Pinocchio model.
        tcp_frame: name of the TCP frame in the URDF.
        tcp_offset: optional extra fixed transform from that frame to the TCP (a new frame ``tcp`` is added).
    """

    def __init__(
        self, model: pin.Model, tcp_frame: str = DEFAULT_TCP_FRAME, tcp_offset: pin.SE3 | None = None
    ) -> None:
        if not model.existFrame(tcp_frame):
            names = ", ".join(f.name for f in model.frames)
            raise ValueError(f"tcp_frame: {tcp_frame!r} is not a frame of the model (frames: {names})")
        if model.nq != model.nv:
            raise ValueError("model: only revolute/prismatic joints are supported (nq must equal nv)")
        fid = model.getFrameId(tcp_frame)
        if tcp_offset is not None:
            parent = model.frames[fid]
            fid = model.addFrame(
                pin.Frame(
                    "tcp", parent.parentJoint, fid, parent.placement * tcp_offset, pin.FrameType.OP_FRAME
                )
            )
        self.model = model
        self.data = model.createData()
        self.tcp_id = fid
        self.n = model.nv
        self.joint_names = [model.names[i] for i in range(1, model.njoints)]
        self.effort_limit = np.array(model.effortLimit, dtype=np.float64)
        self.velocity_limit = np.array(model.velocityLimit, dtype=np.float64)
        self.lower = np.array(model.lowerPositionLimit, dtype=np.float64)
        self.upper = np.array(model.upperPositionLimit, dtype=np.float64)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path | None = None,
        tcp_frame: str = DEFAULT_TCP_FRAME,
        tcp_offset: pin.SE3 | None = None,
    ) -> RobotModel:
        """Load the URDF at ``path`` (default: the shipped iiwa 14) with a fixed base."""
        urdf = Path(path) if path is not None else default_urdf_path()
        if not urdf.is_file():
            raise ValueError(f"urdf: no such file {urdf}")
        return cls(pin.buildModelFromUrdf(str(urdf)), tcp_frame, tcp_offset)

    def check_q(self, name: str, q: ArrayLike) -> NDArray[np.float64]:
        """q as a finite (n,) array, else ValueError naming ``name``."""
        return finite_array(name, q, (self.n,))

    def tcp_pose(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(p [m], R) of the TCP in world."""
        oMtcp = frame_pose(self.model, self.data, q, self.tcp_id)
        return oMtcp.translation.copy(), oMtcp.rotation.copy()

    def jacobian(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """TCP Jacobian (6, n), LOCAL_WORLD_ALIGNED."""
        return frame_jacobian(self.model, self.data, q, self.tcp_id)

    def gravity(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """g(q) [Nm]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def mass_matrix(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """M(q) (n, n), symmetric."""
        return pin.crba(self.model, self.data, q).copy()

    def coriolis(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """C(q, dq) dq [Nm]."""
        return pin.nonLinearEffects(self.model, self.data, q, dq) - pin.computeGeneralizedGravity(
            self.model, self.data, q
        )

    def raw_terms(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> RawTerms:
        """Pinocchio's quantities at (q, dq) in its own buffers (valid until the next call on this model;
        J is a fresh array). Inputs assumed finite with shape (n,)."""
        m, d = self.model, self.data
        M = pin.crba(m, d, q)  # the full symmetric matrix in Pinocchio >= 3
        nle = pin.nonLinearEffects(m, d, q, dq)
        g = pin.computeGeneralizedGravity(m, d, q)
        J = pin.computeFrameJacobian(m, d, q, self.tcp_id, pin.LOCAL_WORLD_ALIGNED)  # also sets oMf[tcp]
        oMtcp = d.oMf[self.tcp_id]
        return RawTerms(J, M, nle, g, oMtcp.translation, oMtcp.rotation)

    def new_state(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], J: NDArray[np.float64]
    ) -> RobotState:
        """A RobotState at (q, dq) with Jacobian J and every other array allocated, not yet set
        (``_kernels.model_terms`` fills them; then :meth:`complete`)."""
        n = self.n
        return RobotState(q, dq, np.empty(3), np.empty((3, 3)), J, np.empty(n), np.empty(n), np.empty((n, n)),
                          np.empty((n, n)), np.empty((6, 6)))  # fmt: skip

    def complete(self, st: RobotState, status: int) -> RobotState:
        """Finish ``st`` where ``_kernels.model_terms`` returned ``status`` != 0: M^-1 from Pinocchio (M not
        positive definite) and the pseudo-inverse task inertia (J M^-1 J^T singular). Returns ``st``."""
        if status == 1:
            st.Minv = pin.computeMinverse(self.model, self.data, st.q).copy()
            status = 0 if _kernels.task_inertia(st.J, st.Minv, LAMBDA_REGULARISATION, st.Lambda) else 2
        if status == 2:
            st.Lambda = np.asarray(np.linalg.pinv(st.J @ st.Minv @ st.J.T + _REG6), dtype=np.float64)
        return st

    def update(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> RobotState:
        """Every quantity of :class:`RobotState` at (q, dq), inputs assumed finite with shape (n,)."""
        raw = self.raw_terms(q, dq)
        st = self.new_state(q, dq, raw.J)
        status = _kernels.model_terms(
            *raw, LAMBDA_REGULARISATION, st.p, st.R, st.M, st.nle, st.g, st.Minv, st.Lambda
        )
        return self.complete(st, status) if status else st
