"""The simulated robot and every eda_ros node: ``ros2 launch eda_ros sim.launch.py [ARG:=VALUE ...]``.

Starts ``sim_bridge`` (PyBullet iiwa 14 speaking the interfaces of ``robot_profile``; respawned when it
dies, a simulated restart of the robot stack) and includes
``robot.launch.py`` for the nodes beside it (``impedance_controller``, respawned when it dies as a
driver would be restarted; ``primitive_sequencer`` running ``sequence``; ``trial_recorder`` with
``record:=true``; ``trial_visualizer`` with ``use_visualizer:=true``). With ``calibrated:=true`` the
simulator runs the campaign's calibrated drive and peg friction (the ``simulator:`` of
config/campaign.yaml), the physics of ``eda-ros campaign``.
Arguments: ``ros2 launch eda_ros sim.launch.py --show-args``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, OpaqueFunction
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    "robot_profile": ("kuka_drivers", "robot stack whose interfaces sim_bridge speaks: sim, kuka_drivers, "
                      "lbr_fri_ros2_stack or a profile path"),
    "shape": ("square", "workpiece: square, hexagon, circle or triangle"),
    "sequence": ("protocol", "what primitive_sequencer runs per /eda/assemble goal: protocol or algorithm1"),
    "namespace": ("", "ROS namespace of sim_bridge and the eda_ros nodes, e.g. /robot1"),
    "mode": ("lockstep", "lockstep (the simulator steps on each command) or realtime (1 kHz wall clock)"),
    "calibrated": ("false", "the campaign's calibrated drive and peg friction in the simulator"),
    "use_visualizer": ("false", "start trial_visualizer (/tf, markers for RViz or Foxglove)"),
    "record": ("false", "start trial_recorder (one rosbag2 bag per trial)"),
    "bag_dir": ("bags", "trial_recorder's output directory"),
}
# the nodes beside the robot, in the simulated robot's place
ROBOT_LAUNCH = Path(__file__).resolve().parent / "robot.launch.py"


def _simulator(context: LaunchContext, *_: Any) -> list[Node]:
    calibrated = LaunchConfiguration("calibrated").perform(context)
    if calibrated not in ("true", "false"):
        raise ValueError(f"calibrated: must be true or false, got {calibrated!r}")
    simulator: dict[str, Any] = {}
    if calibrated == "true":
        from eda_ros.learn.space import CampaignConfig

        simulator = dict(CampaignConfig.from_yaml().simulator)
    arg = {name: LaunchConfiguration(name).perform(context)
           for name in ("mode", "shape", "robot_profile", "namespace")}
    # respawned when it dies, as a real robot stack is brought back: the world starts again at its home
    # pose, and the controller follows the restarted clock (x0 re-armed at the measured pose)
    return [Node(package="eda_ros", executable="sim_bridge", name="sim_bridge", output="screen",
                 namespace=arg["namespace"].strip("/") or None, respawn=True, respawn_delay=1.0,
                 parameters=[{"mode": arg["mode"], "workpiece": arg["shape"],
                              "robot_profile": arg["robot_profile"], **simulator}])]


def generate_launch_description() -> LaunchDescription:
    passed = ("robot_profile", "shape", "sequence", "mode", "namespace", "use_visualizer", "record",
              "bag_dir")
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc)
         for name, (default, doc) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_simulator),
           IncludeLaunchDescription(
               PythonLaunchDescriptionSource(str(ROBOT_LAUNCH)),
               launch_arguments={**{n: LaunchConfiguration(n) for n in passed}, "respawn": "true"}.items(),
           )]
    )
