"""The authors' real-robot campaign protocol (KUKA Sunrise application of the EDA peg-in-hole campaign) as
a ROS-free state machine beside Algorithm 1.

The steps, as the authors' robot application runs each trial (:data:`PROTOCOL_SCHEMA` gives every
number with its source; ``config/campaign_protocol.yaml`` holds overrides):

- START (ours): from the simulator's home pose to the fixed start pose above the workpiece, position
  controlled. The authors' start pose is not published: ours holds the peg tilted by ``start_incline``
  so that its leading edge meets the workpiece during TOUCH.
- DESCEND (step 1): linear move ``descend_distance`` down along world z, position controlled, slow.
- TOUCH (step 2): linear move ``touch_displacement`` in world, position controlled, slow, ending on the
  spatial force condition |F| >= ``touch_force`` (the move's break condition); then WAIT ``wait_time``.
- ALIGN (step 3): the trial's impedance Z (``align_stiffness``, ``align_damping``) takes over at the
  measured pose; linear move to the taught final pose of the peg in the hole, ``align_overshoot``
  deeper, which also turns the peg upright.
- INSERT (step 4): linear move ``insert_distance`` down along world z under Z with the sine overlay on A
  (force-type ``oscillation_amplitude`` at ``oscillation_frequency``); Z's rotational damping is
  Sunrise's default ``insert_rotational_damping`` here. x0 starts at the measured position, or where
  step 3's move ended (``insert_start``). Ends early on |F . tool z| >= ``insert_force`` (the move's
  break condition, along the measured TCP's z).
- HOLD (step 5): the robot stops where it is for ``hold_time``; then the depth is judged (success at
  ``success_depth``, partial success at ``partial_depth``).
- LIFT (step 6): linear move ``lift_distance`` up under a fixed impedance (0 = stay).

Position control is a stiff Cartesian impedance (``position_stiffness``) in this controller. Speeds
are mean speeds (a submovement of distance d takes d / speed); the authors give them as fractions of
the joint speed limits, converted at the start pose (:data:`PROTOCOL_SCHEMA`).
:data:`TRANSITIONS` is the table the machine runs: a handler names an event, the table gives the next
state, and the next state's entry action returns its commands.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.core import so3
from eda_ros.params import param
from eda_ros.primitives import BreakCondition, Submovement

from ._commands import Command, HoldPose, Observation, SendOscillation, SetImpedance, TaskFrame
from ._machine import SequenceMachine, SequenceParams, damping_param, stiffness_param

CONFIG_FILE = "campaign_protocol.yaml"


class State(StrEnum):
    """States of the campaign protocol."""

    IDLE = "IDLE"
    START = "START"
    DESCEND = "DESCEND"
    TOUCH = "TOUCH"
    WAIT = "WAIT"
    ALIGN = "ALIGN"
    INSERT = "INSERT"
    HOLD = "HOLD"
    LIFT = "LIFT"
    SUCCEEDED = "SUCCEEDED"
    FAILED = "FAILED"


# (from, event, to, protocol step)
TRANSITIONS: tuple[tuple[State, str, State, str], ...] = (
    (State.IDLE, "start", State.START, "to the start pose"),
    (State.START, "moved", State.DESCEND, "1"),
    (State.DESCEND, "moved", State.TOUCH, "1 -> 2"),
    (State.TOUCH, "contact", State.WAIT, "2: |F| >= touch_force"),
    (State.TOUCH, "moved", State.WAIT, "2: move ended without contact"),
    (State.WAIT, "waited", State.ALIGN, "2 -> 3"),
    (State.ALIGN, "moved", State.INSERT, "3 -> 4"),
    (State.INSERT, "force", State.HOLD, "4: |F . z_tool| >= insert_force"),
    (State.INSERT, "moved", State.HOLD, "4: insert distance travelled"),
    (State.HOLD, "held", State.LIFT, "5: judge"),
    (State.LIFT, "lifted: success", State.SUCCEEDED, "6"),
    (State.LIFT, "lifted: failure", State.FAILED, "6"),
    *((s, "timeout", State.FAILED, f"timeout_{s.value.lower()}")
      for s in (State.START, State.DESCEND, State.TOUCH, State.ALIGN, State.INSERT, State.LIFT)),
)


def _world_z(dz: float) -> NDArray[np.float64]:
    """A displacement of ``dz`` [m] along world z."""
    return np.array([0.0, 0.0, dz])


def _speed(default: float, doc: str, unit: str = "m/s") -> Any:
    """A field of a mean speed of a move."""
    return param(default, doc, unit, 1e-3, 2.0)


@dataclass(frozen=True)
class ProtocolParams(SequenceParams):
    """Validated parameters of the campaign protocol, each with its source; 6-vectors X Y Z A B C."""

    COMPONENT = "campaign_protocol"
    CONFIG_FILE = CONFIG_FILE
    STIFFNESS_KEYS = ("position_stiffness", "align_stiffness", "lift_stiffness")
    TIMED_KEYS = ("wait_time", "hold_time")

    # Every description gives its source: "step N" of the authors' published robot application (KUKA Sunrise,
    # LBR iiwa 14), or "ours" where the application publishes nothing or this controller differs. Speeds are
    # mean speeds of the move; the application gives them as a fraction of the joint speed limits (iiwa 14
    # datasheet: 85 85 100 75 130 135 135 deg/s, as in the URDF), converted here at the home pose with the
    # pseudo-inverse of the TCP Jacobian: the TCP speed at which the most loaded joint reaches that fraction
    # (test/test_protocol.py recomputes them).
    position_stiffness: tuple[float, ...] = stiffness_param(
        [3000.0, 3000.0, 3000.0, 200.0, 200.0, 200.0],
        "ours: X Y Z A B C, a stiff impedance standing for position control (steps 1-2)",
    )
    position_damping: tuple[float, ...] = damping_param(
        "ours: damping ratio of the position-control stand-in"
    )
    start_offset: tuple[float, ...] = param(
        [0.015, 0.02, 0.0212],
        "ours: TCP of the start pose from the taught hole entry, world x y z; steps 1-2 end over the hole "
        "centre 0.8 mm below the entry, the tilted peg's leading corner 5 mm below it",
        "m",
        -0.2,
        0.2,
        3,
    )
    start_incline: float = param(
        0.2, "ours: tilt of the peg at the start pose (step 3 turns the peg upright)", "rad", 0.0, 0.6
    )
    start_speed: float = _speed(0.05, "ours: from the simulator's home pose to the start pose")
    descend_distance: float = param(0.02, "step 1: down along world z", "m", 0.0, 0.2)
    descend_speed: float = _speed(0.027, "step 1: 3 % of the joint speed limits, along world -z")
    touch_displacement: tuple[float, ...] = param(
        [-0.015, -0.02, -0.002], "step 2: linear move, world x y z", "m", -0.1, 0.1, 3
    )
    touch_speed: float = _speed(0.019, "step 2: 3 % of the joint speed limits, along the move")
    touch_force: float = param(10.0, "step 2: spatial force condition at the TCP", "N", 1.0, 100.0)
    wait_time: float = param(0.2, "step 2: wait after the contact", "s", 0.0, 5.0)
    align_stiffness: tuple[float, ...] = stiffness_param(
        [400.0, 400.0, 400.0, 5.0, 100.0, 100.0],
        "steps 3-4: the trial's Z, X Y Z A B C (a campaign sets it per trial)",
    )
    align_damping: tuple[float, ...] = damping_param(
        "step 3: the trial's damping ratios (translation also step 4)"
    )
    impedance_transition: float = param(
        0.0,
        "step 3: blend time of the switch to Z (Sunrise switches the control mode at once)",
        "s",
        0.0,
        2.0,
    )
    final_depth: float = param(
        0.035,
        "ours: taught final pose, TCP depth below the hole entry (the peg on the hole floor, 35 mm deep)",
        "m",
        0.0,
        0.1,
    )
    align_overshoot: float = param(0.006, "step 3: x0 this far deeper than the final pose", "m", 0.0, 0.05)
    align_speed: float = _speed(0.09, "step 3: 10 % of the joint speed limits, along world -z")
    align_angular_speed: float = _speed(
        0.176, "step 3: 10 % of the joint speed limits, about tool y", "rad/s"
    )
    insert_start: str = param(
        "measured",
        "step 4: where x0 starts the move: measured (the measured TCP position with the taught final "
        "orientation, as a controller that takes the actual position as its setpoint when a motion "
        "changes the control mode, here from impedance to sine impedance) or commanded (it continues "
        "from the end of step 3's move); the application does not say which, measured is the reading "
        "the square's calibration chose (docs/campaign_protocol.md)",
        choices=("commanded", "measured"),
    )
    insert_distance: float = param(0.09, "step 4: down along world z", "m", 0.001, 0.2)
    insert_speed: float = _speed(0.027, "step 4: 3 % of the joint speed limits")
    insert_force: float = param(55.0, "step 4: force condition along the tool's Z", "N", 1.0, 200.0)
    insert_rotational_damping: float = param(
        0.7,
        "step 4: Sunrise's default rotational damping ratio (Z's reaches the alignment only)",
        "",
        0.0,
        2.0,
    )
    oscillation_amplitude: float = param(
        0.6, "step 4: sine overlay on A, force type (x0 amplitude = amplitude / K_A)", "Nm", 0.0, 20.0
    )
    oscillation_frequency: float = param(4.5, "step 4: sine overlay on A", "Hz", 0.1, 20.0)
    oscillation_rise_time: float = param(0.2, "ours: envelope rise of the overlay", "s", 0.0, 5.0)
    hold_time: float = param(
        0.3,
        "step 5: hold before judging (the robot holds where it is; the application: joint impedance "
        "400 Nm/rad)",
        "s",
        0.0,
        5.0,
    )
    success_depth: float = param(
        0.03,
        "step 5: tip depth below the entry for success (full depth, 5 mm short of the floor)",
        "m",
        0.001,
        0.1,
    )
    partial_depth: float = param(
        0.01,
        "step 5: tip depth for partial success (20 mm short of full depth, as on the robot)",
        "m",
        0.0,
        0.1,
    )
    lift_distance: float = param(
        0.0,
        "step 6: up along world z after judging, 0 = stay (the application lifts 0.175 m; it cannot "
        "change an outcome, so trials skip it)",
        "m",
        0.0,
        0.3,
    )
    lift_speed: float = _speed(0.027, "ours: step 6")
    lift_stiffness: tuple[float, ...] = stiffness_param(
        [350.0, 350.0, 500.0, 20.0, 35.0, 35.0], "step 6, X Y Z A B C"
    )
    lift_damping: tuple[float, ...] = damping_param("step 6")
    timeout_start: float = param(5.0, "ours: state timeout", "s", 0.1, 120.0)
    timeout_descend: float = param(5.0, "ours: state timeout", "s", 0.1, 120.0)
    timeout_touch: float = param(5.0, "ours: state timeout", "s", 0.1, 120.0)
    timeout_align: float = param(5.0, "ours: state timeout", "s", 0.1, 120.0)
    timeout_insert: float = param(10.0, "ours: state timeout", "s", 0.1, 120.0)
    timeout_lift: float = param(15.0, "ours: state timeout", "s", 0.1, 120.0)

    def check(self) -> None:
        """The common checks; every impedance can be built."""
        super().check()
        for which in ("position", "align", "lift"):
            try:
                self.impedance(which)
            except ValueError as exc:
                raise ValueError(f"{which}_stiffness / {which}_damping: {exc}") from None

    def check_speeds(self, max_speed: float) -> None:
        """ValueError naming the speed whose submovement peaks above ``max_speed`` [m/s] (0 = no limit)."""
        if max_speed <= 0.0:
            return
        v = self.values
        for key, dist in (("descend_speed", v["descend_distance"]),
                          ("touch_speed", float(np.linalg.norm(v["touch_displacement"]))),
                          ("align_speed", v["final_depth"] + v["align_overshoot"]),
                          ("insert_speed", v["insert_distance"]), ("lift_speed", v["lift_distance"])):
            if dist <= 0.0:
                continue
            peak = Submovement(0.0, dist / v[key], np.array([dist, 0.0, 0.0])).peak_speed()
            if peak > max_speed:
                raise ValueError(f"{key}: the submovement peaks at {peak:.3f} m/s, above the controller's "
                                 f"max_cartesian_velocity {max_speed:g} m/s")


PROTOCOL_SCHEMA = ProtocolParams.schema()


class CampaignProtocol(SequenceMachine):
    """The authors' campaign protocol (module docstring). Call :meth:`start` once, then :meth:`update`
    with every observation; both return the commands to send."""

    State = State
    TRANSITIONS = TRANSITIONS
    p: ProtocolParams
    #: the controller's settings this sequence needs: x0 runs up to final_depth + align_overshoot +
    #: insert_distance (131 mm) ahead of a peg that sticks at the entry, and Sunrise applies no path
    #: deviation limit unless the application sets one (the authors' does not)
    CONTROLLER_VALUES = {"max_path_deviation": [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]}
    #: step 3 is the first to read the trial's Z (align_stiffness, align_damping)
    PREFIX_END = State.ALIGN.value
    Z_KEYS = ("align_stiffness", "align_damping")

    def __init__(self, params: ProtocolParams, task: TaskFrame) -> None:
        super().__init__(params, task)
        self.touched = False  # TOUCH ended on the force condition
        d = np.array(params["touch_displacement"], dtype=np.float64)
        self._touch_dir = d / max(float(np.linalg.norm(d)), 1e-12)
        self._touch_condition = (BreakCondition("force", params.touch_force),)
        self._insert_condition = (BreakCondition("force", params.insert_force, np.array([0.0, 0.0, 1.0]),
                                                 "tool"),)

    def start_rotation(self) -> NDArray[np.float64]:
        """R of the start pose: the final orientation tilted by ``start_incline`` about the horizontal
        axis perpendicular to the touch direction, so the peg's leading edge (toward it) is lowest."""
        axis = np.cross(self.task.axis_in, self._touch_dir)
        n = float(np.linalg.norm(axis))
        if n < 1e-9:
            return self.task.R_final
        return so3.exp3(-self.p.start_incline * axis / n) @ self.task.R_final

    def _move_to(self, t: float, p: NDArray[np.float64], R: NDArray[np.float64], p_from: NDArray[np.float64],
                 R_from: NDArray[np.float64], speed: float, angular_speed: float) -> Command:
        dist = float(np.linalg.norm(p - p_from))
        angle = float(np.linalg.norm(so3.log3(R @ R_from.T)))
        duration = max(dist / speed, angle / angular_speed, 0.05)
        return self._submovement(t, duration, frame="world", target=(p, R))

    def _linear(self, t: float, displacement: NDArray[np.float64], speed: float,
                conditions: tuple[BreakCondition, ...] = ()) -> Command:
        duration = max(float(np.linalg.norm(displacement)) / speed, 0.05)
        return self._submovement(t, duration, displacement=displacement, frame="world",
                                 break_conditions=conditions)

    # ------------------------------------------------------------------ entry actions
    def _begin_start(self, obs: Observation) -> list[Command]:
        p = self.task.p + np.array(self.p.start_offset)
        return [
            SetImpedance(self.p.impedance("position"), 0.0),
            self._move_to(obs.t, p, self.start_rotation(), obs.p, obs.R, self.p.start_speed,
                          self.p.align_angular_speed),
        ]

    def _begin_descend(self, obs: Observation) -> list[Command]:
        return [self._linear(obs.t, _world_z(-self.p.descend_distance), self.p.descend_speed)]

    def _begin_touch(self, obs: Observation) -> list[Command]:
        d = np.array(self.p.touch_displacement, dtype=np.float64)
        return [self._linear(obs.t, d, self.p.touch_speed, self._touch_condition)]

    def _begin_align(self, obs: Observation) -> list[Command]:
        depth = self.p.final_depth + self.p.align_overshoot
        p = self.task.p + self.task.axis_in * depth
        return [
            HoldPose(obs.p, obs.R),
            SetImpedance(self.p.impedance("align"), self.p.impedance_transition),
            self._move_to(obs.t, p, self.task.R_final, obs.p, obs.R, self.p.align_speed,
                          self.p.align_angular_speed),
        ]

    def _begin_insert(self, obs: Observation) -> list[Command]:
        damping = list(self.p.align_damping[:3]) + [self.p.insert_rotational_damping] * 3
        cmds: list[Command] = [
            SetImpedance(self.p.impedance("align", damping), 0.0),
            self._linear(obs.t, _world_z(-self.p.insert_distance), self.p.insert_speed,
                         self._insert_condition),
        ]
        if self.p.insert_start == "measured":
            cmds.insert(0, HoldPose(obs.p, self.task.R_final))
        amp = self.p.oscillation_amplitude
        if amp > 0.0:
            self._osc_id = self._new_id()
            cmds.append(SendOscillation(self._osc_id, np.array([0, 0, 0, 0, 0, amp]),
                                        self.p.oscillation_frequency, self.p.oscillation_rise_time))
        return cmds

    def _begin_hold(self, obs: Observation) -> list[Command]:
        return [*self._stop_all(), HoldPose(obs.p, obs.R)]

    def _begin_lift(self, obs: Observation) -> list[Command]:
        self.judge(obs.p)
        dist = self.p.lift_distance
        if dist <= 0.0:
            self._active_sub = None
            self._busy_until = obs.t
            return []
        return [SetImpedance(self.p.impedance("lift"), 0.0),
                self._linear(obs.t, _world_z(dist), self.p.lift_speed)]

    # ------------------------------------------------------------------ handlers: name the event
    def _moved(self, obs: Observation) -> list[Command]:
        return [] if self._busy(obs) else self._fire("moved", obs)

    def _on_start(self, obs: Observation, force: float) -> list[Command]:
        return self._moved(obs)

    def _on_descend(self, obs: Observation, force: float) -> list[Command]:
        return self._moved(obs)

    def _on_touch(self, obs: Observation, force: float) -> list[Command]:
        if self._condition_met(obs, force, self.p.touch_force):
            self.touched = True
            return [*self._stop_all(), *self._fire("contact", obs)]
        return self._moved(obs)

    def _on_wait(self, obs: Observation, force: float) -> list[Command]:
        return [] if obs.t - self._t_state < self.p.wait_time else self._fire("waited", obs)

    def _on_align(self, obs: Observation, force: float) -> list[Command]:
        return self._moved(obs)

    def _on_insert(self, obs: Observation, force: float) -> list[Command]:
        z = obs.R[:, 2]
        along = abs(float(z @ obs.wrench[:3]))
        if self._condition_met(obs, along, self.p.insert_force):
            return self._fire("force", obs)
        return self._moved(obs)

    def _on_hold(self, obs: Observation, force: float) -> list[Command]:
        return [] if obs.t - self._t_state < self.p.hold_time else self._fire("held", obs)

    def _on_lift(self, obs: Observation, force: float) -> list[Command]:
        if self._busy(obs):
            return []
        self._active_sub = None
        return self._fire("lifted: success" if self.success else "lifted: failure", obs)
