"""``primitive_sequencer`` node: a peg-in-hole sequence over ROS (Algorithm 1, or the authors' campaign
protocol with ``sequence:=protocol``), driven only by primitives, impedance and the wrench.

Action server ``/eda/assemble`` (eda_ros_msgs/Assemble; goal overrides are ``key`` or ``key[i]`` with a
value; an invalid goal is rejected before anything moves; a goal sent before the controller runs waits
up to ``state_timeout`` for it). Subscribes ``/eda/controller_state`` (TCP pose, clock, the motions
running and those stopped by their break conditions) and
``/eda/external_wrench`` (estimated from joint torques; best effort, newest only); publishes
``/eda/submovement``, ``/eda/oscillation``, ``/eda/impedance``, ``/eda/cancel``, ``/eda/virtual_trajectory``,
``/eda/sequencer/state`` and ``/eda/trial_result``. The state machine is the same
:mod:`eda_ros.sequencer` machine the in-process runner uses. A result says ``faulted`` when this node
ended the trial for a reason outside the task (lost or late inputs, a start refused, a cancel).
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future

from eda_ros.core import so3
from eda_ros.nodes import convert, spin
from eda_ros.nodes.ros_params import declare_schema, read_schema, refuse_undeclared_overrides
from eda_ros.params import Config, param
from eda_ros.sequencer import (
    SEQUENCES,
    Command,
    Observation,
    SequenceMachine,
    TaskFrame,
    controller_config,
)
from eda_ros_msgs.action import Assemble
from eda_ros_msgs.msg import Cancel as CancelMsg
from eda_ros_msgs.msg import CartesianImpedance as ImpedanceMsg
from eda_ros_msgs.msg import ControllerState, SequencerState, TrialResult
from eda_ros_msgs.msg import Oscillation as OscillationMsg
from eda_ros_msgs.msg import Submovement as SubmovementMsg

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
WATCHDOG_PERIOD = 0.1  # [s] wall clock: checks for a pending cancel and a silent controller
WAIT_NOTICE = 1.0  # [s] wall clock: a goal still waiting for its inputs after this says what it waits for
LATEST_ONLY = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=qos_profile_sensor_data.durability
)

@dataclass(frozen=True)
class SequencerNodeConfig(Config):
    """The primitive_sequencer's own parameters (the sequence's are per-goal overrides), validated."""

    COMPONENT = "primitive_sequencer"

    hole_position: tuple[float, ...] = param(
        [0.58, 0.0, 0.15], "nominal hole entry centre in world", "m", -5.0, 5.0, 3
    )
    final_orientation: tuple[float, ...] = param(
        [],
        "TCP quaternion x y z w of the aligned peg; empty = the TCP orientation when the node's first goal "
        "arrives (kept for every later goal: a campaign's robot is not back at home between trials)",
    )
    shape: str = param("", "workpiece name recorded in the trial result")
    sequence: str = param(
        "algorithm1",
        "the sequence every goal runs: algorithm1 (the paper's Algorithm 1) or protocol (the authors' "
        "real-robot campaign protocol, eda-ros campaign --backend ros)",
        choices=tuple(SEQUENCES),
    )
    wrench_timeout: float = param(
        0.1, "a goal fails if the wrench estimate is older than this", "s", 0.001, 10.0
    )
    controller_timeout: float = param(
        5.0, "a running trial fails if no /eda/controller_state arrives for this long (wall clock)", "s",
        0.1, 600.0,
    )
    state_timeout: float = param(
        30.0,
        "a goal waits this long (wall clock) for an /eda/controller_state received after it arrived, a fresh "
        "wrench estimate and the controller's command subscriptions",
        "s",
        0.0,
        600.0,
    )

    def check(self) -> None:
        """The final orientation is empty or a unit quaternion."""
        q = self.final_orientation
        if q and (len(q) != 4 or abs(float(np.linalg.norm(q)) - 1.0) > 1e-3):
            raise ValueError(f"final_orientation: expected [] or a unit quaternion x y z w, got {list(q)}")


NODE_SCHEMA = SequencerNodeConfig.schema()


def overrides_from_goal(keys: list[str], values: list[float], sequence: str = "algorithm1") -> dict[str, Any]:
    """The sequence's overrides from the goal's parallel arrays; ``key[i]`` sets one element of a list."""
    if len(keys) != len(values):
        raise ValueError(f"override_keys/override_values: {len(keys)} keys but {len(values)} values")
    params_cls = SEQUENCES[sequence][1]
    base = params_cls.configured_defaults()
    schema = params_cls.schema()
    out: dict[str, Any] = {}
    for key, value in zip(keys, values, strict=True):
        name, _, index = key.partition("[")
        if name not in schema.params:
            raise ValueError(f"{key}: unknown parameter of {sequence}")
        if index:
            if not index.endswith("]") or not index[:-1].isdigit():
                raise ValueError(f"{key}: expected name[index]")
            current = out.get(name, base[name])
            if not isinstance(current, list):
                raise ValueError(f"{key}: {name} is not a list")
            seq = list(current)
            i = int(index[:-1])
            if i >= len(seq):
                raise ValueError(f"{key}: index out of range")
            seq[i] = value
            out[name] = seq
        else:
            out[name] = value
    params_cls.from_values(out)
    return out


def warm_up() -> None:
    """Start each sequence once on a synthetic observation and convert its commands, dropping them: the first
    call in a process loads the compiled kernels it uses (0.7 s on an idle 2-core machine, seconds on a
    busy one). Left to the first goal, that time falls between the goal's observation and its first
    commands, while a lockstep simulation runs on: the approach would start late on the state clock and
    time out."""
    R = np.diag([1.0, -1.0, -1.0])  # peg pointing down
    for machine, params_cls in SEQUENCES.values():
        seq = machine(params_cls.from_values({}), TaskFrame(np.zeros(3), R))
        convert.command_messages(seq.start(Observation(0.0, np.array([0.0, 0.0, 0.1]), R, np.zeros(6))), 0.0)



class PrimitiveSequencerNode(Node):
    """The ROS shell around a :class:`SequenceMachine` (``sequence``)."""

    def __init__(self) -> None:
        super().__init__("primitive_sequencer")
        declare_schema(self, NODE_SCHEMA)
        refuse_undeclared_overrides(
            self, "the sequence's parameters are per-goal overrides of /eda/assemble (override_keys/values)"
        )
        self.config = SequencerNodeConfig.from_values(read_schema(self, NODE_SCHEMA))
        self._lock = threading.Lock()
        self._seq: SequenceMachine | None = None
        self._fault = ""  # why the node itself ended the running trial (lost inputs, a cancel), if it did
        self._limits = controller_config(self.config.sequence)  # sent with every impedance
        self._R_final: np.ndarray | None = None  # the aligned orientation, latched at the first goal
        self._goal_handle: ServerGoalHandle | None = None
        self._done: Future | None = None
        self._wrench = np.zeros(6)
        self._wrench_t = -1.0
        self._last_obs: Observation | None = None
        self._t_start = 0.0
        self._overrides: dict[str, Any] = {}
        self._ready: Future | None = None  # set when the inputs a goal needs have arrived
        self._state_wall = -math.inf  # monotonic [s] of the newest /eda/controller_state
        self._goal_wall = -math.inf  # monotonic [s] at which the newest goal began to wait for its inputs
        self._pubs = {
            "/eda/submovement": self.create_publisher(SubmovementMsg, "eda/submovement", RELIABLE),
            "/eda/oscillation": self.create_publisher(OscillationMsg, "eda/oscillation", RELIABLE),
            "/eda/impedance": self.create_publisher(ImpedanceMsg, "eda/impedance", RELIABLE),
            "/eda/cancel": self.create_publisher(CancelMsg, "eda/cancel", RELIABLE),
            "/eda/virtual_trajectory": self.create_publisher(
                PoseStamped, "eda/virtual_trajectory", RELIABLE
            ),
        }
        self.pub_state = self.create_publisher(SequencerState, "eda/sequencer/state", 10)
        self.pub_result = self.create_publisher(TrialResult, "eda/trial_result", RELIABLE)
        warm_up()  # before the action server exists: a client sees it only once goals start at once
        # only the newest estimate matters: a deeper queue lags behind the state when this node falls behind
        self.create_subscription(WrenchStamped, "eda/external_wrench", self._on_wrench, LATEST_ONLY)
        self.create_subscription(ControllerState, "eda/controller_state", self._on_state, 10)
        self._server = ActionServer(
            self,
            Assemble,
            "eda/assemble",
            execute_callback=self._execute,
            goal_callback=self._on_goal,
            cancel_callback=self._on_cancel,
        )
        # a running trial also ends when the controller falls silent, and a cancel needs no new state
        self.create_timer(WATCHDOG_PERIOD, self._watchdog)

    def _on_cancel(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        """Accept; a goal still waiting for its inputs stops waiting."""
        with self._lock:
            if self._ready is not None and not self._ready.done():
                self._ready.set_result(False)
        return CancelResponse.ACCEPT

    def _watchdog(self) -> None:
        """End the running trial on a pending cancel or ``controller_timeout`` [s, wall clock] without
        /eda/controller_state (the states drive everything else)."""
        with self._lock:
            seq, gh, obs = self._seq, self._goal_handle, self._last_obs
            if seq is None or seq.done or obs is None:
                return
            silent = time.monotonic() - self._state_wall
            if gh is not None and gh.is_cancel_requested:
                self._fault = "cancelled by the client"
            elif silent > self.config.controller_timeout:
                self._fault = f"no /eda/controller_state for {silent:.1f} s (wall clock)"
            else:
                return
            cmds = seq.abort(self._fault, obs.t)
            self._send(cmds)
            self._publish_state(seq, obs.t)
            self._finish(seq, obs.t)

    def _on_goal(self, goal: Assemble.Goal) -> GoalResponse:
        try:
            overrides_from_goal(list(goal.override_keys), list(goal.override_values), self.config.sequence)
        except ValueError as exc:
            self.get_logger().error(f"rejected /eda/assemble goal: {exc}")
            return GoalResponse.REJECT
        with self._lock:
            if (self._seq is not None and not self._seq.done) or self._ready is not None:
                self.get_logger().error("rejected /eda/assemble goal: a trial is running")
                return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_wrench(self, msg: WrenchStamped) -> None:
        try:
            w = convert.wrench_from_msg("wrench", msg.wrench)
        except ValueError as exc:
            self.get_logger().warning(f"rejected WrenchStamped: {exc}", throttle_duration_sec=1.0)
            return
        with self._lock:
            self._wrench = w
            self._wrench_t = convert.stamp_to_seconds(msg.header.stamp)

    def _on_state(self, msg: ControllerState) -> None:
        try:
            p, R = convert.pose_from_msg("x", msg.x)
        except ValueError as exc:
            self.get_logger().warning(f"rejected ControllerState: {exc}", throttle_duration_sec=1.0)
            return
        t = convert.stamp_to_seconds(msg.header.stamp)
        with self._lock:
            self._state_wall = time.monotonic()
            obs = Observation(t, p, R, self._wrench.copy(), frozenset(msg.active_submovements),
                              frozenset(msg.broken_submovements), int(msg.safety_stops), msg.safety_stop)
            self._last_obs = obs
            if self._ready is not None and not self._ready.done() and not self._missing_inputs():
                self._ready.set_result(True)
            seq = self._seq
            if seq is None or seq.done:
                return
            gh = self._goal_handle
            if gh is not None and gh.is_cancel_requested:
                self._fault = "cancelled by the client"
                cmds = seq.abort(self._fault, t)
            elif t - self._wrench_t > self.config.wrench_timeout:
                self._fault = f"no /eda/external_wrench for {t - self._wrench_t:.3f} s"
                cmds = seq.abort(self._fault, t)
            else:
                cmds = seq.update(obs)
            self._send(cmds)
            self._publish_state(seq, t)
            if gh is not None:
                gh.publish_feedback(
                    Assemble.Feedback(
                        state=seq.state.value, depth=seq.depth, force=float(np.linalg.norm(self._wrench[:3]))
                    )
                )
            if seq.done:
                self._finish(seq, t)

    def _missing_inputs(self) -> str:
        """What a goal still lacks before it can start ('' = nothing); lock held. A goal starts from a
        controller state received after it arrived: an older one may come from a controller that has
        died since (its respawn not yet discovered here), on another clock."""
        for topic, pub in self._pubs.items():
            if pub.get_subscription_count() == 0:  # a command sent now would be lost
                return f"no subscriber on {topic} (is impedance_controller running?)"
        obs = self._last_obs
        if obs is None:
            return "no /eda/controller_state received"
        if self._state_wall < self._goal_wall:
            return "no /eda/controller_state received since the goal arrived"
        age = obs.t - self._wrench_t
        if age > self.config.wrench_timeout:
            what = "received" if self._wrench_t < 0.0 else f"newer than {age:.3f} s"
            return f"no /eda/external_wrench {what}"
        return ""

    async def _wait_for_inputs(self) -> str:
        """Wait up to ``state_timeout`` [s] for what ``_missing_inputs`` lists; "" or what is missing."""
        with self._lock:
            self._goal_wall = time.monotonic()
            self._ready = ready = Future()

        def still_waiting() -> None:
            notice.cancel()  # said once
            if not ready.done():
                with self._lock:
                    missing = self._missing_inputs()
                self.get_logger().info(f"assemble: waiting up to {self.config.state_timeout:g} s: {missing}")

        notice = self.create_timer(WAIT_NOTICE, still_waiting)
        timer = self.create_timer(
            max(self.config.state_timeout, 1e-3), lambda: ready.done() or ready.set_result(False)
        )
        await ready
        self.destroy_timer(timer)
        self.destroy_timer(notice)
        with self._lock:
            self._ready = None
            missing = self._missing_inputs()
        return f"{missing} within {self.config.state_timeout:g} s" if missing else ""

    def _send(self, cmds: list[Command]) -> None:
        # start time 0 = on receipt: this node may lag the controller's clock (a lockstep simulation runs
        # as fast as it can), and Algorithm 1 follows the motions through the ids the controller reports
        for topic, msg in convert.command_messages(cmds, 0.0, self._limits):
            self._pubs[topic].publish(msg)

    def _publish_state(self, seq: SequenceMachine, t: float) -> None:
        self.pub_state.publish(convert.sequencer_state_msg(seq, t, float(np.linalg.norm(self._wrench[:3]))))

    def _finish(self, seq: SequenceMachine, t: float) -> None:
        res = TrialResult(
            shape=self.config.shape,
            success=seq.success,
            partial_success=seq.partial_success,
            reason=seq.reason,
            duration=t - self._t_start,
            final_depth=seq.final_depth,
            max_force=seq.max_force,
            parameters_json=json.dumps(seq.p.values),
        )
        res.header.stamp = convert.seconds_to_stamp(t)
        self.pub_result.publish(res)
        if self._done is not None and not self._done.done():
            self._done.set_result(True)

    async def _execute(self, goal_handle: ServerGoalHandle) -> Assemble.Result:
        """Start the sequence and wait (without blocking the executor) until it ends or is cancelled."""
        goal = goal_handle.request
        overrides = overrides_from_goal(
            list(goal.override_keys), list(goal.override_values), self.config.sequence
        )
        missing = await self._wait_for_inputs()
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
            return Assemble.Result(
                success=False, reason="cancelled by the client before the start", faulted=True
            )
        if missing:
            self.get_logger().error(f"assemble: {missing}")
            goal_handle.abort()
            return Assemble.Result(success=False, reason=missing, faulted=True)
        with self._lock:
            obs = self._last_obs
            assert obs is not None
            q = self.config.final_orientation
            if self._R_final is None:
                self._R_final = so3.quat_to_matrix(np.array(q) / np.linalg.norm(q)) if q else obs.R.copy()
            task = TaskFrame(np.array(self.config.hole_position), self._R_final)
            machine, params_cls = SEQUENCES[self.config.sequence]
            seq = machine(params_cls.from_values(overrides), task)
            try:
                cmds = seq.start(Observation(obs.t, obs.p, obs.R, self._wrench.copy(),
                                             safety_stops=obs.safety_stops))
            except ValueError as exc:  # nothing sent, no trial left running
                self.get_logger().error(f"assemble: could not start: {exc}")
                goal_handle.abort()
                return Assemble.Result(success=False, reason=f"could not start: {exc}", faulted=True)
            self._seq = seq
            self._fault = ""
            self._t_start = t_start = obs.t
            self._goal_handle = goal_handle
            self._done = done = Future()
            self._send(cmds)
        self.get_logger().info(f"assemble: started with overrides {overrides}")
        await done
        with self._lock:
            self._goal_handle = None
        # a fault of the node (lost inputs, a cancel) is in seq.reason; one of the sequence in seq.fault
        fault = self._fault or seq.fault
        result = Assemble.Result(
            success=seq.success,
            reason=seq.fault if fault and not self._fault else seq.reason,
            duration=seq.timeline[-1][0] - t_start,
            final_depth=seq.final_depth,
            max_force=seq.max_force,
            partial_success=seq.partial_success,
            timeline_states=[state for _, state in seq.timeline],
            timeline_times=[t - t_start for t, _ in seq.timeline],
            faulted=bool(fault),
        )
        outcome = "fault" if fault else "success" if seq.success else "failure"
        self.get_logger().info(f"assemble: {outcome} - {result.reason}")  # logged before the client has it
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif seq.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    stop = spin.init(args)
    try:
        node = PrimitiveSequencerNode()
    except ValueError as exc:
        rclpy.logging.get_logger("primitive_sequencer").error(f"bad parameter: {exc}")
        rclpy.shutdown()
        return 1
    # Not the EventsExecutor: with it this node stopped taking /eda/external_wrench while a goal's
    # coroutine was pending (test_sequencer_node reproduced it 2 of 2 times); ~350 messages/s here.
    spin.spin_until_stopped([node], stop, executor=SingleThreadedExecutor())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
