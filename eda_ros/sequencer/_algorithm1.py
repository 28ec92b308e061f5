"""Algorithm 1 of the EDA peg-in-hole paper as a state machine driven only by primitives and the wrench.

States (``TRANSITIONS`` is the table a reader can check against the algorithm, line by line, and the
table the machine runs: a handler names an event, the table gives the next state, and the next state's
entry action returns its commands):

- APPROACH (line 1): submovement to the nominal hole centre with the peg inclined; when it is done
  and settled -> SEARCH.
- SEARCH (lines 2-5): linRel along tool -x and +y while |F| < F_max; |F| >= F_max -> ALIGN; search
  distance exhausted -> FAILED. Each linRel carries the force condition as its break condition, which the
  controller evaluates at every step and stops the motion on.
- ALIGN (lines 6-13): Z_align (TRANSL 400, A 5, B/C 100, xi 0.7), rotate from the current TCP pose to
  the final pose; done and settled -> INSERT.
- INSERT (lines 14-20): linRel along tool -z while |F| < F_max (its break condition), oscillation about
  A; |F| >= F_max or distance travelled -> JUDGE.
- JUDGE: depth >= success_depth is a success, else a failure; -> RETRACT.
- RETRACT: oscillation cancelled, linRel +z (optional); done -> SUCCEEDED or FAILED.

Every state has a timeout that ends the trial as a failure naming the state. The force condition uses
the external wrench *estimated from joint torques*; the depth is the TCP below the nominal hole surface
along the hole axis, from the measured TCP pose (no simulator ground truth).
Parameters: :data:`ALGORITHM1_SCHEMA` (each cites its line of Algorithm 1; ``config/algorithm1.yaml``
holds overrides of its defaults).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.core import so3
from eda_ros.params import param
from eda_ros.primitives import BreakCondition, Submovement

from ._commands import (
    Command,
    Observation,
    SendOscillation,
    SendSubmovement,
    SetImpedance,
    TaskFrame,
)
from ._machine import SequenceMachine, SequenceParams, damping_param, stiffness_param

CONFIG_FILE = "algorithm1.yaml"
SEARCH_TOLERANCE = 1e-6  # [m] search distance left below which the search counts as exhausted


class State(StrEnum):
    """States of Algorithm 1."""

    IDLE = "IDLE"
    APPROACH = "APPROACH"
    SEARCH = "SEARCH"
    ALIGN = "ALIGN"
    INSERT = "INSERT"
    JUDGE = "JUDGE"
    RETRACT = "RETRACT"
    SUCCEEDED = "SUCCEEDED"
    FAILED = "FAILED"


# (from, guard, to, Algorithm 1 lines)
TRANSITIONS: tuple[tuple[State, str, State, str], ...] = (
    (State.IDLE, "start", State.APPROACH, "1"),
    (State.APPROACH, "approach submovement finished and settled", State.SEARCH, "1 -> 2"),
    (State.APPROACH, "|F| >= force_threshold (contact before the search)", State.FAILED, "1"),
    (State.SEARCH, "|F| >= force_threshold", State.ALIGN, "2-5 -> 6"),
    (State.SEARCH, "search distance exhausted without contact", State.FAILED, "2-5"),
    (State.ALIGN, "rotation finished and settled", State.INSERT, "6-13 -> 14"),
    (State.INSERT, "|F| >= force_threshold", State.JUDGE, "14-20"),
    (State.INSERT, "insertion distance travelled", State.JUDGE, "14-20"),
    (State.JUDGE, "depth >= success_depth", State.RETRACT, "judge: success"),
    (State.JUDGE, "depth < success_depth", State.RETRACT, "judge: failure"),
    (State.RETRACT, "retract finished: success", State.SUCCEEDED, "retract (success)"),
    (State.RETRACT, "retract finished: failure", State.FAILED, "retract (failure)"),
    (State.APPROACH, "timeout", State.FAILED, "-"),
    (State.SEARCH, "timeout", State.FAILED, "-"),
    (State.ALIGN, "timeout", State.FAILED, "-"),
    (State.INSERT, "timeout", State.FAILED, "-"),
    (State.RETRACT, "timeout", State.FAILED, "-"),
)


def configured_defaults() -> dict[str, Any]:
    """The parameters of ``config/algorithm1.yaml`` (source tree or installed share dir), validated."""
    return Algorithm1Params.configured_defaults()


@dataclass(frozen=True)
class Algorithm1Params(SequenceParams):
    """Validated parameters of Algorithm 1, each citing its line; 6-vectors here are X Y Z A B C."""

    COMPONENT = "algorithm1"
    CONFIG_FILE = CONFIG_FILE
    STIFFNESS_KEYS = ("approach_stiffness", "align_stiffness")

    force_threshold: float = param(15.0, "spatial force condition |F_TCP| < F (lines 2, 14)", "N", 1.0, 100.0)
    # ours: the controller checks the condition in every 1 kHz cycle, on an estimate whose spikes (a
    # corner catching during INSERT's oscillation) last a few ms; a sequencer that reads the force at the
    # controller state's 100 Hz sees a force that held for about one of its periods
    force_hold_time: float = param(
        0.01, "the force condition must hold this long before a motion stops on it (lines 2, 14)", "s",
        0.0, 1.0,
    )
    incline_angle: float = param(0.2, "peg inclination at the approach (line 1)", "rad", 0.0, 0.6)
    approach_depth: float = param(
        0.003,
        "leading peg edge below the surface after the approach, inside the hole (line 1)",
        "m",
        -0.02,
        0.02,
    )
    peg_half_width: float = param(
        0.015, "nominal peg half width toward the search direction (line 1)", "m", 0.001, 0.05
    )
    approach_duration: float = param(1.5, "duration of the approach submovement (line 1)", "s", 0.1, 20.0)
    approach_offset: float = param(0.012, "TCP offset against the search direction (line 1)", "m", 0.0, 0.03)
    search_step: float = param(
        0.006, "length of one linRel search submovement (lines 3-4)", "m", 0.0001, 0.05
    )
    search_speed: float = param(0.01, "speed of the search submovements (lines 3-4)", "m/s", 0.001, 0.2)
    search_distance: float = param(0.045, "search gives up after this distance (lines 2-5)", "m", 0.001, 0.2)
    search_depth_ratio: float = param(
        0.3, "vertical/lateral ratio of the search motion (lines 3-4)", "", 0.0, 5.0
    )
    approach_stiffness: tuple[float, ...] = stiffness_param(
        [800.0, 800.0, 800.0, 150.0, 150.0, 150.0], "X Y Z A B C during lines 1-5"
    )
    approach_damping: tuple[float, ...] = damping_param("damping ratio during lines 1-5")
    align_stiffness: tuple[float, ...] = stiffness_param(
        [400.0, 400.0, 400.0, 5.0, 100.0, 100.0], "X Y Z A B C, lines 6-20 (TRANSL 400, A 5, B/C 100)"
    )
    align_damping: tuple[float, ...] = damping_param("damping ratio 0.7 on all (lines 6-20)")
    impedance_transition: float = param(0.1, "blend time of impedance changes", "s", 0.0, 2.0)
    align_duration: float = param(1.0, "rotation to the final pose (lines 6-13)", "s", 0.05, 20.0)
    align_press: float = param(
        0.002, "x0 this far into the hole beyond the TCP while aligning (lines 6-13)", "m", 0.0, 0.02
    )
    settle_time: float = param(0.2, "wait after approach and alignment", "s", 0.0, 5.0)
    insert_distance: float = param(0.045, "linRel along -z (lines 14-20)", "m", 0.001, 0.2)
    insert_speed: float = param(0.01, "speed of the insertion submovement", "m/s", 0.001, 0.2)
    # Sunrise's sine overlay semantics: 0.15 Nm / K_A (5 Nm/rad) = 0.03 rad of x0. With the paper's 0.6
    # (0.12 rad) the simulated square and hexagon jam at 10.6 and 16.4 mm (zero offset): the simulated
    # wrist has no drive friction and only link 7's inertia plus 0.03 kg m^2 standing for the rotor
    # (see the URDF; docs/usage.md).
    oscillation_amplitude: float = param(
        0.15,
        "force-type amplitude about A (line 17: 0.6 on the real robot; 0.15 here, see docs/usage.md)",
        "Nm",
        0.0,
        20.0,
    )
    oscillation_frequency: float = param(4.5, "oscillation about A (line 17)", "Hz", 0.1, 20.0)
    oscillation_rise_time: float = param(0.2, "oscillation envelope rise", "s", 0.0, 5.0)
    success_depth: float = param(0.03, "tip depth below the surface for success", "m", 0.001, 0.1)
    partial_depth: float = param(0.01, "tip depth below the surface for partial success", "m", 0.0, 0.1)
    retract_distance: float = param(0.0, "linRel +z after judging (0 = stay)", "m", 0.0, 0.2)
    retract_speed: float = param(0.02, "retract speed", "m/s", 0.001, 0.5)
    timeout_approach: float = param(5.0, "state timeout", "s", 0.1, 120.0)
    timeout_search: float = param(8.0, "state timeout", "s", 0.1, 120.0)
    timeout_align: float = param(4.0, "state timeout", "s", 0.1, 120.0)
    timeout_insert: float = param(10.0, "state timeout", "s", 0.1, 120.0)
    timeout_retract: float = param(6.0, "state timeout", "s", 0.1, 120.0)

    def check(self) -> None:
        """The common checks; both impedances can be built."""
        super().check()
        for which in ("approach", "align"):
            try:
                self.impedance(which)
            except ValueError as exc:
                raise ValueError(f"{which}_stiffness / {which}_damping: {exc}") from None

    def check_speeds(self, max_speed: float) -> None:
        """ValueError naming the speed whose submovement peaks above ``max_speed`` [m/s] (the controller's
        max Cartesian velocity, which rejects such a submovement; 0 = no limit)."""
        if max_speed <= 0.0:
            return
        v = self.values
        moves = [
            ("search_speed", v["search_step"], v["search_speed"], math.hypot(1.0, v["search_depth_ratio"])),
            ("insert_speed", v["insert_distance"], v["insert_speed"], 1.0),
        ]
        if v["retract_distance"] > 0.0:
            moves.append(("retract_speed", v["retract_distance"], v["retract_speed"], 1.0))
        for key, dist, speed, stretch in moves:
            peak = Submovement(0.0, dist / speed, np.array([dist * stretch, 0.0, 0.0])).peak_speed()
            if peak > max_speed:
                raise ValueError(
                    f"{key}: the submovement peaks at {peak:.3f} m/s, above the controller's "
                    f"max_cartesian_velocity {max_speed:g} m/s"
                )


ALGORITHM1_SCHEMA = Algorithm1Params.schema()


class Algorithm1(SequenceMachine):
    """The state machine of Algorithm 1. Call :meth:`start` once, then :meth:`update` with every
    observation; both return the commands to send. ``state``, ``reason`` and ``timeline`` describe the
    trial."""

    State = State
    TRANSITIONS = TRANSITIONS
    p: Algorithm1Params
    #: lines 6-13 are the first to read the trial's Z (align_stiffness, align_damping); APPROACH and
    #: SEARCH run under approach_stiffness
    PREFIX_END = State.ALIGN.value
    Z_KEYS = ("align_stiffness", "align_damping")

    def __init__(self, params: Algorithm1Params, task: TaskFrame) -> None:
        super().__init__(params, task)
        self._searched = 0.0
        # search direction: tool -x and +y of the final pose, in world axes
        d = self.task.R_final @ np.array([-1.0, 1.0, 0.0])
        self._search_dir = d / np.linalg.norm(d)
        # lines 2 and 14: while |F_TCP| < F, the break condition of the linRel motions
        self._force_condition = (
            BreakCondition("force", params.force_threshold, min_duration=params.force_hold_time),
        )

    def incline_rotation(self) -> NDArray[np.float64]:
        """R of the inclined peg: the final orientation tilted by incline_angle about the tool axis
        perpendicular to the search direction, so the leading edge (in the search direction) is lowest."""
        axis_world = np.cross(self.task.axis_in, self._search_dir)
        return (
            so3.exp3(-self.p.incline_angle * axis_world / np.linalg.norm(axis_world)) @ self.task.R_final
        )

    # ------------------------------------------------------------------ entry actions
    def _begin_approach(self, obs: Observation) -> list[Command]:
        """Line 1: approach the nominal hole centre with the peg inclined."""
        R_inc = self.incline_rotation()
        # the leading edge ends approach_depth below the surface: the tip sits higher by the incline's drop
        lift = self.p.peg_half_width * math.sin(self.p.incline_angle) - self.p.approach_depth
        p_target = self.task.p - lift * self.task.axis_in - self.p.approach_offset * self._search_dir
        return [
            SetImpedance(self.p.impedance("approach"), self.p.impedance_transition),
            self._submovement(obs.t, self.p.approach_duration, frame="world", target=(p_target, R_inc)),
        ]

    def _begin_search(self, obs: Observation) -> list[Command]:
        return [self._search_step(obs.t)]

    def _search_step(self, t: float) -> SendSubmovement:
        step = min(self.p.search_step, self.p.search_distance - self._searched)  # never beyond it
        self._searched += step
        lateral = self._search_dir * step
        down = self.task.axis_in * step * self.p.search_depth_ratio
        return self._submovement(t, step / self.p.search_speed, displacement=lateral + down, frame="world",
                                 break_conditions=self._force_condition)

    def _begin_align(self, obs: Observation) -> list[Command]:
        """Lines 6-13: x0 goes from where it is to the current TCP pose (pressed align_press into the hole)
        while rotating to the final orientation, under the compliant impedance."""
        p_target = obs.p + self.p.align_press * self.task.axis_in
        return [
            SetImpedance(self.p.impedance("align"), self.p.impedance_transition),
            self._submovement(
                obs.t, self.p.align_duration, frame="world", target=(p_target, self.task.R_final)
            ),
        ]

    def _begin_insert(self, obs: Observation) -> list[Command]:
        """Lines 14-20: linRel along the hole axis, oscillation about A."""
        dist = self.p.insert_distance
        cmds: list[Command] = [
            self._submovement(
                obs.t, dist / self.p.insert_speed, displacement=self.task.axis_in * dist, frame="world",
                break_conditions=self._force_condition,
            )
        ]
        amp = self.p.oscillation_amplitude
        if amp > 0.0:
            self._osc_id = self._new_id()
            cmds.append(
                SendOscillation(
                    self._osc_id,
                    np.array([0, 0, 0, 0, 0, amp]),
                    self.p.oscillation_frequency,
                    self.p.oscillation_rise_time,
                )
            )
        return cmds

    def _begin_judge(self, obs: Observation) -> list[Command]:
        self.judge(obs.p)
        return self._fire("depth >= success_depth" if self.success else "depth < success_depth", obs)

    def _begin_retract(self, obs: Observation) -> list[Command]:
        dist = self.p.retract_distance
        if dist <= 0.0:
            self._busy_until = obs.t
            self._active_sub = None
            return []
        return [
            self._submovement(
                obs.t, dist / self.p.retract_speed, displacement=-self.task.axis_in * dist, frame="world"
            )
        ]

    # ------------------------------------------------------------------ handlers: name the event
    def _on_approach(self, obs: Observation, force: float) -> list[Command]:
        if force >= self.p.force_threshold:
            return self._fail("|F| >= force_threshold (contact before the search)",
                              f"unexpected contact during APPROACH (|F| = {force:.1f} N)", obs)
        if self._busy(obs, self.p.settle_time):
            return []
        return self._fire("approach submovement finished and settled", obs)

    def _on_search(self, obs: Observation, force: float) -> list[Command]:
        if self._condition_met(obs, force, self.p.force_threshold):
            return [*self._stop_all(), *self._fire("|F| >= force_threshold", obs)]
        if self._busy(obs):
            return []
        if self._searched >= self.p.search_distance - SEARCH_TOLERANCE:
            return self._fail("search distance exhausted without contact",
                              f"no contact within the search distance {self.p.search_distance:g} m", obs)
        return [self._search_step(obs.t)]

    def _on_align(self, obs: Observation, force: float) -> list[Command]:
        if self._busy(obs, self.p.settle_time):
            return []
        return self._fire("rotation finished and settled", obs)

    def _on_insert(self, obs: Observation, force: float) -> list[Command]:
        if self._condition_met(obs, force, self.p.force_threshold):
            event = "|F| >= force_threshold"
        elif self._busy(obs):
            return []
        else:
            event = "insertion distance travelled"
        return [*self._stop_all(), *self._fire(event, obs)]

    def _on_retract(self, obs: Observation, force: float) -> list[Command]:
        if self._busy(obs):
            return []
        self._active_sub = None
        return self._fire("retract finished: success" if self.success else "retract finished: failure", obs)
