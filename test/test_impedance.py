"""Impedance: gradient consistency of tau = J^T F, the damping rule, superposition, validation."""

import numpy as np
import pytest

from eda_ros.core import so3
from eda_ros.core.impedance import (
    CartesianImpedance,
    JointImpedance,
    interpolate,
    pose_error,
    potential_energy,
)
from eda_ros.core.robot_model import RobotModel

RNG = np.random.default_rng(1)


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _random_q(robot, rng):
    return rng.uniform(0.6 * robot.lower, 0.6 * robot.upper)


def _full_stiffness(rng):
    A = rng.normal(size=(6, 6))
    K = A @ A.T
    K[:3, :3] *= 300.0
    K[3:, 3:] *= 20.0
    K[:3, 3:] *= 10.0
    K[3:, :3] *= 10.0
    return 0.5 * (K + K.T)


@pytest.mark.parametrize("frame", ["tool", "world"])
@pytest.mark.parametrize("full", [False, True])
def test_torque_is_negative_gradient_of_potential(robot, frame, full):
    """tau = J^T F equals -dV/dq by central finite differences (zero velocity)."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = _random_q(robot, rng)
        p, R = robot.tcp_pose(q)
        p0 = p + rng.uniform(-0.05, 0.05, 3)
        R0 = so3.exp3(rng.uniform(-0.6, 0.6, 3)) @ R
        k = np.array([800.0, 500.0, 300.0, 40.0, 25.0, 5.0])
        Z = CartesianImpedance(
            k, np.zeros(6), stiffness_matrix=_full_stiffness(rng) if full else None, frame=frame
        )
        st = robot.update(q, np.zeros(7))
        F, V = Z.wrench(pose_error(p0, R0, st.p, st.R), np.zeros(6), R0, st.Lambda)
        tau = st.J.T @ F

        K_world, _ = Z.matrices(R0, st.Lambda)

        def V_of(qq, K=K_world, p0=p0, R0=R0):
            pp, RR = robot.tcp_pose(qq)
            return potential_energy(K, pose_error(p0, R0, pp, RR).e)

        assert V == pytest.approx(V_of(q), rel=1e-12)
        h = 1e-6
        grad = np.array([(V_of(q + h * e) - V_of(q - h * e)) / (2 * h) for e in np.eye(7)])
        assert np.allclose(tau, -grad, rtol=1e-5, atol=1e-6)


def test_diagonal_fast_path_equals_matrix_path(robot):
    rng = np.random.default_rng(3)
    q = _random_q(robot, rng)
    st = robot.update(q, rng.normal(size=7) * 0.2)
    R0 = so3.exp3(rng.normal(size=3) * 0.3) @ st.R
    err = pose_error(st.p + 0.01, R0, st.p, st.R)
    te = rng.normal(size=6) * 0.1
    k = np.array([400.0, 400.0, 400.0, 5.0, 100.0, 100.0])
    for frame in ("tool", "world"):
        fast = CartesianImpedance(k, [0.7] * 6, frame=frame)
        full = CartesianImpedance(k, [0.7] * 6, stiffness_matrix=np.diag(k), frame=frame)
        assert np.allclose(
            fast.wrench(err, te, R0, st.Lambda)[0], full.wrench(err, te, R0, st.Lambda)[0], atol=1e-10
        )


def test_damping_rule_per_dof_in_stiffness_frame(robot):
    q = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])
    st = robot.update(q, np.zeros(7))
    R0 = st.R
    k = np.array([400.0, 900.0, 100.0, 5.0, 100.0, 50.0])
    xi = np.array([0.7, 0.5, 1.0, 0.7, 0.1, 0.9])
    _, D = CartesianImpedance(k, xi, frame="tool").matrices(R0, st.Lambda)
    A = np.kron(np.eye(2), R0)
    lam_f = np.diag(A.T @ st.Lambda @ A)
    assert np.allclose(np.diag(A.T @ D @ A), 2 * xi * np.sqrt(k * lam_f))


def test_superposition_adds_wrenches_and_energy(robot):
    rng = np.random.default_rng(5)
    st = robot.update(_random_q(robot, rng), rng.normal(size=7) * 0.1)
    R0 = so3.exp3(np.array([0.1, 0.0, 0.2])) @ st.R
    err = pose_error(st.p + np.array([0.01, -0.02, 0.0]), R0, st.p, st.R)
    te = rng.normal(size=6) * 0.05
    z1 = CartesianImpedance([100, 200, 300, 5, 6, 7], [0.7] * 6)
    z2 = CartesianImpedance([50, 0, 10, 1, 0, 2], [0.3] * 6, frame="world")
    z3 = CartesianImpedance([10] * 6, [0.0] * 6, damping_matrix=np.eye(6) * 3.0)
    total = z1 + z2 + z3
    F, V = total.wrench(err, te, R0, st.Lambda)
    parts = [z.wrench(err, te, R0, st.Lambda) for z in (z1, z2, z3)]
    assert np.allclose(F, sum(p[0] for p in parts))
    assert V == pytest.approx(sum(p[1] for p in parts))
    K, D = total.matrices(R0, st.Lambda)
    assert np.allclose(K, sum(z.matrices(R0, st.Lambda)[0] for z in (z1, z2, z3)))


def test_interpolate_blends_linearly():
    a = CartesianImpedance([100] * 6, [0.2] * 6)
    b = CartesianImpedance([300] * 6, [0.6] * 6)
    mid = interpolate(a, b, 0.5)
    assert np.allclose(mid.stiffness, 200) and np.allclose(mid.damping_ratio, 0.4)
    assert interpolate(a, b, 1.0) is b
    with pytest.raises(ValueError, match="frame"):
        interpolate(a, CartesianImpedance([1] * 6, frame="world"), 0.5)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(stiffness=[-1, 0, 0, 0, 0, 0]), r"stiffness\[0\]"),
        (dict(stiffness=[np.nan, 0, 0, 0, 0, 0]), "stiffness"),
        (dict(stiffness=[1, 2, 3]), "stiffness"),
        (dict(stiffness=[1e6, 0, 0, 0, 0, 0]), r"stiffness\[0\]"),
        (dict(stiffness=[1] * 6, damping_ratio=[0.7] * 5 + [3.0]), r"damping_ratio\[5\]"),
        (dict(stiffness=[1] * 6, damping_ratio=[-0.1] * 6), r"damping_ratio\[0\]"),
        (dict(stiffness=[1] * 6, stiffness_matrix=np.triu(np.ones((6, 6)))), "symmetric"),
        (dict(stiffness=[1] * 6, stiffness_matrix=-np.eye(6)), "positive semi-definite"),
        (dict(stiffness=[1] * 6, damping_matrix=np.ones(35)), "damping_matrix"),
        (dict(stiffness=[1] * 6, frame="base"), "frame"),
    ],
)
def test_impedance_rejects_bad_input(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CartesianImpedance(**kwargs)


def test_joint_impedance_validation():
    with pytest.raises(ValueError, match="nullspace_stiffness"):
        JointImpedance(-1.0)
    with pytest.raises(ValueError, match="nullspace_damping_ratio"):
        JointImpedance(1.0, 5.0)
    with pytest.raises(ValueError, match="nullspace_stiffness"):
        JointImpedance(np.ones((2, 2)))


def test_compiled_log3_and_jlog3_agree_with_pinocchio():
    """The law's SO(3) log and its Jacobian (compiled) against Pinocchio, from 1e-9 rad to just below pi."""
    import pinocchio as pin

    from eda_ros.core.kernels.so3 import jlog3_transposed, log3

    rng = np.random.default_rng(3)
    for angle in (1e-9, 1e-6, 5e-5, 2e-4, 1e-2, 0.5, 2.0, 3.0, np.pi - 2e-4, np.pi - 1e-6):
        for _ in range(20):
            axis = rng.normal(size=3)
            w = angle * axis / np.linalg.norm(axis)
            R = pin.exp3(w)
            assert np.allclose(log3(R), pin.log3(R), atol=1e-9), angle
            assert np.allclose(jlog3_transposed(pin.log3(R)), pin.Jlog3(R).T, atol=1e-6), angle
