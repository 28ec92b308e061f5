"""When the impedance controller may start commanding a robot, and what it sends when it stops.

:class:`ActivationGate` holds the start-up checks of the robot profile (:mod:`eda_ros.core.startup_checks`):
the joint-state period (realtime only: in lockstep the simulator's stamps are its steps), the external
wrench at activation, and the first command against the hold torque. The hold torque is what a robot
keeps applying safely once we go quiet (neither stack times out a ROS command): g(q) when the controller
compensates gravity (the simulator), 0 when the robot does (FRI torque mode adds it to its own model).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.startup_checks import external_wrench_error, first_command_error, state_period_error
from eda_ros.nodes.robot_io import FriState
from eda_ros.robot_profile import RobotProfile, cap_limit
from eda_ros_msgs.msg import CartesianImpedance as ImpedanceMsg


class ActivationGate:
    """The profile's start-up checks for one activation."""

    def __init__(self, profile: RobotProfile, check_period: bool) -> None:
        self.profile = profile
        self.check_period = check_period
        # (stamp [s], states received by then) of the states the controller looked at
        self.stamps: deque[tuple[float, int]] = deque(maxlen=profile.checks.period_samples)
        self.waiting_for = ""  # what the last verdict waited for ("" = nothing)

    def note_state(self, t: float, count: int) -> None:
        """The controller takes a joint state stamped ``t`` [s], the ``count``-th received."""
        self.stamps.append((t, count))

    def verdict(
        self, wrench: NDArray[np.float64] | None, topic: str, fri: FriState | None = None
    ) -> str | None:
        """None while waiting (too few states, no wrench yet from ``topic``, no FRI state; see
        :attr:`waiting_for`), "" when commanding may start, else why it must not."""
        checks = self.profile.checks
        if fri is not None:
            error = fri.error(self.profile.control_period, checks.period_tolerance)
            if error is None:
                self.waiting_for = f"the FRI state on {fri.topic}"
                return None
            if error:
                return error
        if self.check_period:
            if len(self.stamps) < checks.period_samples:
                self.waiting_for = f"{checks.period_samples} joint states to measure their period"
                return None
            stamps, counts = zip(*self.stamps, strict=True)
            error = state_period_error(stamps, self.profile.control_period, checks.period_tolerance, counts)
            if error:
                return error
        if checks.max_external_force > 0.0 or checks.max_external_torque > 0.0:
            if wrench is None:
                self.waiting_for = f"the external wrench on {topic}"
                return None
            error = external_wrench_error(wrench, checks.max_external_force, checks.max_external_torque)
            if error:
                return error
        self.waiting_for = ""
        return ""

    @staticmethod
    def first_command(
        tau: NDArray[np.float64], hold: NDArray[np.float64], rate_limit: NDArray[np.float64], period: float
    ) -> str:
        """"" if the first command (n,) [Nm] is within one torque-rate step of the hold torque."""
        return first_command_error(tau, hold, rate_limit, period)


def cap_impedance_limits(msg: ImpedanceMsg, profile: RobotProfile) -> None:
    """Cap the limits an impedance message asks for (X Y Z A B C, 0 = no limit) at the profile's caps,
    in place: a sequencer's defaults cannot raise what a real-robot profile allows."""
    for key in ("max_path_deviation", "max_control_force"):
        if key in profile.limits:
            setattr(msg, key, cap_limit(key, [float(v) for v in getattr(msg, key)], profile.limits[key]))
    for key in ("max_cartesian_velocity", "max_cartesian_angular_velocity"):
        if key in profile.limits:
            setattr(msg, key, cap_limit(key, float(getattr(msg, key)), profile.limits[key]))
