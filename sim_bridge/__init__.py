"""sim_bridge: PyBullet simulation of the iiwa 14 with a peg and a peg-in-hole fixture.

The only package of eda_ros that imports PyBullet. ``SimWorld`` is the in-process, ROS-free API.
"""

from sim_bridge.config import SimConfig
from sim_bridge.workpieces import Workpiece, load_workpieces
from sim_bridge.world import SimWorld

__all__ = ["SimConfig", "SimWorld", "Workpiece", "load_workpieces"]
