"""External wrench estimator: recovers a known TCP wrench from joint torques on the rigid-body model."""

import numpy as np
import pinocchio as pin
import pytest

from eda_ros.core.control_law import ImpedanceLaw, LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.robot_model import RobotModel
from eda_ros.core.wrench_estimator import EstimatorConfig, ExternalWrenchEstimator
from eda_ros.primitives import Submovement, VirtualTrajectory

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])


def _run(F_true, submovement, seconds=1.0, dt=1e-3, from_state=False):
    robot = RobotModel.from_urdf()
    law = ImpedanceLaw(robot, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    est = ExternalWrenchEstimator(robot, EstimatorConfig(observer_gain=100.0, cutoff_hz=30.0))
    q, dq = Q_HOME.copy(), np.zeros(7)
    law.reset(q)
    est.reset(q, dq)
    p, R = robot.tcp_pose(q)
    traj = VirtualTrajectory(p, R)
    if submovement is not None:
        traj.add_submovement(submovement, 0.0)
    Z = CartesianImpedance([600] * 3 + [50] * 3, [0.7] * 6)
    data = robot.model.createData()
    worst = 0.0
    for k in range(int(seconds / dt)):
        x0 = traj.evaluate(k * dt)
        out, st = law.compute(q, dq, x0.p, x0.R, x0.twist, Z)
        tau_ext = st.J.T @ F_true
        F_hat = est.update_from_state(st, out.tau, dt) if from_state else est.update(q, dq, out.tau, dt)
        if k * dt > 0.3:
            worst = max(worst, float(np.linalg.norm(F_hat - F_true)))
        dq = dq + dt * pin.aba(robot.model, data, q, dq, out.tau + tau_ext)
        q = q + dt * dq
    return F_hat, worst


def test_constant_wrench_is_recovered():
    F_true = np.array([3.0, -2.0, 15.0, 0.2, -0.1, 0.05])
    F_hat, _ = _run(F_true, None)
    assert np.allclose(F_hat, F_true, atol=0.05)


def test_free_motion_reads_no_external_wrench():
    """The momentum observer needs no acceleration: a 0.1 m, 0.6 s move shows < 0.3 N of phantom force."""
    _, worst = _run(np.zeros(6), Submovement(0.3, 0.6, [0.1, 0.0, -0.05]))
    assert worst < 0.3


def test_update_from_the_controllers_state_is_the_same_estimate():
    """The in-process runner's path (the law's model terms reused) gives what ``update`` gives."""
    F_true = np.array([3.0, -2.0, 15.0, 0.2, -0.1, 0.05])
    sm = Submovement(0.1, 0.4, [0.05, 0.0, -0.02])
    F_a, worst_a = _run(F_true, sm, seconds=0.6)
    F_b, worst_b = _run(F_true, sm, seconds=0.6, from_state=True)
    assert np.allclose(F_a, F_b, atol=1e-9) and worst_a == pytest.approx(worst_b, abs=1e-9)


def test_a_non_finite_measured_torque_keeps_the_estimate():
    robot = RobotModel.from_urdf()
    est = ExternalWrenchEstimator(robot)
    est.reset(Q_HOME, np.zeros(7))
    st = robot.update(Q_HOME, np.zeros(7))
    # the motors push 10 N up at rest: the environment must be pushing 10 N down
    tau = robot.gravity(Q_HOME) + st.J.T @ np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    for _ in range(50):
        good = est.update_from_state(st, tau, 1e-3)
    before = (est.tau_ext.copy(), est.wrench.copy())
    bad = tau.copy()
    bad[3] = np.inf
    with pytest.raises(ValueError, match="tau_measured"):
        est.update_from_state(st, bad, 1e-3)
    assert np.array_equal(est.tau_ext, before[0]) and np.array_equal(est.wrench, before[1])
    assert np.array_equal(good, before[1]) and good[2] < -5.0


def test_external_torque_path_and_bad_input():
    robot = RobotModel.from_urdf()
    est = ExternalWrenchEstimator(robot, EstimatorConfig(cutoff_hz=0.0))
    J = robot.jacobian(Q_HOME)
    F = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    assert np.allclose(est.update_from_external_torque(Q_HOME, J.T @ F, 1e-3), F, atol=1e-2)
    est.reset(Q_HOME, np.zeros(7))
    with pytest.raises(ValueError, match="tau_measured"):
        est.update(Q_HOME, np.zeros(7), np.full(7, np.nan), 1e-3)
    with pytest.raises(ValueError, match="observer_gain"):
        EstimatorConfig(observer_gain=0.0)
