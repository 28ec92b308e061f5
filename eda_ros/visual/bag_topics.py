"""The visual topics of an in-process trial, for its bag: what ``trial_visualizer`` publishes over DDS.

Once, at the first step: ``/robot_description``, ``/tf_static`` (world -> hole, the simulator's true hole)
and ``/eda/visual/fixture``; then every 1/``rate_hz`` s of sim time ``/tf`` and ``/eda/visual/markers``.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from eda_ros.controller.eda_controller import ControllerOutput
from eda_ros.core.robot_model import RobotModel, default_urdf_path
from eda_ros.visual import ros_visuals
from eda_ros.visual.fixture import fixture
from eda_ros.visual.sampler import step_sample
from eda_ros.visual.scene import link_poses
from sim_bridge.world import SimWorld


class VisualTopics:
    """(topic, message) pairs of the visual topics for one trial, ``rate_hz`` [Hz] of sim time."""

    def __init__(self, rate_hz: float = ros_visuals.VISUAL_RATE) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz: expected a positive rate [Hz], got {rate_hz!r}")
        self.period = 1.0 / rate_hz
        self.robot = RobotModel.from_urdf()
        self._data = self.robot.model.createData()
        self._next: float | None = None

    def messages(self, t: float, stamp: Time, world: SimWorld, out: ControllerOutput, wrench: np.ndarray,
                 state: str) -> list[tuple[str, object]]:
        """The messages due at sim time ``t`` [s] (none between two periods)."""
        msgs: list[tuple[str, object]] = []
        if self._next is None:
            hole_p, _ = world.hole_frame()
            R = world.hole_rotation()
            fx = fixture(world.workpiece.name, hole_p, float(np.arctan2(R[1, 0], R[0, 0])))
            msgs += [
                ("/robot_description", String(data=ros_visuals.robot_description(default_urdf_path()))),
                ("/tf_static", TFMessage(transforms=[
                    ros_visuals.transform(ros_visuals.WORLD, "hole", fx.hole_p, fx.hole_R, stamp)])),
                (ros_visuals.FIXTURE_TOPIC, ros_visuals.marker_array(
                    ros_visuals.workpiece_markers(fx.workpiece, fx.hole_p, fx.hole_R, fx.table, stamp))),
            ]
        elif t < self._next:
            return msgs
        self._next = t + self.period - 1e-9
        s = step_sample(t, world, out, wrench, state)
        poses = link_poses(self.robot.model, self._data, s.q)
        msgs.append(("/tf", ros_visuals.tf_message(poses, stamp, (s.p0, s.R0))))
        markers = ros_visuals.sample_markers(s, stamp)
        msgs.append((ros_visuals.MARKERS_TOPIC, ros_visuals.marker_array(markers)))
        return msgs
