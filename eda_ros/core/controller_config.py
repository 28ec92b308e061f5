"""Parameters of the impedance controller (one schema for the node, the YAML file and the CLI).

6-vectors are X, Y, Z, A, B, C (see :mod:`eda_ros.core.kuka`); SI units.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eda_ros.params import Param, Schema

from .control_law import IIWA14_TORQUE_LIMIT, LawConfig
from .controller import EdaController, SafetyLimits
from .impedance import DAMPING_RATIO_RANGE, CartesianImpedance, JointImpedance
from .kuka import xyzabc_to_core
from .realtime import WAKE_SLICE
from .robot_model import DEFAULT_TCP_FRAME, RobotModel

IIWA14_JOINTS = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]

CONTROLLER_SCHEMA = Schema(
    "impedance_controller",
    [
        Param(
            "robot_profile",
            "str",
            "sim",
            "robot stack: sim, kuka_drivers, lbr_fri_ros2_stack (config/robot_profile_<name>.yaml) or a "
            "YAML path; sets joint names, topics, gravity compensation, rate, start-up checks, limit caps",
        ),
        Param("urdf_path", "str", "", "robot URDF; empty = the shipped iiwa 14"),
        Param("tcp_frame", "str", DEFAULT_TCP_FRAME, "TCP frame of the URDF"),
        Param(
            "joint_names",
            "str_list",
            IIWA14_JOINTS,
            "joint order of the torque command (URDF names; sent under the robot profile's names)",
        ),
        Param(
            "mode",
            "str",
            "realtime",
            "realtime: own 1 kHz thread; lockstep: one command per joint state",
            choices=("realtime", "lockstep"),
        ),
        Param(
            "rate_hz",
            "float",
            1000.0,
            "control rate (realtime mode); the node takes 1 / the robot profile's control_period",
            "Hz",
            10.0,
            5000.0,
        ),
        Param(
            "rt_priority",
            "int",
            80,
            "SCHED_FIFO priority of the realtime loop thread, 0 = normal scheduler",
            "",
            0,
            99,
        ),
        Param(
            "wake_slice",
            "float",
            WAKE_SLICE,
            "longest sleep of the realtime loop thread, 0 = one sleep per period (keeps a virtual CPU "
            "from being descheduled by its host)",
            "s",
            0.0,
            0.01,
        ),
        Param(
            "stiffness",
            "float_list",
            [800.0, 800.0, 800.0, 80.0, 80.0, 80.0],
            "X Y Z [N/m], A B C [Nm/rad]",
            "N/m, Nm/rad",
            0.0,
            20000.0,
            6,
        ),
        Param("damping_ratio", "float_list", [0.7] * 6, "per DOF", "", *DAMPING_RATIO_RANGE, 6),
        Param("stiffness_frame", "str", "tool", "axes of the stiffness", choices=("tool", "world")),
        Param("nullspace_stiffness", "float", 5.0, "posture spring in the null space", "Nm/rad", 0.0, 500.0),
        Param("nullspace_damping_ratio", "float", 0.7, "", "", *DAMPING_RATIO_RANGE),
        Param(
            "max_control_force",
            "float_list",
            [100.0, 100.0, 100.0, 20.0, 20.0, 20.0],
            "per DOF in x0 axes, 0 = off",
            "N, Nm",
            0.0,
            1e4,
            6,
        ),
        Param(
            "max_path_deviation",
            "float_list",
            [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
            "|x0 - x| per DOF beyond which the motion stops, 0 = off",
            "m, rad",
            0.0,
            10.0,
            6,
        ),
        Param("max_cartesian_velocity", "float", 0.5, "TCP speed limit, 0 = off", "m/s", 0.0, 10.0),
        Param(
            "max_cartesian_angular_velocity",
            "float",
            5.0,
            "TCP angular speed limit, 0 = off",
            "rad/s",
            0.0,
            50.0,
        ),
        Param("torque_limit", "float_list", IIWA14_TORQUE_LIMIT.tolist(), "per joint", "Nm", 0.0, 1e4),
        Param("torque_rate_limit", "float_list", [10000.0] * 7, "per joint", "Nm/s", 1.0, 1e7),
        Param("compensate_coriolis", "bool", True, "add C(q, dq) dq"),
        Param(
            "compensate_gravity",
            "bool",
            True,
            "add g(q); the node takes it from the robot profile (not robot_compensates_gravity)",
        ),
        Param(
            "joint_limit_margin",
            "float",
            0.1,
            "joint-limit avoidance starts this far from a limit",
            "rad",
            0.0,
            1.0,
        ),
        Param("joint_limit_stiffness", "float", 200.0, "joint-limit avoidance spring", "Nm/rad", 0.0, 1e4),
        Param(
            "watchdog_timeout",
            "float",
            0.01,
            "no joint state for this long stops commanding",
            "s",
            0.001,
            10.0,
        ),
        Param("state_publish_rate", "float", 100.0, "controller_state rate", "Hz", 1.0, 1000.0),
        Param(
            "stale_stamp_tolerance",
            "float",
            1.0,
            "primitives starting this far in the past are rejected",
            "s",
            0.0,
            3600.0,
        ),
        Param("autostart", "bool", True, "configure and activate on start (no lifecycle CLI needed)"),
    ],
)


def impedance_from_params(values: dict[str, Any]) -> CartesianImpedance:
    """The configured impedance (core order)."""
    return CartesianImpedance(
        xyzabc_to_core(values["stiffness"]),
        xyzabc_to_core(values["damping_ratio"]),
        frame=values["stiffness_frame"],
    )


def limits_from_params(values: dict[str, Any]) -> SafetyLimits:
    """The configured Sunrise-style limits (core order)."""
    return SafetyLimits(
        xyzabc_to_core(values["max_path_deviation"]),
        values["max_cartesian_velocity"],
        values["max_cartesian_angular_velocity"],
    )


def law_config_from_params(values: dict[str, Any], n: int) -> LawConfig:
    """The law's configuration; torque limits must have one value per joint."""
    for key in ("torque_limit", "torque_rate_limit"):
        if len(values[key]) != n:
            raise ValueError(f"{key}: expected {n} values (one per joint), got {len(values[key])}")
    ns = values["nullspace_stiffness"]
    return LawConfig(
        dt=1.0 / values["rate_hz"],
        torque_limit=np.array(values["torque_limit"]),
        torque_rate_limit=np.array(values["torque_rate_limit"]),
        max_control_force=xyzabc_to_core(values["max_control_force"]),
        compensate_coriolis=values["compensate_coriolis"],
        compensate_gravity=values["compensate_gravity"],
        nullspace=JointImpedance(ns, values["nullspace_damping_ratio"]) if ns > 0.0 else None,
        joint_limit_margin=values["joint_limit_margin"],
        joint_limit_stiffness=values["joint_limit_stiffness"],
    )


def build_controller(values: dict[str, Any]) -> EdaController:
    """Robot model and controller from validated parameters."""
    robot = RobotModel.from_urdf(values["urdf_path"] or None, values["tcp_frame"])
    if len(values["joint_names"]) != robot.n or set(values["joint_names"]) != set(robot.joint_names):
        raise ValueError(
            f"joint_names: must name the model's joints {robot.joint_names}, got {values['joint_names']}"
        )
    return EdaController(
        robot,
        impedance_from_params(values),
        law_config_from_params(values, robot.n),
        limits_from_params(values),
    )
