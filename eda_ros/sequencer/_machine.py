"""What every peg-in-hole sequence shares: validated parameters from a schema and a config file, and a
state machine that follows its submovements in the controller's reports and judges the depth.

A sequence subclasses :class:`SequenceMachine` with its own ``State`` enum (``SUCCEEDED`` and
``FAILED`` among them), its ``TRANSITIONS`` table and one ``_on_<state>`` handler per running state. The
table is what runs: a handler names an event (:meth:`SequenceMachine._fire`), the table gives the next
state, and that state's entry action ``_begin_<state>`` returns its commands. ``timeout_<state>`` of its
parameters ends a state as a failure through the table's ``timeout`` event.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from functools import lru_cache
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import NDArray

from eda_ros.config_paths import config_file
from eda_ros.core.impedance import MAX_ROTATIONAL_STIFFNESS, CartesianImpedance
from eda_ros.core.kuka import xyzabc_to_core
from eda_ros.params import Config, Schema, param

from ._commands import Cancel, Command, Observation, SendSubmovement, TaskFrame


def stiffness_param(default: list[float], doc: str) -> Any:
    """A field of an X Y Z A B C stiffness [N/m, Nm/rad]."""
    return param(default, doc, "N/m, Nm/rad", 0.0, 20000.0, 6)


def damping_param(doc: str, default: list[float] | None = None) -> Any:
    """A field of an X Y Z A B C damping ratio."""
    return param(default or [0.7] * 6, doc, "", 0.0, 2.0, 6)


@lru_cache(maxsize=8)
def _load_configured(schema: Schema, file: str) -> dict[str, Any]:
    return schema.load_yaml(config_file(file))


@dataclass(frozen=True)
class SequenceParams(Config):
    """Validated parameters of a sequence (its fields, the defaults with the overrides of
    ``CONFIG_FILE``), read by attribute; 6-vectors in X Y Z A B C."""

    CONFIG_FILE: ClassVar[str]
    #: the X Y Z A B C stiffness keys whose rotational entries must stay within the law's limit
    STIFFNESS_KEYS: ClassVar[tuple[str, ...]] = ()
    #: durations [s] of states that last a set time and have no timeout of their own
    TIMED_KEYS: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def configured_defaults(cls) -> dict[str, Any]:
        """The defaults with the overrides of the config file (source tree or installed share dir)."""
        return dict(_load_configured(cls.schema(), cls.CONFIG_FILE))

    @classmethod
    def from_values(cls, values: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> Self:
        """``values`` over ``base`` (default: :meth:`configured_defaults`), validated, cross-field checks."""
        return super().from_values(values, base if base is not None else cls.configured_defaults())

    @property
    def values(self) -> dict[str, Any]:
        """Every parameter by name (lists as lists)."""
        return self.as_dict()

    def check(self) -> None:
        """Cross-field checks (ValueError naming the field); a subclass adds its own after these."""
        if self["partial_depth"] > self["success_depth"]:
            raise ValueError(
                f"partial_depth: must be <= success_depth ({self['success_depth']}), "
                f"got {self['partial_depth']}"
            )
        for key in self.STIFFNESS_KEYS:
            for i in (3, 4, 5):  # A, B, C
                if self[key][i] > MAX_ROTATIONAL_STIFFNESS:
                    raise ValueError(
                        f"{key}[{i}]: rotational stiffness at most {MAX_ROTATIONAL_STIFFNESS:g} Nm/rad, "
                        f"got {self[key][i]:g}"
                    )
        if self["oscillation_amplitude"] > 0.0 and self["align_stiffness"][3] <= 0.0:
            raise ValueError(
                "oscillation_amplitude: a force-type amplitude about A needs align_stiffness[3] (K_A) > 0"
            )

    def check_speeds(self, max_speed: float) -> None:
        """ValueError naming the speed whose submovement peaks above ``max_speed`` [m/s] (the controller's
        max Cartesian velocity, which rejects such a submovement; 0 = no limit)."""
        raise NotImplementedError

    def __getitem__(self, key: str) -> Any:
        """The parameter ``key`` (as its attribute)."""
        if key not in self.schema().params:
            raise KeyError(key)
        return getattr(self, key)

    def impedance(self, which: str, damping: list[float] | None = None) -> CartesianImpedance:
        """The ``<which>_stiffness`` / ``<which>_damping`` impedance (tool frame); ``damping`` replaces
        the damping ratios when given."""
        return CartesianImpedance(
            xyzabc_to_core(self[f"{which}_stiffness"]),
            xyzabc_to_core(damping if damping is not None else self[f"{which}_damping"]),
            frame="tool",
        )


class SequenceMachine:
    """The state bookkeeping of a sequence. Call :meth:`start` once, then :meth:`update` with every
    observation; both return the commands to send. ``state``, ``reason`` and ``timeline`` describe the
    trial; ``success`` / ``partial_success`` are judged on the measured depth (``depth_of``).

    ``fault`` says why the trial's outcome is no label, for one of two reasons:

    - a controller limit (path deviation, Cartesian velocity) stopped the motion before the judgement
      with the peg short of ``success_depth``, so the sequence did not run as specified. With the peg in
      the hole the trial still runs to its end (its retreat brings the peg out); with the peg above the
      hole entry it ends at once, the robot held where it was stopped. A stop after the judgement (the
      retreat) or with the peg at full depth leaves the outcome as judged;
    - a state before ``PREFIX_END`` timed out: its motion, under the sequence's own fixed impedance,
      did not finish in time (the robot did not follow, e.g. a controller that had just restarted), so
      the trial's Z never acted. The sequence's own failure branches there (contact before the search,
      no contact found) stay outcomes."""

    State: ClassVar[type[StrEnum]]
    #: (from, event, to, source) rows: what the machine runs (:meth:`_fire`)
    TRANSITIONS: ClassVar[tuple[tuple[StrEnum, str, StrEnum, str], ...]]
    _next: ClassVar[dict[tuple[StrEnum, str], StrEnum]]
    #: controller parameters the sequence needs, under the caller's (e.g. a looser path deviation)
    CONTROLLER_VALUES: ClassVar[dict[str, Any]] = {}
    #: the state whose entry first reads a parameter of ``Z_KEYS`` (None: the sequence declares none);
    #: what comes before it is the same for every Z (``eda_ros.trial.runner.TrialPrefix``)
    PREFIX_END: ClassVar[str | None] = None
    #: the parameters a campaign sets per trial (its Z), read from ``PREFIX_END`` on only
    Z_KEYS: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Index ``TRANSITIONS`` by (from, event); an event with two next states is a table error."""
        super().__init_subclass__(**kwargs)
        table = cls.__dict__.get("TRANSITIONS")
        if table is None:
            return
        cls._next = {}
        for a, event, b, _ in table:
            if cls._next.setdefault((a, event), b) is not b:
                raise ValueError(f"{cls.__name__}.TRANSITIONS: {a.value} on {event!r} leads to two states")

    def __init__(self, params: SequenceParams, task: TaskFrame) -> None:
        self.p = params
        self.task = task
        # depth = axis_in . p - axis_in . p_surface, in floats: the check runs at every observation
        self._axis_in = tuple(task.axis_in.tolist())
        self._surface_depth = float(task.axis_in @ task.p)
        self.state: StrEnum = self.State("IDLE")
        self.reason = ""
        self.fault = ""
        self.judged = False
        self.success = False
        self.partial_success = False
        self.timeline: list[tuple[float, str]] = []
        self.max_force = 0.0
        self.depth = 0.0
        self.final_depth = 0.0
        self._t_state = 0.0
        self._timeout_key = ""
        self._handler: Handler = _no_handler
        self._busy_until = 0.0
        self._seen_active = False  # the controller reported the active submovement running
        self._finished_at: float | None = None  # when it reported it no longer running [s]
        self._next_id = 1
        self._active_sub: int | None = None
        self._osc_id: int | None = None
        self._broken_seen: frozenset[int] = frozenset()  # the controller's broken ids, last reported
        self._stale_break = False  # the active submovement's id was reported broken before it was sent
        self._stops_seen: int | None = None  # the controller's limit-stop count, last reported

    @property
    def done(self) -> bool:
        """True once SUCCEEDED or FAILED."""
        return self.state.value in ("SUCCEEDED", "FAILED")

    def _enter(self, state: StrEnum, t: float) -> None:
        self.state = state
        self._t_state = t
        self.timeline.append((t, state.value))
        name = state.value.lower()
        self._timeout_key = f"timeout_{name}"
        self._handler = getattr(self, f"_on_{name}", _no_handler)

    def _fire(self, event: str, obs: Observation) -> list[Command]:
        """Take the transition of ``event`` from the current state (``TRANSITIONS``) and return the new
        state's entry commands (``_begin_<state>``, none without one)."""
        to = self._next.get((self.state, event))
        if to is None:
            raise RuntimeError(f"{type(self).__name__}: no transition from {self.state.value} on {event!r}")
        self._enter(to, obs.t)
        entry: Callable[[Observation], list[Command]] | None = getattr(self, f"_begin_{to.value.lower()}",
                                                                         None)
        return entry(obs) if entry is not None else []

    def start(self, obs: Observation) -> list[Command]:
        """Begin the sequence at ``obs`` (the table's ``start`` event); returns the first commands."""
        if self.state.value != "IDLE":
            raise RuntimeError(f"{type(self).__name__}.start: already started")
        self._stops_seen = obs.safety_stops
        return self._fire("start", obs)

    def _fail(self, event: str, reason: str, obs: Observation) -> list[Command]:
        """Fire ``event`` (a transition to FAILED) with ``reason``; ``final_depth``: the depth now.
        Returns the commands that stop the primitives, then the new state's."""
        self.reason = reason
        self.success = False
        self.final_depth = self.depth
        return [*self._stop_all(), *self._fire(event, obs)]

    def abort(self, reason: str, t: float) -> list[Command]:
        """End the trial now as a failure with ``reason``, from any state (outside the table: the caller
        cancels or loses its inputs); ``final_depth``: the depth at that moment. Returns the commands
        that stop its primitives."""
        self.reason = reason
        self.success = False
        self.final_depth = self.depth
        self._enter(self.State("FAILED"), t)
        return self._stop_all()

    def _stop_all(self) -> list[Command]:
        ids = tuple(i for i in (self._active_sub, self._osc_id) if i is not None)
        self._active_sub = self._osc_id = None
        return [Cancel(ids)] if ids else []

    def _new_id(self) -> int:
        self._next_id += 1
        return self._next_id - 1

    def _submovement(self, t: float, duration: float, **kw: Any) -> SendSubmovement:
        cmd = SendSubmovement(self._new_id(), duration, **kw)
        self._active_sub = cmd.id
        self._stale_break = cmd.id in self._broken_seen  # an id of an earlier trial on the same controller
        self._busy_until = t + duration
        self._seen_active = False
        self._finished_at = None
        return cmd

    def _track(self, obs: Observation) -> None:
        """Follow the active submovement in the controller's reports (its start lags on a real network)."""
        active = obs.active_submovements
        if active is None or self._active_sub is None:
            return
        if self._active_sub in active:
            self._seen_active = True
        elif self._seen_active and self._finished_at is None:
            self._finished_at = obs.t

    def _busy(self, obs: Observation, settle: float = 0.0) -> bool:
        """True until the active submovement has ended, then ``settle`` [s] more.

        With reported ids, ended = reported running and then no longer (a command rejected or lost keeps
        the state busy until its timeout); without, at its command time + duration.
        """
        end = self._busy_until
        if obs.active_submovements is not None and self._active_sub is not None:
            if self._finished_at is None:
                return True
            end = max(end, self._finished_at)
        return obs.t < end + settle

    def _condition_met(self, obs: Observation, value: float, threshold: float) -> bool:
        """Whether the active submovement's force condition (``value`` >= ``threshold``, the break condition
        it carries) ended it: as the controller reports it (``obs.broken_submovements``), or, where the
        controller does not report breaks or reported the motion's id broken before it was sent (an earlier
        trial's motion on the same controller), by the value observed here."""
        broken = obs.broken_submovements
        if broken is None or self._stale_break:
            return value >= threshold
        return self._active_sub is not None and self._active_sub in broken

    def _safety_stop(self, obs: Observation) -> bool:
        """A controller limit stopped the motion since the last observation: a fault (``fault``) while
        the outcome is open, i.e. before the judgement with the peg short of ``success_depth``. True if
        it made the trial a fault."""
        if self.fault or self.judged or self.depth >= self.p["success_depth"]:
            return False
        what = obs.safety_stop or "limit stop"
        self.fault = (f"the controller stopped the motion in {self.state.value} at {1e3 * self.depth:.1f} mm "
                      f"depth, before the judgement ({what}): the trial did not run as specified")
        return True

    def depth_of(self, p: NDArray[np.float64]) -> float:
        """TCP depth below the nominal surface along the hole axis [m] (negative above)."""
        x, y, z = p.tolist()
        a, b, c = self._axis_in
        return a * x + b * y + c * z - self._surface_depth

    def judge(self, p: NDArray[np.float64]) -> None:
        """Success and partial success of the TCP at ``p`` (``success_depth``, ``partial_depth``)."""
        self.final_depth = self.depth_of(p)
        self.judged = True
        self.success = self.final_depth >= self.p["success_depth"]
        self.partial_success = self.final_depth >= self.p["partial_depth"]
        if self.success:
            self.reason = f"inserted to {1e3 * self.final_depth:.1f} mm"
        else:
            self.reason = (
                f"stopped at {1e3 * self.final_depth:.1f} mm depth "
                f"(success needs {1e3 * self.p['success_depth']:.1f} mm)"
            )

    def update(self, obs: Observation) -> list[Command]:
        """Advance with one observation; returns the commands to send now."""
        if self.state.value == "IDLE" or self.done:
            return []
        fx, fy, fz = obs.wrench[:3].tolist()
        force = math.sqrt(fx * fx + fy * fy + fz * fz)
        self.max_force = max(self.max_force, force)
        self.depth = self.depth_of(obs.p)
        if obs.safety_stops is not None:
            stopped = self._stops_seen is not None and obs.safety_stops > self._stops_seen
            self._stops_seen = obs.safety_stops
            if stopped and self._safety_stop(obs) and self.depth <= 0.0:
                # the peg is not in the hole: nothing to lift out, and the rest would start from the wrong
                # pose; the trial ends here, the robot held where the controller stopped it
                return self.abort(self.fault, obs.t)
        self._track(obs)
        if obs.broken_submovements is not None:
            self._broken_seen = obs.broken_submovements
        timeout = getattr(self.p, self._timeout_key, None)
        if timeout is not None and obs.t - self._t_state > timeout:
            reason = f"timeout in {self.state.value} after {timeout:g} s"
            # before PREFIX_END was ever entered (the timeline says) the trial's Z has not acted
            z_acted = any(s == self.PREFIX_END for _, s in self.timeline)
            if self.PREFIX_END is not None and not z_acted and not self.fault:
                self.fault = (f"{reason}, before {self.PREFIX_END} (the trial's impedance never acted): "
                              "the trial did not run as specified")
            return self._fail("timeout", reason, obs)
        out: list[Command] = self._handler(obs, force)
        return out


Handler = Callable[[Observation, float], list[Command]]


def _no_handler(obs: Observation, force: float) -> list[Command]:
    """States without a handler (IDLE, SUCCEEDED, FAILED) never get here: ``update`` returns first."""
    return []
