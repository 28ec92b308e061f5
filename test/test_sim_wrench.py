"""External wrench estimate (core momentum observer on the simulated joint torques) vs. PyBullet ground truth.

In-process, no ROS: the EdaController presses the square peg flat onto the fixture's top surface with
~15 N (x0 placed 37.5 mm below the contact at 400 N/m) while ``ExternalWrenchEstimator`` runs on
``SimWorld.joint_state()``'s measured torques. Measured (this machine): force error ~1e-4 N after 4 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from eda_ros.controller.eda_controller import EdaController
from eda_ros.core.control_law import LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.realtime import single_threaded_blas
from eda_ros.core.robot_model import RobotModel
from eda_ros.core.wrench_estimator import ExternalWrenchEstimator
from eda_ros.primitives import Submovement
from sim_bridge import SimWorld

DT = 0.001
K_PRESS = 400.0  # [N/m]
F_PRESS = 15.0  # [N]


@pytest.mark.slow
def test_wrench_estimate_matches_contact_in_steady_15n_press() -> None:
    single_threaded_blas()  # 6x6/7x7 algebra: BLAS threads only spin (25x slower on a loaded 2-core box)
    with SimWorld() as world:
        world.reset("square", hole_dy=0.032)  # the peg lands on the flat top beside the hole
        robot = RobotModel.from_urdf(world.config.urdf_path())
        z = CartesianImpedance([K_PRESS] * 3 + [50.0] * 3, [0.7] * 6, frame="world")
        ctrl = EdaController(robot, z, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
        q, dq, _ = world.joint_state()
        ctrl.activate(q, 0.0)
        est = ExternalWrenchEstimator(robot)
        est.reset(q, dq)
        tip, _ = world.peg_pose()
        top, _ = world.hole_frame()
        drop = tip[2] - top[2] + F_PRESS / K_PRESS
        ctrl.add_submovement(Submovement(0.0, 2.0, np.array([0.0, 0.0, -drop]), np.zeros(3)), 0.0)
        errors = []
        truth = np.zeros(6)
        for k in range(4500):
            q, dq, tau_measured = world.joint_state()
            estimate = est.update(q, dq, tau_measured, DT)
            world.step(ctrl.step(q, dq, k * DT).law.tau)
            if k >= 4000:  # settled: the last 0.5 s
                truth = world.contact_wrench()
                errors.append(estimate - truth)
        err = np.abs(np.array(errors)).max(axis=0)
        assert truth[2] == pytest.approx(F_PRESS, abs=1.0)  # ~15 N normal force, pushing the peg up
        assert np.all(err[:3] < 1.0), f"force error {err[:3]} N"
        assert np.all(err[3:] < 0.05), f"moment error {err[3:]} Nm"
