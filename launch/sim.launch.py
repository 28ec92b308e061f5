"""The simulated robot and every eda_ros node: ``ros2 launch eda_ros sim.launch.py [ARG:=VALUE ...]``.

Starts ``sim_bridge`` (PyBullet iiwa 14 under ``robot_profile``), ``impedance_controller``,
``primitive_sequencer`` (running ``sequence``), ``trial_recorder`` (``record:=true``) and
``trial_visualizer`` (``use_visualizer:=true``). The controller is respawned when it dies, as a driver
would be restarted. With ``calibrated:=true`` the simulator runs the campaign's calibrated drive and
peg friction (the ``simulator:`` of config/campaign.yaml), the physics of ``eda-ros campaign``.
Arguments: ``ros2 launch eda_ros sim.launch.py --show-args``.
"""

from __future__ import annotations

from typing import Any

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    "robot_profile": ("kuka_drivers", "robot stack whose interfaces sim_bridge speaks: sim, kuka_drivers, "
                      "lbr_fri_ros2_stack or a profile path"),
    "shape": ("square", "workpiece: square, hexagon, circle or triangle"),
    "sequence": ("protocol", "what primitive_sequencer runs per /eda/assemble goal: protocol or algorithm1"),
    "mode": ("lockstep", "lockstep (the simulator steps on each command) or realtime (1 kHz wall clock)"),
    "calibrated": ("false", "the campaign's calibrated drive and peg friction in the simulator"),
    "use_visualizer": ("false", "start trial_visualizer (/tf, markers for RViz or Foxglove)"),
    "record": ("false", "start trial_recorder (one rosbag2 bag per trial)"),
    "bag_dir": ("bags", "trial_recorder's output directory"),
}


def _nodes(context: LaunchContext, *_: Any) -> list[Node]:
    from eda_ros.sequencer import SEQUENCES

    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    if arg["sequence"] not in SEQUENCES:
        raise ValueError(f"sequence: must be one of {', '.join(SEQUENCES)}, got {arg['sequence']!r}")
    if arg["calibrated"] not in ("true", "false"):
        raise ValueError(f"calibrated: must be true or false, got {arg['calibrated']!r}")
    simulator: dict[str, Any] = {}
    if arg["calibrated"] == "true":
        from eda_ros.learn.space import CampaignConfig

        simulator = dict(CampaignConfig.from_yaml().simulator)
    controller = dict(SEQUENCES[arg["sequence"]][0].CONTROLLER_VALUES)
    profile = arg["robot_profile"]
    return [
        Node(package="eda_ros", executable="sim_bridge", name="sim_bridge", output="screen",
             parameters=[{"mode": arg["mode"], "workpiece": arg["shape"], "robot_profile": profile,
                          **simulator}]),
        Node(package="eda_ros", executable="impedance_controller", name="impedance_controller",
             output="screen", respawn=True, respawn_delay=1.0,
             parameters=[{"mode": arg["mode"], "robot_profile": profile, **controller}]),
        Node(package="eda_ros", executable="primitive_sequencer", name="primitive_sequencer",
             output="screen", parameters=[{"shape": arg["shape"], "sequence": arg["sequence"]}]),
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
