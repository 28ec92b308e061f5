"""Parameters of the impedance controller: one declaration for the node, the YAML file, the CLI and the
docs (:class:`ControllerConfig`).

6-vectors are X, Y, Z, A, B, C (see :mod:`eda_ros.core.kuka`); SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eda_ros.controller.eda_controller import EdaController, SafetyLimits
from eda_ros.core.control_law import IIWA14_TORQUE_LIMIT, LawConfig
from eda_ros.core.impedance import DAMPING_RATIO_RANGE, CartesianImpedance, JointImpedance
from eda_ros.core.kuka import xyzabc_to_core
from eda_ros.core.realtime import WAKE_SLICE
from eda_ros.core.robot_model import DEFAULT_TCP_FRAME, RobotModel
from eda_ros.params import Config, param

IIWA14_JOINTS = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
_ZETA_LOW, _ZETA_HIGH = DAMPING_RATIO_RANGE


@dataclass(frozen=True)
class ControllerConfig(Config):
    """The impedance controller's parameters, validated on construction."""

    COMPONENT = "impedance_controller"

    robot_profile: str = param(
        "sim",
        "robot stack: sim, kuka_drivers, lbr_fri_ros2_stack (config/robot_profile_<name>.yaml) or a "
        "YAML path; sets joint names, topics, gravity compensation, rate, start-up checks, limit caps",
    )
    urdf_path: str = param("", "robot URDF; empty = the shipped iiwa 14")
    tcp_frame: str = param(DEFAULT_TCP_FRAME, "TCP frame of the URDF")
    joint_names: tuple[str, ...] = param(
        IIWA14_JOINTS, "joint order of the torque command (URDF names; sent under the robot profile's names)"
    )
    mode: str = param(
        "realtime",
        "realtime: own 1 kHz thread; lockstep: one command per joint state",
        choices=("realtime", "lockstep"),
    )
    rate_hz: float = param(
        1000.0,
        "control rate (realtime mode); the node takes 1 / the robot profile's control_period",
        "Hz",
        10.0,
        5000.0,
    )
    rt_priority: int = param(
        80, "SCHED_FIFO priority of the realtime loop thread, 0 = normal scheduler", "", 0, 99
    )
    wake_slice: float = param(
        WAKE_SLICE,
        "longest sleep of the realtime loop thread, 0 = one sleep per period (keeps a virtual CPU "
        "from being descheduled by its host)",
        "s",
        0.0,
        0.01,
    )
    stiffness: tuple[float, ...] = param(
        [800.0, 800.0, 800.0, 80.0, 80.0, 80.0], "X Y Z, A B C", "N/m, Nm/rad", 0.0, 20000.0, 6
    )
    damping_ratio: tuple[float, ...] = param([0.7] * 6, "per DOF", "", _ZETA_LOW, _ZETA_HIGH, 6)
    stiffness_frame: str = param("tool", "axes of the stiffness", choices=("tool", "world"))
    nullspace_stiffness: float = param(5.0, "posture spring in the null space", "Nm/rad", 0.0, 500.0)
    nullspace_damping_ratio: float = param(
        0.7, "damping ratio of the posture spring", "", _ZETA_LOW, _ZETA_HIGH
    )
    max_control_force: tuple[float, ...] = param(
        [100.0, 100.0, 100.0, 20.0, 20.0, 20.0], "per DOF in x0 axes, 0 = off", "N, Nm", 0.0, 1e4, 6
    )
    max_path_deviation: tuple[float, ...] = param(
        [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
        "|x0 - x| per DOF beyond which the motion stops, 0 = off",
        "m, rad",
        0.0,
        10.0,
        6,
    )
    max_cartesian_velocity: float = param(0.5, "TCP speed limit, 0 = off", "m/s", 0.0, 10.0)
    max_cartesian_angular_velocity: float = param(5.0, "TCP angular speed limit, 0 = off", "rad/s", 0.0, 50.0)
    torque_limit: tuple[float, ...] = param(IIWA14_TORQUE_LIMIT.tolist(), "per joint", "Nm", 0.0, 1e4)
    torque_rate_limit: tuple[float, ...] = param([10000.0] * 7, "per joint", "Nm/s", 1.0, 1e7)
    compensate_coriolis: bool = param(True, "add C(q, dq) dq")
    compensate_gravity: bool = param(
        True, "add g(q); the node takes it from the robot profile (not robot_compensates_gravity)"
    )
    joint_limit_margin: float = param(
        0.1, "joint-limit avoidance starts this far from a limit", "rad", 0.0, 1.0
    )
    joint_limit_stiffness: float = param(200.0, "joint-limit avoidance spring", "Nm/rad", 0.0, 1e4)
    joint_limit_damping_ratio: float = param(
        0.7, "damping ratio of the joint-limit avoidance spring (D = 2 xi sqrt(K M_ii))", "", _ZETA_LOW,
        _ZETA_HIGH
    )
    watchdog_timeout: float = param(
        0.01, "no joint state for this long stops commanding", "s", 0.001, 10.0
    )
    state_publish_rate: float = param(100.0, "controller_state rate", "Hz", 1.0, 1000.0)
    stale_stamp_tolerance: float = param(
        1.0, "primitives starting this far in the past are rejected", "s", 0.0, 3600.0
    )
    autostart: bool = param(True, "configure and activate on start (no lifecycle CLI needed)")

    def impedance(self) -> CartesianImpedance:
        """The configured impedance (core order)."""
        return CartesianImpedance(
            xyzabc_to_core(self.stiffness), xyzabc_to_core(self.damping_ratio), frame=self.stiffness_frame
        )

    def limits(self) -> SafetyLimits:
        """The configured Sunrise-style limits (core order)."""
        return SafetyLimits(
            xyzabc_to_core(self.max_path_deviation),
            self.max_cartesian_velocity,
            self.max_cartesian_angular_velocity,
        )

    def law_config(self, n: int) -> LawConfig:
        """The law's configuration; torque limits must have one value per joint."""
        for key in ("torque_limit", "torque_rate_limit"):
            if len(getattr(self, key)) != n:
                raise ValueError(f"{key}: expected {n} values (one per joint), got {len(getattr(self, key))}")
        ns = self.nullspace_stiffness
        return LawConfig(
            dt=1.0 / self.rate_hz,
            torque_limit=np.array(self.torque_limit),
            torque_rate_limit=np.array(self.torque_rate_limit),
            max_control_force=xyzabc_to_core(self.max_control_force),
            compensate_coriolis=self.compensate_coriolis,
            compensate_gravity=self.compensate_gravity,
            nullspace=JointImpedance(ns, self.nullspace_damping_ratio) if ns > 0.0 else None,
            joint_limit_margin=self.joint_limit_margin,
            joint_limit_stiffness=self.joint_limit_stiffness,
            joint_limit_damping_ratio=self.joint_limit_damping_ratio,
        )


CONTROLLER_SCHEMA = ControllerConfig.schema()


def build_controller(config: ControllerConfig) -> EdaController:
    """Robot model and controller of ``config``."""
    robot = RobotModel.from_urdf(config.urdf_path or None, config.tcp_frame)
    if len(config.joint_names) != robot.n or set(config.joint_names) != set(robot.joint_names):
        raise ValueError(
            f"joint_names: must name the model's joints {robot.joint_names}, got {list(config.joint_names)}"
        )
    return EdaController(robot, config.impedance(), config.law_config(robot.n), config.limits())
