"""``impedance_controller`` node: EDA primitives on topics -> joint torques at 1 kHz (shell over the core).

The robot's side follows the parameter ``robot_profile`` (:mod:`eda_ros.robot_profile`): by default (``sim``)
it subscribes ``/joint_states`` (sensor QoS) and publishes ``/eda/joint_torque_command``; a real stack's
profile names its own topics, joint names, message types and start-up checks. Subscribes ``/eda/submovement``,
``/eda/oscillation``, ``/eda/impedance``, ``/eda/virtual_trajectory`` (PoseStamped in world), ``/eda/cancel``;
publishes ``/eda/joint_torque_command`` (std_msgs/Float64MultiArray, Nm, in ``joint_names`` order),
``/eda/controller_state`` and ``/eda/motion_event`` (every start, end, break, cancel and rejection of a
submovement or oscillation; reliable, keep-last ``MOTION_EVENT_DEPTH``). The break conditions of the motions
are evaluated in every control step on the newest external wrench of the profile's source. A managed
(lifecycle) node: configure loads the model and parameters, activate sets x0 to the measured pose once the
profile's start-up checks pass (state period, external wrench), deactivate sends the hold torque and stops
commanding (so do a watchdog trip, SIGINT/SIGTERM and an exception in the loop);
:mod:`eda_ros.nodes.command_state` names these states and their transitions. With ``autostart`` (default) it
configures and activates itself. Time is the stamp of the joint states (sim time or robot time).
``/joint_states`` is taken serialized and read with :mod:`eda_ros.nodes.wire`; in realtime mode by the loop
thread at its deadline, so the executor thread holds the GIL only briefly and the loop does not wait
behind a joint-state callback.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from numpy.typing import NDArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState

from eda_ros.controller.config import CONTROLLER_SCHEMA, ControllerConfig, build_controller
from eda_ros.controller.eda_controller import OSCILLATION, SUBMOVEMENT, ControllerOutput, EdaController
from eda_ros.core.realtime import PeriodStats, enter_realtime_loop, prepare_control_process, sleep_until
from eda_ros.core.validation import finite_vector
from eda_ros.core.velocity import FilteredDifference
from eda_ros.nodes import convert, spin, wire
from eda_ros.nodes.command_state import CommandState, check_transition
from eda_ros.nodes.robot_io import CommandSender, ExternalWrench, FriState
from eda_ros.nodes.ros_params import check_update, declare_schema, read_schema, refuse_undeclared_overrides
from eda_ros.nodes.safety import ActivationGate, cap_impedance_limits
from eda_ros.robot_profile import RobotProfile, controller_values, load_profile, state_index
from eda_ros_msgs.msg import Cancel, ControllerState, MotionEvent, Oscillation, Submovement
from eda_ros_msgs.msg import CartesianImpedance as ImpedanceMsg

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
MOTION_EVENT_DEPTH = 1000  # events kept for a late or slow reader
MOTION_EVENT_QOS = QoSProfile(depth=MOTION_EVENT_DEPTH, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
SPIN_BEFORE_DEADLINE = 150e-6  # [s] the loop sleeps until this close to its deadline, then spins
CLOCK_RESET_AFTER = 3  # consecutive /joint_states older than the last sample => the clock went back
# lockstep: a state stamped like the one last answered is a re-publication (the simulator waiting or
# stalled); it is answered again only this long [s] after the last command (that answer was lost), or
# two commands would circulate and the simulation would step twice per cycle, on stale torques
REANSWER_AFTER = 1.5
# realtime: commanding starts (and resumes after a watchdog trip) once /joint_states have arrived for this
# many watchdog timeouts with no gap longer than one, as FRI commands only on a good connection: a
# stream that has just started can still stall while DDS settles, and would trip the watchdog at once
STEADY_TIMEOUTS = 2.0


@dataclass
class _Sample:
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    t: float  # stamp [s]
    received: float  # monotonic [s]
    seq: int


class ImpedanceControllerNode(LifecycleNode):
    """The node; all control math lives in :class:`EdaController`."""

    def __init__(self) -> None:
        super().__init__("impedance_controller")
        declare_schema(self, CONTROLLER_SCHEMA, read_only=False)
        refuse_undeclared_overrides(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.ctrl: EdaController | None = None
        self.config = ControllerConfig()
        self._lock = threading.Lock()
        self._sample: _Sample | None = None
        # realtime: the newest /joint_states as received (serialized) and when [monotonic s]; the loop
        # thread parses it, so the executor thread never holds the GIL long where the loop waits for it
        self._raw_state: tuple[bytes, float, int] | None = None  # + how many were received by then
        self._raw_taken: tuple[bytes, float, int] | None = None
        self._raw_count = 0
        self._seq = 0
        self._index: NDArray[np.int64] | None = None
        self._index_key = b""  # the serialized name sequence self._index was made for
        self._cmd_order: NDArray[np.int64] | None = None
        self.profile: RobotProfile | None = None
        self._sender: CommandSender | None = None
        self._external: ExternalWrench | None = None
        self._fri: FriState | None = None  # lbr_fri_ros2_stack: the FRI session and period
        self._gate: ActivationGate | None = None
        self._velocity: FilteredDifference | None = None  # the profile derives velocity from positions
        self._state = CommandState.UNCONFIGURED  # changed by _go alone
        self._tripped_pub = -1e9
        self._backwards = 0
        self._last_arrival = -1e9  # monotonic [s] of the newest joint state handled
        self._steady_since = 0.0  # monotonic [s]: joint states arrived without a gap > timeout since
        self._answered_t = -1.0  # lockstep: stamp [s] of the state last answered with a command
        self._answered_at = -1e9  # monotonic [s] of that answer
        self._rejected = 0
        self._last_error = ""
        self._thread: threading.Thread | None = None
        self._running = False
        self._periods: PeriodStats | None = None  # realtime: publication times of the torque commands
        self._last_out: ControllerOutput | None = None
        self._last_state_pub = 0.0
        self._subs: list[Subscription] = []
        self._pub_state: Publisher | None = None
        self._pub_events: Publisher | None = None

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Parameters are read on configure: a set is refused while configured, and checked otherwise."""
        if self.ctrl is not None:
            return SetParametersResult(
                successful=False, reason="read on configure: deactivate and clean up the node first"
            )
        return check_update(self, CONTROLLER_SCHEMA, params)

    # ----- lifecycle
    def _go(self, new: CommandState) -> None:
        """Lock held (or the loop stopped): enter the command state ``new`` (an allowed transition)."""
        check_transition(self._state, new)
        self._state = new

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            profile = load_profile(read_schema(self, CONTROLLER_SCHEMA)["robot_profile"])
            values = controller_values(read_schema(self, CONTROLLER_SCHEMA), profile)
            self.config = ControllerConfig.from_values(values)
            self.ctrl = build_controller(self.config)
            if len(profile.joint_names) != self.ctrl.robot.n:
                raise ValueError(f"{profile.name}: joint_names: the model has {self.ctrl.robot.n} joints, "
                                 f"the profile names {len(profile.joint_names)}")
            self.ctrl.warm_up()
            self._sender = CommandSender(self, profile)
            self._external = ExternalWrench(self, profile, self.ctrl.robot)
            self._fri = FriState(self, profile) if profile.fri_state_topic else None
        except ValueError as exc:
            self.get_logger().error(f"configure failed: {exc}")
            self.ctrl = None
            return TransitionCallbackReturn.FAILURE
        self.profile = profile
        robot = self.ctrl.robot
        self._cmd_order = np.array([robot.joint_names.index(n) for n in self.config.joint_names])
        self._velocity = (FilteredDifference(robot.n, profile.velocity_cutoff_hz)
                          if profile.derive_velocity else None)
        self._pub_state = self.create_publisher(ControllerState, "eda/controller_state", 10)
        self._pub_events = self.create_publisher(MotionEvent, "eda/motion_event", MOTION_EVENT_QOS)
        realtime = self.config.mode == "realtime"
        self._gate = ActivationGate(profile, check_period=realtime)
        self._subs = [
            self.create_subscription(
                JointState,
                profile.topic(profile.state_topic),
                self._keep_raw_state if realtime else self._on_joint_state,
                qos_profile_sensor_data,
                raw=True,
            ),
            self.create_subscription(
                Submovement, "eda/submovement", self._guard(self._on_submovement), COMMAND_QOS
            ),
            self.create_subscription(
                Oscillation, "eda/oscillation", self._guard(self._on_oscillation), COMMAND_QOS
            ),
            self.create_subscription(
                ImpedanceMsg, "eda/impedance", self._guard(self._on_impedance), COMMAND_QOS
            ),
            self.create_subscription(
                PoseStamped, "eda/virtual_trajectory", self._guard(self._on_pose), COMMAND_QOS
            ),
            self.create_subscription(Cancel, "eda/cancel", self._guard(self._on_cancel), COMMAND_QOS),
            *(x.subscription for x in (self._external, self._fri) if x is not None),
        ]
        self._go(CommandState.INACTIVE)
        self.get_logger().info(
            f"configured: robot profile {profile.name}, mode {self.config.mode}, "
            f"{self.config.rate_hz:g} Hz, TCP {self.config.tcp_frame}, state "
            f"{profile.topic(profile.state_topic)}, command {self._sender.topic} ({profile.command_type})"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        prepare_control_process()  # gc.collect() + freeze first: a collection later stalls the loop ~10 ms
        self._take_raw_state()  # realtime: the newest state received while inactive
        with self._lock:
            lockstep = self.config.mode == "lockstep"
            if self._sample is not None and (lockstep or self._steady()):
                self._start_commanding(self._sample)
            else:
                self._go(CommandState.WAITING)
                which = "the first" if lockstep else "a steady stream of"
                self.get_logger().info(f"activated: waiting for {which} /joint_states to set x0")
        if self.config.mode == "realtime":
            self._periods = PeriodStats(1.0 / self.config.rate_hz)
            self._running = True
            self._thread = threading.Thread(target=self._loop, name="eda_control_loop", daemon=True)
            self._thread.start()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_loop()
        self._send_hold("deactivated")
        with self._lock:
            self._go(CommandState.INACTIVE)
            if self.ctrl is not None and self.ctrl.active:
                self.ctrl.deactivate()
                self._publish_motion_events()
        self.get_logger().info("deactivated: not commanding")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_loop()
        for sub in self._subs:
            self.destroy_subscription(sub)
        self._subs = []
        command = self._sender.pub if self._sender is not None else None
        for pub in (self._pub_state, self._pub_events, command):
            if pub is not None:
                self.destroy_publisher(pub)
        self._pub_state = self._pub_events = None
        self._sender = self._external = self._fri = None
        self.ctrl = None
        self._go(CommandState.UNCONFIGURED)
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.stop_commanding("shutting down")
        return TransitionCallbackReturn.SUCCESS

    def stop_commanding(self, why: str) -> None:
        """Every exit path the process sees (SIGINT/SIGTERM, shutdown): stop the loop, send the hold
        torque."""
        self._stop_loop()
        self._send_hold(why)

    def _send_hold(self, why: str) -> None:
        """If commanding: send the hold torque at the last measured q and wait for its delivery, then stop.
        The robot stacks keep applying the last command, so this must be the last one."""
        with self._lock:
            if not self._state.commanding or self._sample is None:
                return
            self._go(CommandState.HELD)
            try:
                self._send_hold_locked(self._sample)
                assert self._sender is not None
                self._sender.flush()
            except Exception as exc:  # noqa: BLE001 - rclpy's context may be gone on shutdown
                self.get_logger().error(f"{why}: the hold torque could not be sent: {exc}")
                return
        self.get_logger().info(f"{why}: sent the hold torque, stopped commanding")

    def _send_hold_locked(self, sample: _Sample) -> None:
        """Lock held: send the hold torque at ``sample.q`` (g(q), or zeros where the robot compensates)."""
        if self.ctrl is None or self._sender is None or self._cmd_order is None:
            return
        hold = self.ctrl.law.hold_torque(sample.q)
        self.ctrl.law.tau_prev = hold  # a re-arm ramps from what the robot holds now
        self._sender.send(hold[self._cmd_order], sample.q[self._cmd_order])

    def _stop_loop(self) -> None:
        """Stop the realtime loop thread and log its command periods (gaps of a tripped watchdog count)."""
        self._running = False
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        self._thread = None
        if self._periods is not None:
            self.get_logger().info(f"control loop stopped: {self._periods.summary()}")
            self._periods = None

    # ----- inputs
    def _reject(self, what: str, exc: Exception) -> None:
        self._rejected += 1
        self._last_error = f"{what}: {exc}"
        self.get_logger().warning(f"rejected {self._last_error}", throttle_duration_sec=1.0)

    def _guard(self, handler: Callable[[Any, float], None]) -> Callable[[Any], None]:
        """Wrap a primitive handler: a bad message is logged (rate-limited), counted and has no effect."""

        def callback(msg: Any) -> None:
            with self._lock:
                if self.ctrl is None or not self.ctrl.active or self._sample is None:
                    self._reject(type(msg).__name__, RuntimeError("controller is not active"))
                    self._publish_rejected(msg, "controller is not active")
                    return
                try:
                    handler(msg, self._sample.t)
                except ValueError as exc:
                    self._reject(type(msg).__name__, exc)
                    self._publish_rejected(msg, str(exc))
                self._publish_motion_events()

        return callback

    def _publish_rejected(self, msg: Any, reason: str) -> None:
        """Lock held: REJECTED on /eda/motion_event for a refused Submovement or Oscillation."""
        kinds = ((Submovement, SUBMOVEMENT), (Oscillation, OSCILLATION))
        kind = next((k for cls, k in kinds if isinstance(msg, cls)), None)
        if kind is None or self._pub_events is None:
            return
        t = self._sample.t if self._sample is not None else 0.0
        wrench = self._external.wrench if self._external is not None else None
        self._pub_events.publish(convert.rejected_event_msg(kind, msg.id, t, reason, wrench))

    def _publish_motion_events(self) -> None:
        """Lock held: the controller's motion events on /eda/motion_event, in order."""
        assert self.ctrl is not None
        events = self.ctrl.motion_events
        if not events:
            return
        if self._pub_events is not None:
            for event in events:
                self._pub_events.publish(convert.motion_event_msg(event))
        events.clear()

    def _keep_raw_state(self, msg: bytes) -> None:
        """Executor thread, realtime: keep the serialized state for the loop thread."""
        self._raw_count += 1  # the executor thread alone writes it
        self._raw_state = (msg, time.monotonic(), self._raw_count)  # one reference swap: atomic under the GIL

    def _take_raw_state(self) -> None:
        """Loop thread: handle the newest serialized joint state, once."""
        raw = self._raw_state
        if raw is None or raw is self._raw_taken:
            return
        self._raw_taken = raw
        self._on_joint_state(raw[0], raw[1], raw[2])

    def _on_joint_state(self, raw: bytes, received: float | None = None, count: int | None = None) -> None:
        """Validate a serialized joint state received at ``received`` [monotonic s] (None: now), the
        ``count``-th received (None: each one is taken), and make it the sample (lockstep: the subscription
        callback)."""
        try:
            js = wire.parse_joint_state(raw, self._index_key)
            q, dq = self._order_state(js)
        except ValueError as exc:
            with self._lock:
                self._reject("JointState", exc)
            return
        self._accept_state(q, dq, js.stamp, received, count)

    def _accept_state(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], t: float, received: float | None,
        count: int | None = None,
    ) -> None:
        """Make a valid state (q [rad], dq [rad/s], stamp t [s]) the sample; activation and, in lockstep,
        the answer follow from it. Where the profile derives velocity, dq is derived here from the states
        taken (a state rejected for its stamp is not one)."""
        with self._lock:
            if self._sample is not None and t < self._sample.t:
                self._backwards += 1
                if self._backwards < CLOCK_RESET_AFTER:
                    back = self._sample.t - t
                    self._reject("JointState", ValueError(
                        f"header.stamp: goes back in time by {back:.6f} s "
                        f"(stamp {t:.9f} s, last sample {self._sample.t:.9f} s)"))
                    return
                # The source's clock really went back (simulator restarted, or the one sample ahead was
                # bogus): follow it instead of rejecting forever, re-arming x0 at the measured pose.
                self.get_logger().warning(
                    f"/joint_states clock went back by {self._sample.t - t:.6f} s for {self._backwards} "
                    "messages: following it, x0 re-armed at the measured pose"
                )
                self._sample = None
                if self._velocity is not None:
                    self._velocity.reset()  # its last stamp is on the old clock: it would hold its velocity
                if self._state in (CommandState.ARMED, CommandState.COMMANDING):
                    self._go(CommandState.REARMING)  # tripped: re-arms on steady states all the same
            self._backwards = 0
            if self._velocity is not None:
                dq = self._velocity.update(q, t)
            self._seq += 1
            arrival = time.monotonic() if received is None else received
            if arrival - self._last_arrival > self.config.watchdog_timeout:
                self._steady_since = arrival
            self._last_arrival = arrival
            self._sample = _Sample(q, dq, t, arrival, self._seq)
            assert self._gate is not None and self._external is not None
            self._gate.note_state(t, self._seq if count is None else count)
            self._external.q = q
            if self._state.pending and (self.config.mode == "lockstep" or self._steady()):
                self._start_commanding(self._sample)
            elif self._state.pending and self._refused():
                # waiting: refused; re-arming: keeps commanding from the old x0
                self._go(CommandState.REFUSED if self._state is CommandState.WAITING
                         else CommandState.COMMANDING)
            if self.config.mode == "lockstep" and self._state.commanding:
                now = time.monotonic()
                if t != self._answered_t or now - self._answered_at > REANSWER_AFTER:
                    self._answered_t, self._answered_at = t, now
                    self._control_step(self._sample)

    def _steady(self) -> bool:
        """Realtime: joint states have arrived for STEADY_TIMEOUTS watchdog timeouts without a gap."""
        return self._last_arrival - self._steady_since >= STEADY_TIMEOUTS * self.config.watchdog_timeout

    def _order_state(self, js: wire.WireJointState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """q, dq in the robot's joint order from a serialized state, joints mapped by the profile's names
        (any order, extra joints ignored; the index cached by name bytes). dq is zeros when the profile
        derives velocity."""
        assert self.profile is not None
        if self._index is None or not js.names_key or js.names_key != self._index_key:
            self._index = None
            names = js.decoded_names()
            self._index = np.array(state_index(names, self.profile.joint_names, self.profile.name))
            self._index_key = js.names_key
        n = len(self._index)
        q = finite_vector("position", js.position[self._index], n)
        if self._velocity is not None:
            return q, np.zeros(n)
        if js.velocity.size == 0:
            raise ValueError(f"velocity: empty, but the robot profile {self.profile.name!r} says measured")
        return q, finite_vector("velocity", js.velocity[self._index], n)

    def _on_submovement(self, msg: Submovement, t: float) -> None:
        assert self.ctrl is not None
        convert.add_submovement_msg(self.ctrl, msg, t, self.config.stale_stamp_tolerance)

    def _on_oscillation(self, msg: Oscillation, t: float) -> None:
        assert self.ctrl is not None
        convert.add_oscillation_msg(self.ctrl, msg, t, self.config.stale_stamp_tolerance)

    def _on_impedance(self, msg: ImpedanceMsg, t: float) -> None:
        assert self.ctrl is not None
        assert self.profile is not None
        cap_impedance_limits(msg, self.profile)
        z, transition, limits, max_force, nullspace = convert.impedance_from_msg(
            msg, self.config.stiffness_frame
        )
        self.ctrl.set_impedance(z, transition, t)
        self.ctrl.set_limits(limits)
        self.ctrl.law.set_max_control_force(max_force)
        if nullspace is not None:
            self.ctrl.law.set_nullspace(nullspace)

    def _on_pose(self, msg: PoseStamped, t: float) -> None:
        assert self.ctrl is not None
        if msg.header.frame_id not in ("", "world"):
            raise ValueError(f"header.frame_id: must be 'world', got {msg.header.frame_id!r}")
        p, R = convert.pose_from_msg("pose", msg.pose)
        self.ctrl.set_virtual_pose(p, R, t)

    def _on_cancel(self, msg: Cancel, t: float) -> None:
        assert self.ctrl is not None
        if not msg.all and not msg.ids:
            return  # Cancel.msg: empty ids with all = false cancel nothing
        self.ctrl.cancel(None if msg.all else {int(i) for i in msg.ids}, t, "/eda/cancel")

    # ----- control
    def _refused(self) -> bool:
        """Lock held, activation pending: True (logged, the caller leaves the pending state) if a start-up
        check of the robot profile fails."""
        assert self._gate is not None and self._external is not None
        verdict = self._gate.verdict(self._external.wrench, self._external.topic, self._fri)
        if not verdict:
            return False
        self._last_error = f"refused to command: {verdict}"
        self.get_logger().error(f"{self._last_error}; deactivate and activate to try again")
        return True

    def _start_commanding(self, sample: _Sample) -> None:
        assert self.ctrl is not None and self._gate is not None and self._external is not None
        if self._refused():
            self._go(CommandState.REFUSED)  # quiet until deactivated and activated again
            return
        if self._gate.verdict(self._external.wrench, self._external.topic, self._fri) is None:
            self._go(CommandState.WAITING)  # for the checks' inputs
            self.get_logger().info(f"waiting for {self._gate.waiting_for}", throttle_duration_sec=1.0)
            return
        if self._state is CommandState.TRIPPED:  # the loop saw fresh states, or the clock went back
            self.get_logger().warning("joint states are back: re-arming from the measured pose")
        self.ctrl.activate(sample.q, sample.t)
        self._last_state_pub = -1e9
        self._answered_t = -1.0
        self._go(CommandState.ARMED)
        self.get_logger().info("commanding: x0 set to the measured TCP pose")

    def _control_step(self, sample: _Sample) -> None:
        assert self.ctrl is not None and self._sender is not None and self._cmd_order is not None
        assert self._external is not None
        try:
            out = self.ctrl.step(sample.q, sample.dq, sample.t, self._external.wrench)
            if self._state is CommandState.ARMED:
                hold = self.ctrl.law.hold_torque(sample.q)
                error = ActivationGate.first_command(
                    out.law.tau, hold, self.ctrl.law.config.torque_rate_limit, self.ctrl.law.config.dt)
                if error:
                    raise ValueError(error)
                self._go(CommandState.COMMANDING)
        except ValueError as exc:  # a defect, not an input: stop commanding and say so, keep the loop
            self._last_error = f"controller step failed at t = {sample.t:.3f} s: {exc}; stopped commanding"
            self.get_logger().error(self._last_error)
            self._send_hold_locked(sample)
            # re-arming: a steady joint state re-arms x0 all the same
            self._go(CommandState.WAITING if self._state is CommandState.REARMING else CommandState.HELD)
            self._publish_state(sample.t)
            return
        if out.law.error:
            self._last_error = out.law.error
        events = self.ctrl.events
        if events:  # a safety stop (path deviation, velocity): say it once, with its numbers
            for event in events:
                self._last_error = event
                self.get_logger().error(f"t = {sample.t:.3f} s: {event}")
            events.clear()
        self._last_out = out
        self._sender.send(out.law.tau[self._cmd_order], sample.q[self._cmd_order])
        if self._periods is not None:  # realtime: the time of this command, before the state message
            self._periods.mark()
        if self.ctrl.motion_events:
            self._publish_motion_events()
        # decimated on the joint-state clock, so lockstep runs publish at the same sim-time rate
        if sample.t - self._last_state_pub >= 1.0 / self.config.state_publish_rate - 1e-9:
            self._last_state_pub = sample.t
            self._publish_state(sample.t)

    def _loop(self) -> None:
        """The realtime loop thread: :meth:`_run_loop`; an exception in it sends the hold torque."""
        try:
            self._run_loop()
        except Exception as exc:
            self._last_error = f"control loop failed: {exc!r}"
            self.get_logger().error(f"{self._last_error}; sending the hold torque")
            self._send_hold("control loop failed")
            raise

    def _run_loop(self) -> None:
        """1 kHz loop on absolute deadlines: sleeps of at most wake_slice, then SPIN_BEFORE_DEADLINE spun."""
        period = 1.0 / self.config.rate_hz
        timeout = self.config.watchdog_timeout
        wake_slice = self.config.wake_slice
        enter_realtime_loop(self.config.rt_priority, self.get_logger())
        deadline = time.monotonic()
        while self._running:
            if not self._state.commanding:
                self._take_raw_state()
                time.sleep(period)
                deadline = time.monotonic()
                continue
            deadline += period
            now = time.monotonic()
            if now - deadline > 10 * period:
                deadline = now  # descheduled for long: do not try to catch up
            else:
                sleep_until(deadline, wake_slice, SPIN_BEFORE_DEADLINE)
            self._take_raw_state()
            with self._lock:
                sample = self._sample
                if sample is None or not self._state.commanding:
                    continue
                now = time.monotonic()
                if now - sample.received > timeout:
                    if self._state is not CommandState.TRIPPED:
                        self._go(CommandState.TRIPPED)
                        self._last_error = f"watchdog: no joint states for more than {timeout * 1e3:.0f} ms"
                        self.get_logger().error(
                            f"{self._last_error}; sent the hold torque, stopped commanding")
                        self._send_hold_locked(sample)  # re-arms when states are back
                        self._tripped_pub = -1e9
                    if now - self._tripped_pub >= 1.0 / self.config.state_publish_rate:
                        self._tripped_pub = now  # keep reporting while tripped: silence would look dead
                        self._publish_state(sample.t)
                    continue
                if self._state is CommandState.TRIPPED:
                    if not self._steady():
                        continue  # states are back, not steady yet
                    self._start_commanding(sample)
                    if not self._state.commanding:
                        continue  # a start-up check refused or waits
                self._control_step(sample)

    def _publish_state(self, t: float) -> None:
        out = self._last_out
        if out is None or self._pub_state is None or self.ctrl is None:
            return
        tripped = self._state is CommandState.TRIPPED
        self._pub_state.publish(
            convert.controller_state_msg(
                out, t, self.ctrl, tripped, self._rejected, self._last_error, self._cmd_order
            )
        )


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; exit code 1 if configuration fails."""
    stop = spin.init(args)
    try:
        node = ImpedanceControllerNode()
    except ValueError as exc:  # a -p override of the wrong type, out of range or not declared
        print(f"impedance_controller: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    if node.get_parameter("autostart").value:
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            node.destroy_node()
            rclpy.shutdown()
            return 1
        node.trigger_activate()
    spin.spin_until_stopped([node], stop, lambda: node.stop_commanding("stopped by a signal"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
