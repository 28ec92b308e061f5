"""The eda_ros nodes beside a running robot driver: ``ros2 launch eda_ros robot.launch.py
robot_profile:=kuka_drivers|lbr_fri_ros2_stack [ARG:=VALUE ...]``.

Start the driver first (docs/robot_kuka_drivers.md, docs/robot_lbr_fri_ros2_stack.md). This starts
``impedance_controller`` (realtime, under ``robot_profile``), ``primitive_sequencer`` (running
``sequence``: protocol for ``eda-ros campaign --backend ros``), and on request ``trial_recorder`` and
``trial_visualizer``. The controller is not respawned: after a fault on a real robot, the person beside
it decides (docs/robot_campaign.md). Arguments: ``ros2 launch eda_ros robot.launch.py --show-args``.
"""

from __future__ import annotations

from typing import Any

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    "robot_profile": ("kuka_drivers", "the running driver: kuka_drivers, lbr_fri_ros2_stack or a profile"),
    "shape": ("square", "workpiece name recorded in the results"),
    "sequence": ("protocol", "what primitive_sequencer runs per /eda/assemble goal: protocol or algorithm1"),
    "hole_position": ("[0.58, 0.0, 0.15]", "the taught hole entry centre in the robot's base frame [m]"),
    "use_visualizer": ("false", "start trial_visualizer (/tf, markers for RViz or Foxglove)"),
    "record": ("false", "start trial_recorder (one rosbag2 bag per trial)"),
    "bag_dir": ("bags", "trial_recorder's output directory"),
}


def _nodes(context: LaunchContext, *_: Any) -> list[Node]:
    import yaml

    from eda_ros.robot_profile import load_profile
    from eda_ros.sequencer import SEQUENCES

    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    if arg["sequence"] not in SEQUENCES:
        raise ValueError(f"sequence: must be one of {', '.join(SEQUENCES)}, got {arg['sequence']!r}")
    profile = load_profile(arg["robot_profile"]).name  # a profile that does not exist stops the launch here
    hole = yaml.safe_load(arg["hole_position"])
    if not (isinstance(hole, list) and len(hole) == 3 and all(isinstance(v, int | float) for v in hole)):
        raise ValueError(f"hole_position: need [x, y, z] in m, got {arg['hole_position']!r}")
    controller = dict(SEQUENCES[arg["sequence"]][0].CONTROLLER_VALUES)
    return [
        Node(package="eda_ros", executable="impedance_controller", name="impedance_controller",
             output="screen", parameters=[{"mode": "realtime", "robot_profile": arg["robot_profile"],
                                           **controller}]),
        Node(package="eda_ros", executable="primitive_sequencer", name="primitive_sequencer",
             output="screen", parameters=[{"shape": arg["shape"], "sequence": arg["sequence"],
                                           "hole_position": [float(v) for v in hole]}]),
        Node(package="eda_ros", executable="trial_recorder", name="trial_recorder", output="screen",
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[{"output_dir": arg["bag_dir"], "robot_profile": profile}]),
        Node(package="eda_ros", executable="trial_visualizer", name="trial_visualizer", output="screen",
             condition=IfCondition(LaunchConfiguration("use_visualizer")),
             parameters=[{"workpiece": arg["shape"]}]),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc)
         for name, (default, doc) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)]
    )
