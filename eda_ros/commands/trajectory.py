"""``eda-ros trajectory``: a submovement plus an oscillation on the iiwa 14 model, printed as a table.

The robot is the Pinocchio model of the shipped URDF integrated with its own rigid-body dynamics (no
contact); the table shows x0, the TCP, the commanded wrench and the joint torques of the EDA law.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from eda_ros.core.control_law import ImpedanceLaw, LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.robot_model import RobotModel
from eda_ros.core.validation import positive
from eda_ros.primitives import Oscillation, Submovement, VirtualTrajectory

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])  # [rad]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the trajectory printout."""
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s] (default 2)")
    parser.add_argument("--every", type=float, default=0.1, help="print period [s] (default 0.1)")
    parser.add_argument("--stiffness", type=float, default=800.0, help="translational stiffness [N/m]")


def run(args: argparse.Namespace) -> int:
    """Print the table; returns 0."""
    duration = positive("--duration", args.duration)
    every = positive("--every", args.every)
    k = positive("--stiffness", args.stiffness)
    robot = RobotModel.from_urdf()
    law = ImpedanceLaw(robot, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    q, dq = Q_HOME.copy(), np.zeros(robot.n)
    law.reset(q)
    p, R = robot.tcp_pose(q)
    traj = VirtualTrajectory(p, R)
    traj.add_submovement(Submovement(0.2, 1.0, np.array([0.0, 0.05, -0.04]), frame="world", id=1), 0.0)
    traj.add_oscillation(
        Oscillation(
            0.2,
            np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.05]),
            4.5,
            rise_time=0.2,
            fall_time=0.2,
            duration=1.2,
            frame="tool",
            id=2,
        )
    )
    Z = CartesianImpedance(np.array([k, k, k, 100.0, 100.0, 100.0]), np.full(6, 0.7))
    data = robot.model.createData()
    dt = law.config.dt
    stride = max(1, int(round(every / dt)))
    print("Submovement 1: 0.05 m along +y, 0.04 m along -z over 1.0 s (minimum jerk), from t = 0.2 s")
    print("Oscillation 2: 0.05 rad about tool z at 4.5 Hz, 0.2 s rise and fall, from t = 0.2 s")
    print(f"Impedance: K = {k:g} N/m, 100 Nm/rad, damping ratio 0.7 (tool frame)\n")
    print(f"{'t [s]':>6} {'x0 y,z [mm]':>16} {'tcp y,z [mm]':>16} {'|F| [N]':>8}  tau [Nm]")
    for step in range(int(round(duration / dt)) + 1):
        t = step * dt
        x0 = traj.evaluate(t)
        out, _ = law.compute(q, dq, x0.p, x0.R, x0.twist, Z)
        if step % stride == 0:
            tcp, _ = robot.tcp_pose(q)
            print(
                f"{t:6.2f} {1e3 * (x0.p[1] - p[1]):8.2f}{1e3 * (x0.p[2] - p[2]):8.2f} "
                f"{1e3 * (tcp[1] - p[1]):8.2f}{1e3 * (tcp[2] - p[2]):8.2f} "
                f"{np.linalg.norm(out.wrench[:3]):8.2f}  "
                + " ".join(f"{v:7.2f}" for v in out.tau)
            )
        dq = dq + dt * pin.aba(robot.model, data, q, dq, out.tau)
        q = q + dt * dq
    return 0
