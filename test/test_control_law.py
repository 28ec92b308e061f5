"""Control law: closed loop on the rigid-body model, limits, NaN safety, null space, second robot."""

import sysconfig
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from eda_ros.core import so3
from eda_ros.core.control_law import ImpedanceLaw, LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.robot_model import LAMBDA_REGULARISATION, RobotModel
from eda_ros.primitives import Submovement, VirtualTrajectory

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])
Z = CartesianImpedance([800, 800, 800, 60, 60, 60], [0.7] * 6)


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _simulate(robot, law, q, traj, Z, seconds, dt=1e-3):
    """Integrate the rigid-body dynamics (Pinocchio ABA, semi-implicit Euler) under the law."""
    data = robot.model.createData()
    dq = np.zeros(robot.n)
    out = None
    for k in range(int(round(seconds / dt))):
        x0 = traj.evaluate(k * dt)
        out, _ = law.compute(q, dq, x0.p, x0.R, x0.twist, Z)
        dq = dq + dt * pin.aba(robot.model, data, q, dq, out.tau)
        q = q + dt * dq
    return q, dq, out


def test_the_robot_state_is_pinocchios(robot):
    """RobotModel.update (copies, M^-1 by Cholesky and Lambda in one kernel) against Pinocchio directly."""
    rng = np.random.default_rng(3)
    data = robot.model.createData()
    for _ in range(5):
        q = robot.lower + rng.uniform(0.1, 0.9, 7) * (robot.upper - robot.lower)
        dq = rng.uniform(-1.0, 1.0, 7)
        st = robot.update(q, dq)
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        J = pin.computeFrameJacobian(robot.model, data, q, robot.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        oMtcp = pin.updateFramePlacement(robot.model, data, robot.tcp_id)
        assert np.allclose(st.M, M, atol=1e-12) and np.allclose(st.J, J, atol=1e-12)
        assert np.allclose(st.Minv, np.linalg.inv(M), rtol=1e-9, atol=1e-9)
        assert np.allclose(st.nle, pin.nonLinearEffects(robot.model, data, q, dq), atol=1e-10)
        assert np.allclose(st.g, pin.computeGeneralizedGravity(robot.model, data, q), atol=1e-10)
        assert np.allclose(st.p, oMtcp.translation) and np.allclose(st.R, oMtcp.rotation)
        Lam = np.linalg.inv(J @ np.linalg.inv(M) @ J.T + LAMBDA_REGULARISATION * np.eye(6))
        assert np.allclose(st.Lambda, Lam, rtol=1e-7, atol=1e-9)


def test_submovement_moves_tcp_to_target_without_ik(robot):
    law = ImpedanceLaw(robot, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    law.reset(Q_HOME)
    p, R = robot.tcp_pose(Q_HOME)
    traj = VirtualTrajectory(p, R)
    traj.add_submovement(Submovement(0.1, 0.8, [0.05, -0.04, -0.06], [0.0, 0.0, 0.3]), 0.0)
    q, dq, _ = _simulate(robot, law, Q_HOME.copy(), traj, Z, 4.0)
    p_end, R_end = robot.tcp_pose(q)
    target = traj.evaluate(4.0)
    assert np.linalg.norm(p_end - target.p) < 1e-4  # 0.1 mm
    assert np.linalg.norm(so3.log3(target.R @ R_end.T)) < 1e-3  # 1 mrad
    assert np.linalg.norm(dq) < 1e-2


def test_nan_input_gives_a_finite_safe_torque_and_an_error(robot):
    law = ImpedanceLaw(robot)
    law.reset(Q_HOME)
    p, R = robot.tcp_pose(Q_HOME)
    bad_q = Q_HOME.copy()
    bad_q[3] = np.nan
    for args in (
        (bad_q, np.zeros(7), p, R, np.zeros(6)),
        (Q_HOME, np.full(7, np.inf), p, R, np.zeros(6)),
        (Q_HOME, np.zeros(7), p * np.nan, R, np.zeros(6)),
        (Q_HOME, np.zeros(7), p, R, np.array([0, 0, np.nan, 0, 0, 0])),
        (Q_HOME[:5], np.zeros(5), p, R, np.zeros(6)),
    ):
        out, _ = law.compute(*args, Z)
        assert np.all(np.isfinite(out.tau)) and out.error
        assert np.all(np.abs(out.tau) <= law.config.torque_limit)
    out, _ = law.compute(Q_HOME, np.zeros(7), p, R, np.zeros(6), Z)
    assert out.error == ""
    assert np.allclose(out.tau, robot.gravity(Q_HOME), atol=1e-6)


def test_torque_and_rate_limits_hold_and_are_reported(robot):
    cfg = LawConfig(torque_rate_limit=np.full(7, 1000.0))
    law = ImpedanceLaw(robot, cfg)
    law.reset(Q_HOME)
    p, R = robot.tcp_pose(Q_HOME)
    stiff = CartesianImpedance([20000] * 3 + [2000] * 3, [0.7] * 6)
    tau_prev = law.tau_prev.copy()
    out, _ = law.compute(Q_HOME, np.zeros(7), p + np.array([0.0, 0.0, 0.5]), R, np.zeros(6), stiff)
    assert out.torque_rate_limited
    assert np.all(np.abs(out.tau - tau_prev) <= 1000.0 * cfg.dt + 1e-9)
    for _ in range(2000):
        out, _ = law.compute(Q_HOME, np.zeros(7), p + np.array([0.0, 0.0, 0.5]), R, np.zeros(6), stiff)
    assert out.torque_limited
    assert np.all(np.abs(out.tau) <= cfg.torque_limit + 1e-12)


def test_max_control_force_clips_per_dof_in_x0_axes(robot):
    law = ImpedanceLaw(robot, LawConfig(max_control_force=np.array([5.0, 5.0, 5.0, 0.0, 0.0, 0.0])))
    law.reset(Q_HOME)
    p, R = robot.tcp_pose(Q_HOME)
    out, _ = law.compute(Q_HOME, np.zeros(7), p + np.array([0.1, 0.0, 0.0]), R, np.zeros(6), Z)
    assert out.force_limited
    f_local = R.T @ out.wrench[:3]
    assert np.all(np.abs(f_local) <= 5.0 + 1e-9)


def test_nullspace_torque_does_not_change_the_tcp_wrench(robot):
    """The projected posture torque produces no TCP acceleration (dynamically consistent projection)."""
    fast = np.full(7, 1e9)  # no rate limiting between the two evaluations
    law_ns = ImpedanceLaw(
        robot, LawConfig(nullspace=JointImpedance(50.0, 0.7), joint_limit_margin=0.0, torque_rate_limit=fast)
    )
    law = ImpedanceLaw(robot, LawConfig(joint_limit_margin=0.0, torque_rate_limit=fast))
    q = Q_HOME + np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.1, 0.2])
    law_ns.reset(Q_HOME)
    law.reset(Q_HOME)
    p, R = robot.tcp_pose(q)
    a, st = law_ns.compute(q, np.zeros(7), p, R, np.zeros(6), Z)
    b, _ = law.compute(q, np.zeros(7), p, R, np.zeros(6), Z)
    tau_ns = a.tau - b.tau
    assert np.linalg.norm(tau_ns) > 1.0
    tau0 = 50.0 * (Q_HOME - q)
    # zero up to the regularisation eps of Lambda = (J M^-1 J^T + eps I)^-1: the residual J M^-1 tau_ns is
    # eps Lambda J M^-1 tau0, so bounded by eps |Lambda| |J M^-1 tau0|
    bound = LAMBDA_REGULARISATION * np.linalg.norm(st.Lambda, 2) * np.linalg.norm(st.J @ st.Minv @ tau0)
    assert np.linalg.norm(st.J @ st.Minv @ tau_ns) <= bound


def test_joint_limit_avoidance_pushes_away_from_the_limit(robot):
    law = ImpedanceLaw(robot, LawConfig(joint_limit_margin=0.1, joint_limit_stiffness=200.0))
    q = Q_HOME.copy()
    q[3] = robot.lower[3] + 0.02
    law.reset(q)
    p, R = robot.tcp_pose(q)
    out, _ = law.compute(q, np.zeros(7), p, R, np.zeros(6), Z)
    assert out.joint_limit_active
    assert out.tau[3] - robot.gravity(q)[3] == pytest.approx(200.0 * 0.08, rel=1e-6)


def test_bad_law_config_is_rejected():
    with pytest.raises(ValueError, match="torque_limit"):
        LawConfig(torque_limit=np.array([1.0, -1.0]), torque_rate_limit=np.ones(2))
    with pytest.raises(ValueError, match="torque_rate_limit"):
        LawConfig(torque_rate_limit=np.ones(3))
    with pytest.raises(ValueError, match="dt"):
        LawConfig(dt=0.0)
    with pytest.raises(ValueError, match="max_control_force"):
        LawConfig(max_control_force=np.full(6, -1.0))


def _panda_urdf() -> Path:
    base = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
    return base / "panda_description" / "urdf" / "panda.urdf"


def test_same_law_runs_the_panda_from_example_robot_data():
    """Nothing in the core is iiwa-specific: the Panda (fingers locked) follows a submovement too."""
    path = _panda_urdf()
    full = pin.buildModelFromUrdf(str(path))
    locked = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    robot = RobotModel(model, tcp_frame="panda_hand")
    assert robot.n == 7
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    law = ImpedanceLaw(
        robot,
        LawConfig(
            torque_limit=np.array([87, 87, 87, 87, 12, 12, 12.0]),
            torque_rate_limit=np.full(7, 1000.0),
            nullspace=JointImpedance(2.0, 0.7),
        ),
    )
    law.reset(q0)
    p, R = robot.tcp_pose(q0)
    traj = VirtualTrajectory(p, R)
    traj.add_submovement(Submovement(0.0, 1.0, [0.03, 0.02, -0.04]), 0.0)
    q, _, out = _simulate(
        robot, law, q0.copy(), traj, CartesianImpedance([600] * 3 + [30] * 3, [0.7] * 6), 2.0
    )
    assert np.linalg.norm(robot.tcp_pose(q)[0] - traj.evaluate(2.0).p) < 5e-4
    assert not out.error


def test_without_gravity_compensation_the_hold_torque_is_zero(robot):
    """FRI torque mode: the robot compensates its weight; the law then adds no g(q)."""
    law = ImpedanceLaw(robot, LawConfig(compensate_gravity=False))
    law.reset(Q_HOME, np.zeros(7))
    p, R = robot.tcp_pose(Q_HOME)
    out, _ = law.compute(Q_HOME, np.zeros(7), p, R, np.zeros(6), Z)
    assert np.allclose(out.tau, 0.0, atol=1e-9)
