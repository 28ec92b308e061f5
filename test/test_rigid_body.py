"""The compiled rigid-body pass (``kernels.rigid_body``) against Pinocchio's algorithms on the same model."""

import numpy as np
import pinocchio as pin
import pytest

from eda_ros.core.kernels.rigid_body import rigid_body_terms
from eda_ros.core.robot_model import RobotModel, rigid_body_params


def _pinocchio_terms(robot, q, dq):
    m, d = robot.model, robot.model.createData()
    M = pin.crba(m, d, q).copy()
    nle = pin.nonLinearEffects(m, d, q, dq).copy()
    g = pin.computeGeneralizedGravity(m, d, q).copy()
    J = pin.computeFrameJacobian(m, d, q, robot.tcp_id, pin.LOCAL_WORLD_ALIGNED).copy()
    oMf = d.oMf[robot.tcp_id]
    ctdq = pin.computeCoriolisMatrix(m, d, q, dq).T @ dq
    return oMf.translation.copy(), oMf.rotation.copy(), J, M, nle, g, ctdq


def _compiled_terms(robot, q, dq, params=None):
    n = robot.n
    out = (np.empty(3), np.empty((3, 3)), np.empty((6, n)), np.empty((n, n)), np.empty(n), np.empty(n),
           np.empty(n))  # fmt: skip
    rigid_body_terms(q, dq, *(params or robot.rigid_body), *out)
    return out


NAMES = ("p", "R", "J", "M", "nle", "g", "C^T dq")


def _assert_same(robot, q, dq, params=None):
    for name, ours, ref in zip(NAMES, _compiled_terms(robot, q, dq, params), _pinocchio_terms(robot, q, dq),
                               strict=True):
        np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-10, err_msg=name)


def test_the_iiwa_terms_equal_pinocchio_at_random_states():
    robot = RobotModel.from_urdf()
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(robot.lower, robot.upper)
        dq = rng.normal(scale=1.5, size=robot.n)
        _assert_same(robot, q, dq)


def test_a_tcp_offset_and_joint_armature_are_taken_into_account():
    offset = pin.SE3(pin.utils.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.01, -0.02, 0.05]))
    robot = RobotModel.from_urdf(tcp_offset=offset)
    robot.model.armature = np.linspace(0.1, 0.7, robot.n)
    params = rigid_body_params(robot.model, robot.tcp_id)
    rng = np.random.default_rng(4)
    for _ in range(10):
        _assert_same(robot, rng.uniform(robot.lower, robot.upper), rng.normal(size=robot.n), params)


def _branched_model():
    """A tree with revolute joints about unaligned axes and a prismatic joint: base -> a (RX) -> b (PZ)
    -> c (revolute about (1, 1, 1)), and a second branch a -> d (RY), TCP on c."""
    model = pin.Model()
    rng = np.random.default_rng(5)

    def inertia():
        A = rng.normal(size=(3, 3))
        rotational = A @ A.T * 0.01 + 0.01 * np.eye(3)
        return pin.Inertia(rng.uniform(0.5, 2.0), rng.normal(scale=0.1, size=3), rotational)

    def place():
        return pin.SE3(pin.utils.rpyToMatrix(*rng.normal(size=3)), rng.normal(scale=0.2, size=3))

    a = model.addJoint(0, pin.JointModelRX(), place(), "a")
    model.appendBodyToJoint(a, inertia(), pin.SE3.Identity())
    b = model.addJoint(a, pin.JointModelPZ(), place(), "b")
    model.appendBodyToJoint(b, inertia(), pin.SE3.Identity())
    axis = np.ones(3) / np.sqrt(3.0)
    c = model.addJoint(b, pin.JointModelRevoluteUnaligned(axis), place(), "c")
    model.appendBodyToJoint(c, inertia(), pin.SE3.Identity())
    d = model.addJoint(a, pin.JointModelRY(), place(), "d")
    model.appendBodyToJoint(d, inertia(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", c, 0, place(), pin.FrameType.OP_FRAME))
    model.lowerPositionLimit = -np.ones(4)
    model.upperPositionLimit = np.ones(4)
    return model


def test_a_branched_tree_with_prismatic_and_unaligned_joints_equals_pinocchio():
    robot = RobotModel(_branched_model(), tcp_frame="tool")
    rng = np.random.default_rng(6)
    for _ in range(20):
        q, dq = rng.uniform(-1.0, 1.0, 4), rng.normal(size=4)
        _assert_same(robot, q, dq)
    # the branch d does not move the TCP: its Jacobian column is zero, its inertia is in M
    J = _compiled_terms(robot, q, dq)[2]
    assert np.all(J[:, 3] == 0.0)


def test_a_joint_the_pass_cannot_evaluate_is_refused_naming_it():
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", j, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(ValueError, match="'ball' is a JointModelSpherical"):
        rigid_body_params(model, model.getFrameId("tool"))
