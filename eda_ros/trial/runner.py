"""The in-process lockstep trial: the same core code as the nodes, one physics step per control step.

Per step (dt = the physics step): read the simulated joint state, run the controller (its break conditions
on the wrench estimated in the step before), estimate the external wrench from the measured joint torques
(reusing the controller's model terms at the same state), let Algorithm 1 react to what it observes and
to the motions the controller broke, step the physics with the commanded torque. Same seed =>
same result.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from eda_ros.controller.config import ControllerConfig, build_controller
from eda_ros.controller.eda_controller import BROKEN, SUBMOVEMENT, ControllerOutput, EdaController
from eda_ros.core.realtime import single_threaded_blas
from eda_ros.core.wrench_estimator import ExternalWrenchEstimator
from eda_ros.primitives import Oscillation, Submovement
from eda_ros.sequencer import (
    SEQUENCES,
    Cancel,
    Command,
    HoldPose,
    Observation,
    SendOscillation,
    SendSubmovement,
    SequenceMachine,
    SequenceParams,
    SetImpedance,
    TaskFrame,
    controller_config,
)
from sim_bridge.world import SimConfig, SimWorld, WorldState

SHAPES = ("square", "hexagon", "circle", "triangle")
MAX_HOLE_OFFSET = 0.005  # [m] per axis; the fixture and the search are built for +-5 mm
MAX_HOLE_YAW = 0.2  # [rad]
IN_PROCESS = "in-process lockstep"  # TrialResult.runner of run_trial
MAX_SEED = 2**32 - 1  # sim_bridge's seed parameter range (the same trial runs in-process and over DDS)


@dataclass
class TrialSpec:
    """What to run: workpiece, hole displacement (dx, dy) [m] and yaw [rad], seed, the sequence
    (``eda_ros.sequencer.SEQUENCES``: algorithm1 or protocol) and its parameter overrides;
    ``max_sim_time`` [s] None = the sum of the state timeouts plus a second (every timeout can fire)."""

    shape: str = "square"
    hole_dx: float = 0.0
    hole_dy: float = 0.0
    hole_yaw: float = 0.0
    seed: int = 0
    overrides: dict[str, Any] = field(default_factory=dict)
    max_sim_time: float | None = None
    sequence: str = "algorithm1"

    def validate(self, max_speed: float | None = None) -> SequenceParams:
        """Raise ValueError naming the bad field; ``max_speed`` [m/s] is the controller's Cartesian speed
        limit the motions must respect (default: the controller's default). Returns the parameters."""
        if self.shape not in SHAPES:
            raise ValueError(f"shape: must be one of {', '.join(SHAPES)}; got {self.shape!r}")
        for name, v, lim, unit in (
            ("hole_dx", self.hole_dx, MAX_HOLE_OFFSET, "m"),
            ("hole_dy", self.hole_dy, MAX_HOLE_OFFSET, "m"),
            ("hole_yaw", self.hole_yaw, MAX_HOLE_YAW, "rad"),
        ):
            if not np.isfinite(v) or abs(v) > lim:
                raise ValueError(f"{name}: must be within +-{lim:g} {unit}, got {v:.6g} {unit}")
        if (isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer))
                or not 0 <= self.seed <= MAX_SEED):
            raise ValueError(f"seed: expected an integer in [0, {MAX_SEED}], got {self.seed!r}")
        if self.max_sim_time is not None and not (np.isfinite(self.max_sim_time) and self.max_sim_time > 0):
            raise ValueError(f"max_sim_time: expected a positive time [s], got {self.max_sim_time!r}")
        if self.sequence not in SEQUENCES:
            raise ValueError(f"sequence: must be one of {', '.join(SEQUENCES)}; got {self.sequence!r}")
        params: SequenceParams = SEQUENCES[self.sequence][1].from_values(self.overrides)
        params.check_speeds(ControllerConfig.max_cartesian_velocity if max_speed is None
                            else max_speed)
        return params

    def sim_time_limit(self, params: SequenceParams) -> float:
        """``max_sim_time``, or every state timeout of ``params`` in a row plus 1 s, plus the states that
        last a set time and have no timeout (``TIMED_KEYS`` of the parameters) [s]."""
        if self.max_sim_time is not None:
            return self.max_sim_time
        keys = [k for k in params.values if k.startswith("timeout_")] + list(params.TIMED_KEYS)
        return 1.0 + sum(params[k] for k in keys)


@dataclass
class TrialResult:
    """Outcome of one trial (depths in mm, forces in N, times in s); ``true_depth_mm`` is ground truth.

    The same type for both runners: ``runner`` "in-process lockstep" (:func:`run_trial`) or "ros"
    (:func:`eda_ros.trial.ros_runner.run_ros_trial`, whose nodes do not report ``max_penetration_mm``:
    None); only a ``ros`` trial has ``ros_domain_id`` and ``logs`` (the directory of the nodes' logs)."""

    success: bool
    partial_success: bool
    reason: str
    sim_time_s: float
    wall_time_s: float
    final_depth_mm: float
    true_depth_mm: float
    max_force_n: float
    max_penetration_mm: float | None
    shape: str
    hole_offset_mm: tuple[float, float]
    hole_yaw_deg: float
    seed: int
    parameters: dict[str, Any]
    timeline: list[tuple[float, str]]
    sequence: str = "algorithm1"
    runner: str = IN_PROCESS
    robot_profile: str = "sim"
    ros_domain_id: int | None = None
    logs: str | None = None
    #: why the outcome is no label ("" = it is one): a controller limit stopped the motion before the
    #: judgement (:attr:`eda_ros.sequencer.SequenceMachine.fault`), or a fault of the ROS nodes
    fault: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``eda-ros trial --json``) without the fields this runner does not have (None)."""
        return {k: v for k, v in asdict(self).items() if v is not None}


# on_step(t, world, controller, sequencer, estimated wrench, controller output, commands issued)
StepHook = Callable[
    [float, SimWorld, EdaController, SequenceMachine, np.ndarray, ControllerOutput, list[Command]], None
]


def apply_commands(ctrl: EdaController, cmds: list[Command], t: float) -> None:
    """Carry out the sequencer's commands on the controller (the in-process twin of publishing them)."""
    for cmd in cmds:
        if isinstance(cmd, SetImpedance):
            ctrl.set_impedance(cmd.impedance, cmd.transition, t)
        elif isinstance(cmd, SendSubmovement):
            if cmd.target is not None:
                ctrl.add_target(t, cmd.duration, cmd.target[0], cmd.target[1], "min_jerk", cmd.id, t,
                                cmd.break_conditions)
            else:
                ctrl.add_submovement(
                    Submovement(t, cmd.duration, cmd.displacement, cmd.rotation, frame=cmd.frame, id=cmd.id,
                                break_conditions=cmd.break_conditions),
                    t,
                )
        elif isinstance(cmd, SendOscillation):
            amp = ctrl.displacement_amplitude(cmd.amplitude)
            ctrl.add_oscillation(
                Oscillation(t, amp, cmd.frequency, rise_time=cmd.rise_time, frame="tool", id=cmd.id), t
            )
        elif isinstance(cmd, Cancel):
            ctrl.cancel(set(cmd.ids), t)
        elif isinstance(cmd, HoldPose):
            ctrl.set_virtual_pose(cmd.p, cmd.R)


def task_frame(world: SimWorld, ctrl: EdaController) -> TaskFrame:
    """The nominal (taught) hole: the configured hole position and the TCP orientation at home."""
    _, R_home = ctrl.robot.tcp_pose(np.asarray(world.config.q_home, dtype=np.float64))
    return TaskFrame(np.asarray(world.config.hole_position, dtype=np.float64), R_home)


def trial_parameters(
    spec: TrialSpec, controller_values: dict[str, Any] | None = None
) -> tuple[ControllerConfig, SequenceParams]:
    """The validated controller config (the sequence's own values over the defaults, then
    ``controller_values``) and the validated sequence parameters of ``spec``; ValueError naming the bad
    field."""
    config = controller_config(spec.sequence, controller_values)
    return config, spec.validate(config.max_cartesian_velocity)


@dataclass
class _Loop:
    """What the step loop carries from one step to the next: time [s], steps done, the wrench estimated
    in the step before [N, Nm], the submovements broken so far, commands not yet reported to the hook,
    and a step whose controller part is done and whose sequencer update is not (a restored prefix)."""

    t: float
    k: int
    wrench: np.ndarray
    broken: frozenset[int]
    pending: list[Command]
    out: ControllerOutput | None = None


@dataclass
class _Snapshot:
    """The state of a trial at the end of its shared prefix: before the sequencer's update in the step
    in which it enters its ``PREFIX_END`` state (nothing read the trial's Z before)."""

    key: str
    world: WorldState
    ctrl: EdaController
    estimator: ExternalWrenchEstimator
    seq: SequenceMachine
    loop: _Loop


class TrialPrefix:
    """The shared start of a campaign's trials, simulated once and restored for each trial.

    Trials whose start does not depend on their Z (same shape, hole, controller and simulator settings,
    the same sequence parameters but for the sequence's ``Z_KEYS``, and the same seed unless the world
    is :attr:`~sim_bridge.world.SimWorld.seed_free`) run identically up to the sequencer's update that
    enters ``PREFIX_END`` (ALIGN). A trial records the whole state there (PyBullet's in-memory state,
    copies of the controller, estimator and sequencer, the loop's values); the next ones with that start
    restore it and run only the rest. A prefix is recorded by the second trial in a row with that
    start (the first runs in full), so trials that never share one (a hole drawn per trial) cost nothing
    more; a trial with a step hook runs in full. One instance per world (a campaign worker keeps one)."""

    def __init__(self) -> None:
        self._snapshot: _Snapshot | None = None
        self._last_key: str | None = None  # of the last trial run in full
        #: trials started from the recorded prefix, and prefixes recorded
        self.restored = 0
        self.recorded = 0

    @staticmethod
    def key(spec: TrialSpec, params: SequenceParams, config: ControllerConfig, world: SimWorld) -> str | None:
        """What decides the prefix of ``spec`` on ``world`` (None: its sequence has no prefix)."""
        machine = SEQUENCES[spec.sequence][0]
        if machine.PREFIX_END is None:
            return None
        shared = {k: v for k, v in params.values.items() if k not in machine.Z_KEYS}
        seed = None if world.seed_free else spec.seed
        return repr((spec.shape, spec.hole_dx, spec.hole_dy, spec.hole_yaw, seed, spec.sequence,
                     sorted(shared.items()), config, world.config, id(world)))

    def clear(self, world: SimWorld | None = None) -> None:
        """Forget the recorded prefix (its PyBullet state freed on ``world``, when given)."""
        if self._snapshot is not None and world is not None:
            world.remove_state(self._snapshot.world)
        self._snapshot = None

    def _usable(self, key: str | None, world: SimWorld, n_max: int) -> _Snapshot | None:
        snap = self._snapshot
        if key is None or snap is None or snap.key != key or not world.can_restore(snap.world):
            return None
        return snap if snap.loop.k < n_max else None

    def _record(self, snap: _Snapshot, world: SimWorld) -> None:
        self.clear(world)
        self._snapshot = snap
        self.recorded += 1


def _copy(obj: Any, robot: Any) -> Any:
    """A deep copy of ``obj`` sharing the robot model (constant, and Pinocchio's data is scratch)."""
    return copy.deepcopy(obj, {id(robot): robot})


def run_trial(
    spec: TrialSpec,
    world: SimWorld | None = None,
    controller_values: dict[str, Any] | None = None,
    on_step: StepHook | None = None,
    prefix: TrialPrefix | None = None,
) -> TrialResult:
    """Run one trial to its end (or ``max_sim_time``); ``on_step`` sees every step
    (:func:`eda_ros.nodes.trial_bag.record_trial` writes them into a bag). With ``prefix`` (and a
    ``world`` kept across trials, no ``on_step``) the trial starts from the recorded shared start where
    it is the same (:class:`TrialPrefix`): the same result as without."""
    config, params = trial_parameters(spec, controller_values)
    single_threaded_blas()
    wall0 = time.perf_counter()
    own_world = world is None
    world = world or SimWorld(SimConfig.from_yaml())
    try:
        return _run(spec, params, world, config, on_step, wall0, None if own_world else prefix)
    finally:
        if own_world:
            world.close()


def _run(
    spec: TrialSpec,
    params: SequenceParams,
    world: SimWorld,
    config: ControllerConfig,
    on_step: StepHook | None,
    wall0: float,
    prefix: TrialPrefix | None = None,
) -> TrialResult:
    """The trial of the validated ``spec`` / ``params`` with the controller's ``config``."""
    dt = world.config.timestep
    limit = spec.sim_time_limit(params)
    n_max = int(round(limit / dt))
    key = None if prefix is None or on_step is not None else TrialPrefix.key(spec, params, config, world)
    snap = None if prefix is None else prefix._usable(key, world, n_max)
    record: TrialPrefix | None = None
    if snap is not None and prefix is not None:
        world.restore_state(snap.world)
        robot = snap.ctrl.robot
        ctrl = _copy(snap.ctrl, robot)
        estimator = _copy(snap.estimator, robot)
        seq = copy.deepcopy(snap.seq, {id(snap.seq.p): params, id(snap.seq.task): snap.seq.task})
        loop = _copy(snap.loop, robot)
        prefix.restored += 1
    else:
        ctrl = build_controller(config.replaced({"rate_hz": 1.0 / dt}))
        world.reset(spec.shape, spec.hole_dx, spec.hole_dy, spec.hole_yaw, seed=spec.seed)
        estimator = ExternalWrenchEstimator(ctrl.robot)
        q, dq, _ = world.joint_state()
        ctrl.activate(q, 0.0)
        estimator.reset(q, dq)
        seq = SEQUENCES[spec.sequence][0](params, task_frame(world, ctrl))
        p, R = ctrl.robot.tcp_pose(q)
        pending = seq.start(Observation(0.0, p, R, np.zeros(6), safety_stops=ctrl.safety_stops))
        apply_commands(ctrl, pending, 0.0)
        # the estimate of the step before: what the controller's break conditions read
        loop = _Loop(0.0, 0, np.zeros(6), frozenset(), pending)
        if prefix is not None and key is not None:
            record = prefix if key == prefix._last_key else None
            prefix._last_key = key
    _steps(world, ctrl, estimator, seq, loop, n_max, on_step, record, key)
    t = loop.t
    if not seq.done:
        apply_commands(ctrl, seq.abort(
            f"trial did not finish within {limit:g} s of sim time (state {seq.state.value})", t
        ), t)
    return TrialResult(
        fault=seq.fault,
        success=bool(seq.success and seq.done),
        partial_success=bool(seq.partial_success),
        reason=seq.reason,
        sim_time_s=round(t, 6),
        wall_time_s=round(time.perf_counter() - wall0, 3),
        final_depth_mm=round(1e3 * seq.final_depth, 3),
        true_depth_mm=round(1e3 * world.insertion_depth(), 3),
        max_force_n=round(seq.max_force, 3),
        max_penetration_mm=round(1e3 * world.max_penetration(), 4),
        shape=spec.shape,
        hole_offset_mm=(1e3 * spec.hole_dx, 1e3 * spec.hole_dy),
        hole_yaw_deg=float(np.degrees(spec.hole_yaw)),
        seed=spec.seed,
        parameters=params.values,
        timeline=[(round(tt, 4), s) for tt, s in seq.timeline],
        sequence=spec.sequence,
    )


def _steps(
    world: SimWorld,
    ctrl: EdaController,
    estimator: ExternalWrenchEstimator,
    seq: SequenceMachine,
    loop: _Loop,
    n_max: int,
    on_step: StepHook | None,
    record: TrialPrefix | None,
    key: str | None,
) -> None:
    """Steps until the sequence is done or ``n_max`` steps were run; ``loop`` advanced in place. With
    ``record``, the state before the sequencer's update that enters ``PREFIX_END`` is recorded in it."""
    dt = world.config.timestep
    t, wrench, broken, pending = loop.t, loop.wrench, loop.broken, loop.pending
    out = loop.out
    machine = type(seq)
    end_state = machine.PREFIX_END
    # the states the table leads from into PREFIX_END: only their updates can end the prefix
    before_end = {a.value for a, _, b, _ in machine.TRANSITIONS if b.value == end_state}
    seq_before: SequenceMachine | None = None
    while loop.k < n_max:
        if out is None:
            q, dq, tau_meas = world.joint_state()
            out = ctrl.step(q, dq, t, wrench)
            if out.state is not None:  # the model terms at (q, dq) the controller already computed
                wrench = estimator.update_from_state(out.state, tau_meas, dt)
            else:
                wrench = estimator.update(q, dq, tau_meas, dt)
            if ctrl.motion_events:
                events = ctrl.motion_events
                broken = broken.union(e.id for e in events if e.event == BROKEN and e.kind == SUBMOVEMENT)
                events.clear()
        if record is not None and seq.state.value in before_end:
            seq_before = copy.deepcopy(seq, {id(seq.p): seq.p, id(seq.task): seq.task})
        cmds = seq.update(Observation(t, out.p, out.R, wrench, broken_submovements=broken,
                                      safety_stops=ctrl.safety_stops, safety_stop=ctrl.safety_stop))
        if record is not None and seq.state.value == end_state and seq_before is not None and key is not None:
            robot = ctrl.robot
            state = _Loop(t, loop.k, wrench.copy(), broken, [], _copy(out, robot))
            record._record(_Snapshot(key, world.save_state(), _copy(ctrl, robot), _copy(estimator, robot),
                                     seq_before, state), world)
            record = None
        elif record is not None and seq.done:
            record = None
        try:
            apply_commands(ctrl, cmds, t)
        except ValueError as exc:  # the controller refused a primitive: the trial fails, as on a robot
            cmds = seq.abort(f"the controller refused a command in {seq.state.value}: {exc}", t)
            apply_commands(ctrl, cmds, t)
        if pending:
            cmds, pending = pending + cmds, []
        if on_step is not None:
            on_step(t, world, ctrl, seq, wrench, out, cmds)
        if seq.done:
            break
        world.step(out.law.tau)
        out = None
        t += dt
        loop.k += 1
    loop.t, loop.wrench, loop.broken, loop.pending, loop.out = t, wrench, broken, pending, None
