"""Robot model: a thin Pinocchio wrapper over one URDF, with a configurable TCP frame.

Free functions take (model, data, ...) in Pinocchio style; :class:`RobotModel` bundles them for the
control loop and returns a :class:`RobotState` with everything the law needs in one pass: Pinocchio
parses the URDF and builds the model, and the control loop evaluates that model with one compiled pass
(``kernels.rigid_body``, checked against Pinocchio's algorithms in test/test_rigid_body.py) instead of four
calls through Pinocchio's bindings.
Jacobians are LOCAL_WORLD_ALIGNED: rows [v_tcp (world axes), omega (world axes)].
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .kernels import rigid_body
from .kernels.codes import MASS_MATRIX_NOT_PD, MODEL_OK, TASK_INERTIA_NOT_PD
from .kernels.model import model_terms, task_inertia
from .kernels.rigid_body import RigidBody, rigid_body_record
from .validation import finite_array

DEFAULT_TCP_FRAME = "peg_tip"
LAMBDA_REGULARISATION = 1e-6  # added to J M^-1 J^T before inversion, [1/kg] / [1/(kg m^2)]
_REG6 = LAMBDA_REGULARISATION * np.eye(6)
_REG6.setflags(write=False)


def default_urdf_path() -> Path:
    """The iiwa 14 URDF shipped with eda_ros (also loaded by sim_bridge)."""
    return Path(str(resources.files("eda_ros") / "resources" / "urdf" / "iiwa14.urdf"))


_UNIT_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def rigid_body_params(model: pin.Model, frame_id: int) -> RigidBody:
    """The arrays of ``rigid_body_terms`` (a :class:`RigidBody`) for ``model`` (revolute and prismatic joints
    only, else ValueError naming the joint) with the TCP at frame ``frame_id``."""
    n = model.njoints - 1
    axes = np.zeros((n, 4))
    for i in range(1, model.njoints):
        kind = model.joints[i].shortname()
        if kind[:-1] in ("JointModelR", "JointModelP") and kind[-1] in _UNIT_AXES:
            axes[i - 1, :3] = _UNIT_AXES[kind[-1]]
        elif kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            axes[i - 1, :3] = model.joints[i].extract().axis
        else:
            raise ValueError(f"model: joint {model.names[i]!r} is a {kind}; only revolute and prismatic "
                             f"joints are supported")
        axes[i - 1, 3] = rigid_body.PRISMATIC if kind.startswith("JointModelP") else 0.0
    frame = model.frames[frame_id]
    if frame.parentJoint == 0:
        raise ValueError(f"tcp_frame: {frame.name!r} is fixed to the base, not carried by a joint")
    parents = np.array([*(model.parents[i] - 1 for i in range(1, model.njoints)), frame.parentJoint - 1])
    placements = [model.jointPlacements[i] for i in range(1, model.njoints)] + [frame.placement]
    frames = np.array([np.hstack([X.rotation, X.translation[:, None]]) for X in placements])
    inertias = np.zeros((n, 10))
    for i in range(1, model.njoints):
        Y = model.inertias[i]
        inertia = Y.inertia
        inertias[i - 1] = [Y.mass, *Y.lever, inertia[0, 0], inertia[0, 1], inertia[0, 2], inertia[1, 1],
                           inertia[1, 2], inertia[2, 2]]
    return RigidBody(parents.astype(np.int64), frames, axes, inertias,
                     np.array(model.gravity.linear, dtype=np.float64),
                     np.array(model.armature, dtype=np.float64))


def frame_pose(model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int) -> pin.SE3:
    """oMf: pose of frame ``frame_id`` in the world at configuration q."""
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[frame_id].copy()


def frame_jacobian(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int
) -> NDArray[np.float64]:
    """J (6, nv) of frame ``frame_id``, LOCAL_WORLD_ALIGNED."""
    return pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)


@dataclass
class RobotState:
    """Model quantities at (q, dq). Shapes: n = number of joints.

    p (3,) [m] and R (3, 3): TCP pose in world (oMtcp); J (6, n) LOCAL_WORLD_ALIGNED; g (n,) gravity
    torque [Nm]; nle (n,) = C(q, dq) dq + g [Nm]; M, Minv (n, n); Lambda (6, 6) task-space inertia;
    ctdq (n,) = C(q, dq)^T dq [Nm] (for the momentum observer).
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
    ctdq: NDArray[np.float64]

    def buffers(self) -> tuple[NDArray[np.float64], ...]:
        """The arrays the kernels write, as a plain tuple in the order of ``kernels.model.ModelBuffers``."""
        return self.p, self.R, self.J, self.M, self.nle, self.g, self.ctdq, self.Minv, self.Lambda

    @property
    def twist(self) -> NDArray[np.float64]:
        """TCP twist J dq, shape (6,) [m/s, rad/s]."""
        return self.J @ self.dq


class RobotModel:
    """A fixed-base serial robot with a TCP frame.

    The model's parameters are read once, here, into :attr:`rigid_body` (the arrays :meth:`update`
    evaluates): build a new RobotModel after changing ``model``.

    Args:
        model: Pinocchio model (revolute and prismatic joints).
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
        # the model in the layout of the compiled pass (kernels.rigid_body) that evaluates it at every step
        self.rigid_body = rigid_body_params(model, fid)
        self.rigid_body_record = rigid_body_record(self.rigid_body)  # as model_terms takes it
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

    def new_state(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> RobotState:
        """A RobotState at (q, dq) with every other array allocated, not yet set
        (``kernels.model.model_terms`` fills them; then :meth:`complete`)."""
        n = self.n
        return RobotState(q, dq, np.empty(3), np.empty((3, 3)), np.empty((6, n)), np.empty(n), np.empty(n),
                          np.empty((n, n)), np.empty((n, n)), np.empty((6, 6)), np.empty(n))  # fmt: skip

    def complete(self, st: RobotState, status: int) -> RobotState:
        """Finish ``st`` where ``kernels.model.model_terms`` returned ``status`` != MODEL_OK: M^-1 from
        Pinocchio (M not positive definite) and the pseudo-inverse task inertia (J M^-1 J^T singular).
        Returns ``st``."""
        if status == MASS_MATRIX_NOT_PD:
            st.Minv = pin.computeMinverse(self.model, self.data, st.q).copy()
            inverted = task_inertia(st.J, st.Minv, LAMBDA_REGULARISATION, st.Lambda)
            status = MODEL_OK if inverted else TASK_INERTIA_NOT_PD
        if status == TASK_INERTIA_NOT_PD:
            st.Lambda = np.asarray(np.linalg.pinv(st.J @ st.Minv @ st.J.T + _REG6), dtype=np.float64)
        return st

    def update(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> RobotState:
        """Every quantity of :class:`RobotState` at (q, dq), inputs assumed finite with shape (n,)."""
        st = self.new_state(q, dq)
        status = model_terms(q, dq, self.rigid_body_record, LAMBDA_REGULARISATION, st.buffers())
        return self.complete(st, status) if status != MODEL_OK else st
