"""The eda_ros nodes beside a running robot driver: ``ros2 launch eda_ros robot.launch.py
robot_profile:=kuka_drivers|lbr_fri_ros2_stack [ARG:=VALUE ...]``.

Start the driver first (docs/robot_kuka_drivers.md, docs/robot_lbr_fri_ros2_stack.md). This starts
``impedance_controller`` (under ``robot_profile``), ``primitive_sequencer`` (running ``sequence``:
protocol for ``eda-ros campaign --backend ros``), and on request ``trial_recorder`` and
``trial_visualizer``. On a real robot the controller is not respawned: after a fault the person beside
it decides (docs/robot_campaign.md); ``sim.launch.py`` includes this file with ``respawn:=true``.
Arguments: ``ros2 launch eda_ros robot.launch.py --show-args``.
"""

from __future__ import annotations

from typing import Any

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    "robot_profile": ("kuka_drivers", "the robot stack: kuka_drivers, lbr_fri_ros2_stack, sim or a profile"),
    "shape": ("square", "workpiece name recorded in the results"),
    "sequence": ("protocol", "what primitive_sequencer runs per /eda/assemble goal: protocol or algorithm1"),
    "hole_position": ("[0.58, 0.0, 0.15]", "the taught hole entry centre in the robot's base frame [m]"),
    "namespace": ("", "ROS namespace of the eda_ros nodes, e.g. /robot1 (eda-ros campaign --namespace); "
                  "the driver's topics are the robot profile's"),
    "mode": ("realtime", "the controller's loop: realtime (1 kHz) or lockstep (with sim_bridge)"),
    "respawn": ("false", "restart impedance_controller when it dies (a simulated driver restart)"),
    "use_visualizer": ("false", "start trial_visualizer (/tf, markers for RViz or Foxglove)"),
    "record": ("false", "start trial_recorder (one rosbag2 bag per trial)"),
    "bag_dir": ("bags", "trial_recorder's output directory"),
}


def _flag(name: str, value: str) -> bool:
    if value not in ("true", "false"):
        raise ValueError(f"{name}: must be true or false, got {value!r}")
    return value == "true"


def _nodes(context: LaunchContext, *_: Any) -> list[Node]:
    import yaml

    from eda_ros.robot_profile import load_profile
    from eda_ros.sequencer import SEQUENCES

    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    if arg["sequence"] not in SEQUENCES:
        raise ValueError(f"sequence: must be one of {', '.join(SEQUENCES)}, got {arg['sequence']!r}")
    if arg["mode"] not in ("realtime", "lockstep"):
        raise ValueError(f"mode: must be realtime or lockstep, got {arg['mode']!r}")
    load_profile(arg["robot_profile"])  # a profile that does not exist stops the launch here, named
    hole = yaml.safe_load(arg["hole_position"])
    if not (isinstance(hole, list) and len(hole) == 3 and all(isinstance(v, int | float) for v in hole)):
        raise ValueError(f"hole_position: need [x, y, z] in m, got {arg['hole_position']!r}")
    respawn = _flag("respawn", arg["respawn"])
    ns = arg["namespace"].strip("/") or None
    controller = dict(SEQUENCES[arg["sequence"]][0].CONTROLLER_VALUES)
    return [
        Node(package="eda_ros", executable="impedance_controller", name="impedance_controller",
             namespace=ns, output="screen", respawn=respawn, respawn_delay=1.0 if respawn else 0.0,
             parameters=[{"mode": arg["mode"], "robot_profile": arg["robot_profile"], **controller}]),
        Node(package="eda_ros", executable="primitive_sequencer", name="primitive_sequencer",
             namespace=ns, output="screen", parameters=[{"shape": arg["shape"], "sequence": arg["sequence"],
                                           "hole_position": [float(v) for v in hole]}]),
        Node(package="eda_ros", executable="trial_recorder", name="trial_recorder", namespace=ns,
             output="screen",
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[{"output_dir": arg["bag_dir"], "robot_profile": arg["robot_profile"]}]),
        Node(package="eda_ros", executable="trial_visualizer", name="trial_visualizer", namespace=ns,
             output="screen",
             condition=IfCondition(LaunchConfiguration("use_visualizer")),
             parameters=[{"workpiece": arg["shape"]}]),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc)
         for name, (default, doc) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)]
    )
