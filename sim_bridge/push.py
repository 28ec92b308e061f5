"""A minimal Cartesian impedance law that pushes the peg straight down along the hole axis.

For simulator tests and benchmarks only (the real controller is ``eda_ros.core.control_law``):
tau = J^T (K (x0 - x) - D J dq) + g - d_joint dq, with the orientation error ``log3(R0 R^T)`` and the
virtual point x0 moving at ``speed`` [m/s] from the start pose to ``overshoot`` [m] below the hole floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from eda_ros.core import so3
from eda_ros.core.robot_model import RobotModel
from sim_bridge.world import SimWorld


@dataclass(frozen=True)
class PushGains:
    """Gains: translational K [N/m], D [Ns/m]; rotational K [Nm/rad], D [Nms/rad]; joint damping [Nms/rad].

    The rotational damping must stay below ~2 I / dt for the wrist (I ~ 1e-3 kg m^2 about the peg axis):
    with dt = 1 ms, 4 Nms/rad makes the explicit loop unstable, 0.4 is fine.
    """

    k_trans: float = 2000.0
    d_trans: float = 120.0
    k_rot: float = 50.0
    d_rot: float = 0.4
    d_joint: float = 0.5


class StraightPush:
    """Drives ``SimWorld``'s peg straight down (along the hole axis, from where it starts) with a moving
    impedance set point that ends ``overshoot`` below the hole floor's height; ``offset`` [m] is added to
    the set point (e.g. to drag the peg sideways)."""

    def __init__(self, world: SimWorld, robot: RobotModel | None = None, gains: PushGains | None = None,
                 speed: float = 0.025, overshoot: float = 0.005) -> None:
        self.world = world
        self.robot = robot if robot is not None else RobotModel.from_urdf(world.config.urdf_path())
        self.gains = gains if gains is not None else PushGains()
        q, dq, _ = world.joint_state()
        st = self.robot.update(q, dq)
        self.p_start = st.p.copy()
        self.R0 = st.R.copy()
        hole_p, _ = world.hole_frame()
        axis = world.hole_rotation()[:, 2]
        travel = float(np.dot(self.p_start - hole_p, axis)) + world.workpiece.hole_depth + overshoot
        self.p_goal = self.p_start - travel * axis
        self.offset: NDArray[np.float64] = np.zeros(3)
        self.duration = float(np.linalg.norm(self.p_goal - self.p_start)) / speed

    def set_point(self, t: float) -> NDArray[np.float64]:
        """Virtual position x0(t) [m] at time ``t`` [s]."""
        s = min(1.0, max(0.0, t / self.duration))
        return self.p_start + s * (self.p_goal - self.p_start) + self.offset

    def torque(self) -> NDArray[np.float64]:
        """Joint torques [Nm] for the current world state and time."""
        g = self.gains
        q, dq, _ = self.world.joint_state()
        st = self.robot.update(q, dq)
        v = st.J @ dq
        force = g.k_trans * (self.set_point(self.world.time) - st.p) - g.d_trans * v[:3]
        moment = g.k_rot * so3.log3(self.R0 @ st.R.T) - g.d_rot * v[3:]
        return st.J.T @ np.concatenate([force, moment]) + st.g - g.d_joint * dq

    def run(self, seconds: float) -> None:
        """Step the world for ``seconds`` [s] under this law."""
        for _ in range(int(round(seconds / self.world.config.timestep))):
            self.world.step(self.torque())
