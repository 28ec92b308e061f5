"""The pose check before a trial on the robot (``eda_ros.campaign.start_check``), with the poses a
campaign meets: the simulator's home, the end of LIFT, a peg left in the hole, a robot jogged away."""

from __future__ import annotations

import numpy as np

from eda_ros.campaign.start_check import PEG_CLEARANCE, START_TOLERANCE, start_problem
from eda_ros.commands.campaign import ROBOT_LIFT_DISTANCE
from eda_ros.core.robot_model import RobotModel
from eda_ros.nodes.primitive_sequencer import SequencerNodeConfig
from eda_ros.sequencer import SEQUENCES
from sim_bridge.config import SimConfig

HOLE = np.array(SequencerNodeConfig.from_values({}).hole_position)
PROTOCOL = SEQUENCES["protocol"][1].from_values({})
START_OFFSET = np.array(PROTOCOL.start_offset)


def test_the_poses_a_campaign_starts_its_trials_from_pass() -> None:
    home, _ = RobotModel.from_urdf().tcp_pose(np.array(SimConfig.from_yaml().q_home))
    lifted = HOLE + np.array([0.0, 0.0, ROBOT_LIFT_DISTANCE - PROTOCOL.final_depth])
    for tcp in (home, lifted, HOLE + START_OFFSET):
        assert start_problem(tcp, HOLE, START_OFFSET) == "", tcp


def test_a_peg_in_the_hole_is_too_low() -> None:
    in_hole = HOLE - np.array([0.0, 0.0, 0.0215])
    assert start_problem(in_hole, HOLE, START_OFFSET) == (
        f"the TCP is at z 128.5 mm, {21.5 + 1e3 * PEG_CLEARANCE:.1f} mm too low: lift the peg out")


def test_a_robot_far_from_the_start_pose_is_named_with_its_distance() -> None:
    start = HOLE + START_OFFSET
    away = start + np.array([0.0, START_TOLERANCE + 0.05, 0.0])
    assert start_problem(away, HOLE, START_OFFSET) == (
        "the TCP is 300 mm from the start position (595, 20, 171) mm, more than 250 mm: jog the robot "
        "near it")
    assert start_problem(away, HOLE, START_OFFSET, tolerance=0.31) == ""
