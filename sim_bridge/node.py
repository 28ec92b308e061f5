"""``sim_bridge`` node: the PyBullet iiwa 14 world (``SimWorld``) on ROS 2 topics and services.

Run: ``ros2 run eda_ros sim_bridge`` or ``python -m sim_bridge.node [--gui] [--ros-args -p name:=value]``.
Parameters: :class:`SimNodeConfig` and every :class:`SimConfig` field (``sim_bridge/config.py``, flat
names, e.g. ``mode``, ``command_timeout``, ``timestep``, ``torque_noise_std``), with the overrides of
``config/sim_bridge.yaml`` (found through ``eda_ros.config_paths``) as their defaults.

Publishes (stamps are sim time [s], monotonic across resets; poses and wrenches in frame ``world``):
- ``/joint_states`` sensor_msgs/JointState, sensor-data QoS: position [rad], velocity [rad/s],
  effort = measured joint torque [Nm] (applied torque after clamping, plus configured sensor noise);
- ``/eda/external_wrench`` geometry_msgs/WrenchStamped [N, Nm]: the wrench the environment applies to
  the peg, **estimated from the measured joint torques** (momentum observer, ``ExternalWrenchEstimator``),
  world axes, reference point the TCP ``peg_tip`` (LOCAL_WORLD_ALIGNED);
- ``/sim/contact_wrench`` WrenchStamped: ground truth of the same wrench (PyBullet contact forces);
- ``/sim/peg_pose`` PoseStamped (pose of ``peg_tip``), ``/sim/insertion_depth`` std_msgs/Float64 [m];
- ``/clock`` rosgraph_msgs/Clock (sim time), ``/sim/command_dropout`` std_msgs/Bool (latched, realtime);
- ``/sim/hole_pose`` PoseStamped and ``/sim/workpiece`` std_msgs/String (latched, on start and reset): the
  true hole entry frame and the workpiece, for the ``trial_visualizer``.

Subscribes ``/eda/joint_torque_command`` std_msgs/Float64MultiArray (7 values [Nm], URDF joint order,
reliable QoS). Commands with NaN/inf or the wrong length are rejected (rate-limited log) and not applied;
torques beyond the URDF effort limits are clamped (counted, rate-limited log).

Parameter ``robot_profile`` (:mod:`eda_ros.robot_profile`; default ``sim``, the topics above): the bridge
speaks that robot stack's interfaces instead: its joint names, state, command and external-wrench topics and
types, its namespace, no velocity where the stack sends none, and, where the robot compensates its own
weight (FRI torque mode), g(q) added to every command.

Services: ``/sim/reset`` (eda_ros_msgs/ResetSim) and ``/sim/snapshot`` (eda_ros_msgs/Snapshot).

Modes (parameter ``mode``):
- ``realtime``: a thread steps the physics at 1/timestep (1 kHz) on absolute wall-clock deadlines with
  the latest command. A command older than ``command_timeout`` [s] (or none yet) means gravity
  compensation g(q) only, like a robot that drops out of command mode; the drop-out is logged and
  published on ``/sim/command_dropout``, and commanding resumes when commands return.
- ``lockstep``: every accepted command advances exactly one physics step, then the new state is
  published. Until the first command (and after a reset, or when no command came for 1 s) the current
  state is re-published at ``idle_publish_rate`` [Hz] so a controller can start.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from numpy.typing import NDArray
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, Header, String

from eda_ros.core import so3
from eda_ros.core.realtime import (
    PeriodStats,
    enter_realtime_loop,
    prepare_control_process,
    sleep_until,
)
from eda_ros.core.robot_model import RobotModel
from eda_ros.core.wrench_estimator import EstimatorConfig, ExternalWrenchEstimator
from eda_ros.nodes import convert, wire
from eda_ros.nodes.robot_io import COMMANDING_ACTIVE, message_type, tcp_to_flange
from eda_ros.nodes.ros_params import declare_schema, read_schema, refuse_undeclared_overrides
from eda_ros.robot_profile import FRI_STATE_TYPE, load_profile
from eda_ros_msgs.srv import ResetSim, Snapshot
from sim_bridge.config import MAX_HOLE_OFFSET, SimConfig, SimNodeConfig, node_schema
from sim_bridge.world import JOINT_NAMES, SimWorld, write_png

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
LOCKSTEP_STALL = 1.0  # [s] lockstep: no command for this long re-publishes the state
BEHIND_RESYNC_STEPS = 10  # realtime: this many periods late => skip ahead instead of catching up
LOG_THROTTLE = 1.0  # [s]
SPIN_TIMEOUT = 0.1  # [s] longest wait of one executor.spin_once (bounds the reaction to SIGINT/SIGTERM)

def parse_torque_command(data: Any, n: int = 7) -> NDArray[np.float64]:
    """The torque command (n,) [Nm] from ``Float64MultiArray.data``; ValueError names the problem.

    A writable copy: the array read from the serialized message is read-only, a second array type for the
    compiled torque clamp of ``SimWorld.step``, whose first call with it loaded that specialization from
    Numba's cache for 7-16 ms while holding the GIL (measured): no joint state went out meanwhile, and the
    controller's 10 ms watchdog tripped right after its first command."""
    tau = np.array(data, dtype=np.float64)
    if tau.shape != (n,):
        raise ValueError(f"data: expected {n} joint torques, got {tau.size}")
    if not np.all(np.isfinite(tau)):
        raise ValueError(f"data: torques must be finite, got {tau.tolist()}")
    return tau


class SimBridgeNode(Node):
    """ROS shell around one :class:`SimWorld`; all physics is in ``SimWorld``."""

    def __init__(self, gui: bool = False) -> None:
        super().__init__("sim_bridge")
        self.schema = node_schema()
        declare_schema(self, self.schema)
        refuse_undeclared_overrides(self)
        values = read_schema(self, self.schema)
        self.config = SimNodeConfig.from_values({k: values[k] for k in SimNodeConfig.schema().params})
        self.sim_config = SimConfig.from_values({k: values[k] for k in SimConfig.schema().params})
        self.profile = load_profile(self.config.robot_profile)
        if len(self.profile.joint_names) != len(JOINT_NAMES):
            raise ValueError(f"{self.profile.name}: joint_names: expected {len(JOINT_NAMES)} names, got "
                             f"{len(self.profile.joint_names)}")
        self.mode: str = self.config.mode
        self.dt = self.sim_config.timestep
        self._gui = bool(gui or self.config.gui)
        self.world = SimWorld(self.sim_config, gui=self._gui)
        self.robot = RobotModel.from_urdf(self.sim_config.urdf_path())
        # the node's own model (drop-out gravity compensation, wrench estimate) sees the simulated gravity
        self.robot.model.gravity.linear = np.array([0.0, 0.0, -self.sim_config.gravity])
        self.estimator = ExternalWrenchEstimator(
            self.robot,
            EstimatorConfig(observer_gain=self.config.observer_gain,
                            cutoff_hz=self.config.wrench_cutoff_hz),
        )
        # load the estimator's compiled kernels now, not in the first physics step (~1 s on first use)
        n = self.robot.n
        self.estimator.update(np.zeros(n), np.zeros(n), np.zeros(n), self.dt)
        self._lock = threading.RLock()
        self._time_offset = 0.0  # [s] published time = offset + world.time (monotonic across resets)
        self._cmd: NDArray[np.float64] | None = None
        self._cmd_received = -math.inf  # monotonic [s]
        self._dropout: bool | None = None
        self._waiting = True  # lockstep: no command since start or reset
        self._last_activity = time.monotonic()
        self._aux_period = 1.0 / self.config.aux_publish_rate
        self._last_aux = -math.inf  # sim time [s]
        self.steps = 0
        self.rejected = 0
        self.clamped_steps = 0
        self.dropouts = 0
        self.overruns = 0
        self.commanded_steps = 0  # realtime: steps since the first torque command
        self.fresh_steps = 0  # realtime: of those, steps with a command received since the step before
        self.periods = PeriodStats(self.dt)  # realtime: times of the physics steps
        self._running = False
        self._thread: threading.Thread | None = None

        self._reset_world(self.config.workpiece, self.config.hole_dx, self.config.hole_dy,
                          self.config.hole_yaw, None, self.config.seed)
        prof = self.profile
        self._pub_js = self.create_publisher(JointState, prof.topic(prof.state_topic),
                                             qos_profile_sensor_data)
        self._js_encoder = wire.JointStateEncoder(list(prof.joint_names), velocity=not prof.derive_velocity)
        # the external wrench as the stack reports it: our estimate, its external joint torques (the
        # observer's tau_ext) or its flange wrench estimate
        ext_type = JointState if prof.external == "joint_torque" else WrenchStamped
        self._pub_ext = self.create_publisher(ext_type, prof.topic(prof.external_topic), 10)
        if prof.external == "wrench":
            self._ext_frame = self.robot.model.getFrameId(prof.external_model_frame)
        self._pub_fri = None
        if prof.fri_state_topic:  # lbr_fri_ros2_stack's LBRState: FRI commanding at the profile's period
            self._fri_type = message_type(FRI_STATE_TYPE, f"{prof.name}: fri_state")
            self._pub_fri = self.create_publisher(self._fri_type, prof.topic(prof.fri_state_topic), 10)
        self._pub_contact = self.create_publisher(WrenchStamped, "/sim/contact_wrench", 10)
        self._pub_pose = self.create_publisher(PoseStamped, "/sim/peg_pose", 10)
        self._pub_depth = self.create_publisher(Float64, "/sim/insertion_depth", 10)
        self._pub_clock = self.create_publisher(Clock, "/clock", 10)
        self._pub_dropout = self.create_publisher(Bool, "/sim/command_dropout", LATCHED_QOS)
        self._pub_hole = self.create_publisher(PoseStamped, "/sim/hole_pose", LATCHED_QOS)
        self._pub_workpiece = self.create_publisher(String, "/sim/workpiece", LATCHED_QOS)
        self._publish_fixture()
        if prof.command_type == "lbr_fri_idl/LBRTorqueCommand":
            self.create_subscription(message_type(prof.command_type, f"{prof.name}: command.type"),
                                     prof.topic(prof.command_topic), self._on_lbr_command, COMMAND_QOS)
        else:
            self.create_subscription(Float64MultiArray, prof.topic(prof.command_topic), self._on_command,
                                     COMMAND_QOS, raw=True)
        self.create_service(ResetSim, "/sim/reset", self._on_reset)
        self.create_service(Snapshot, "/sim/snapshot", self._on_snapshot)
        if self.mode == "lockstep":
            self.create_timer(1.0 / self.config.idle_publish_rate, self._on_idle)

    # ----- lifecycle of the physics thread
    def start(self) -> None:
        """Say ready, publish the first state and, in realtime mode, start the physics thread.

        Call it after ``prepare_control_process``. A controller may start commanding on the first state,
        so nothing slow comes between it and the next ones: the collection runs before, the log line
        (rclpy's first log call in a process took 18-30 ms) too.
        """
        if self._thread is not None:
            return
        self.get_logger().info(
            f"ready: mode {self.mode}, robot profile {self.profile.name}, workpiece "
            f"{self.config.workpiece}, dt {self.dt * 1e3:g} ms, "
            f"{'GUI' if self._gui else 'headless'}"
        )
        self._publish_state(force_aux=True)
        if self.mode == "realtime":
            self._running = True
            self._thread = threading.Thread(target=self._loop, name="sim_bridge_physics", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop the physics thread (idempotent)."""
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._thread = None

    def close(self) -> None:
        """Stop, then release the PyBullet client."""
        self.stop()
        self.world.close()

    # ----- world
    def _reset_world(self, workpiece: str, dx: float, dy: float, yaw: float,
                     q0: NDArray[np.float64] | None, seed: int) -> None:
        """Validate (ValueError naming the field; nothing changes then) and rebuild the world."""
        if workpiece not in self.world.workpieces:
            raise ValueError(f"workpiece: unknown {workpiece!r}, "
                             f"expected one of {sorted(self.world.workpieces)}")
        for name, v in (("hole_dx", dx), ("hole_dy", dy), ("hole_yaw", yaw)):
            if not math.isfinite(v):
                raise ValueError(f"{name}: must be finite, got {v!r}")
        for name, v in (("hole_dx", dx), ("hole_dy", dy)):
            if abs(v) > MAX_HOLE_OFFSET:
                raise ValueError(f"{name}: the fixture allows at most {MAX_HOLE_OFFSET} m offset, got {v!r}")
        if q0 is not None:
            if q0.shape != (self.robot.n,):
                raise ValueError(f"joint_positions: expected {self.robot.n} values or none, got {q0.size}")
            bad = ~np.isfinite(q0) | (q0 < self.robot.lower) | (q0 > self.robot.upper)
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(f"joint_positions[{i}]: {q0[i]!r} outside the joint limits "
                                 f"[{self.robot.lower[i]:.4f}, {self.robot.upper[i]:.4f}] rad")
        with self._lock:
            # one step past the last published state: no two states share a stamp across a reset
            self._time_offset += self.world.time + self.dt if self.world.is_reset else 0.0
            self.world.reset(workpiece, dx, dy, yaw, q0, int(seed))
            q, dq, _ = self.world.joint_state()
            self.estimator.reset(q, dq)
            self._cmd = None
            self._cmd_received = -math.inf
            self._waiting = True
            self._last_aux = -math.inf

    def _on_reset(self, req: ResetSim.Request, res: ResetSim.Response) -> ResetSim.Response:
        q0 = np.asarray(req.joint_positions, dtype=np.float64) if len(req.joint_positions) else None
        try:
            self._reset_world(req.workpiece, req.hole_dx, req.hole_dy, req.hole_yaw, q0, int(req.seed))
        except ValueError as exc:
            res.success = False
            res.message = str(exc)
            self.get_logger().warning(f"/sim/reset rejected: {exc}")
            return res
        with self._lock:
            self._publish_state(force_aux=True)
        self._publish_fixture()
        res.success = True
        res.message = (f"reset: {req.workpiece}, hole offset ({req.hole_dx:g}, {req.hole_dy:g}) m, "
                       f"yaw {req.hole_yaw:g} rad, seed {req.seed}, t = {self._time_offset:.3f} s")
        self.get_logger().info(res.message)
        return res

    def _publish_fixture(self) -> None:
        """The true hole entry frame (/sim/hole_pose, +z out of the hole) and the workpiece, latched."""
        p, quat = self.world.hole_frame()
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.header.stamp = convert.seconds_to_stamp(self._time_offset + self.world.time)
        msg.pose = convert.pose_to_msg(p, so3.quat_to_matrix(quat))
        self._pub_hole.publish(msg)
        self._pub_workpiece.publish(String(data=self.world.workpiece.name))

    def _on_snapshot(self, req: Snapshot.Request, res: Snapshot.Response) -> Snapshot.Response:
        width, height = int(req.width) or 640, int(req.height) or 480
        path = Path(req.path) if req.path else self.world.cache_dir / f"snapshot_{time.time_ns()}.png"
        try:
            if not path.parent.is_dir():
                raise ValueError(f"path: directory {path.parent} does not exist")
            with self._lock:
                if self.mode == "realtime" and self._cmd is not None and self._dropout is False:
                    raise ValueError("rendering stops the physics for 0.1-1 s, which the commanding "
                                     "controller would see as a drop-out; use lockstep mode or stop "
                                     "commanding first")
                rgb = self.world.snapshot(width, height)
            write_png(path, rgb)
        except (ValueError, OSError) as exc:
            res.success, res.message = False, str(exc)
            return res
        res.success, res.message, res.path = True, f"wrote {width}x{height} PNG", str(path)
        return res

    # ----- commands
    def _on_command(self, raw: bytes) -> None:
        """A serialized torque command (read without rclpy's message conversion, eda_ros.nodes.wire)."""
        try:
            tau = parse_torque_command(wire.read_float64_array(raw), self.robot.n)
        except ValueError as exc:
            self._reject(exc)
            return
        self._take_command(tau)

    def _on_lbr_command(self, msg: Any) -> None:
        """lbr_fri_idl/LBRTorqueCommand: as the stack does, a torque whose joint_position is not finite is
        zeroed (lbr_fri_ros2/src/interfaces/torque_command.cpp)."""
        try:
            tau = parse_torque_command(msg.torque, self.robot.n)
        except ValueError as exc:
            self._reject(exc)
            return
        if not np.all(np.isfinite(np.asarray(msg.joint_position, dtype=np.float64))):
            tau = np.zeros(self.robot.n)
        self._take_command(tau)

    def _reject(self, exc: ValueError) -> None:
        self.rejected += 1
        self.get_logger().warning(f"torque command rejected ({self.rejected} so far), not applied: {exc}",
                                  throttle_duration_sec=LOG_THROTTLE)

    def _applied(self, cmd: NDArray[np.float64]) -> NDArray[np.float64]:
        """The joint torque [Nm] a command results in: plus g(q) where the profile's robot compensates its
        own weight (FRI torque mode adds the command to its gravity model)."""
        if not self.profile.robot_compensates_gravity:
            return cmd
        q, _, _ = self.world.joint_state()
        return cmd + self.robot.gravity(q)

    def _take_command(self, tau: NDArray[np.float64]) -> None:
        """A valid command (n,) [Nm]: kept for the physics thread (realtime) or stepped (lockstep)."""
        with self._lock:
            self._last_activity = time.monotonic()
            if self.mode == "realtime":
                self._cmd = tau
                self._cmd_received = self._last_activity
                return
            self._waiting = False
            self._step(self._applied(tau))

    def _on_idle(self) -> None:
        with self._lock:
            stalled = time.monotonic() - self._last_activity > LOCKSTEP_STALL
            if self._waiting or stalled:
                self._publish_state(force_aux=True)
                if stalled and not self._waiting:
                    self.get_logger().warning(f"lockstep: no torque command for {LOCKSTEP_STALL:g} s; "
                                              "re-publishing the state", throttle_duration_sec=5.0)

    # ----- stepping
    def _step(self, tau: NDArray[np.float64]) -> None:
        """One physics step with ``tau`` [Nm], estimator update and publication (lock held)."""
        self.world.step(tau)
        self.steps += 1
        if self.world.torque_clamped:
            self.clamped_steps += 1
            self.get_logger().warning(
                f"torque command beyond the effort limits clamped ({self.clamped_steps} steps so far)",
                throttle_duration_sec=LOG_THROTTLE)
        q, dq, tau_m = self.world.joint_state()
        self.estimator.update(q, dq, tau_m, self.dt)
        self._publish_state(q, dq, tau_m)

    def _set_dropout(self, dropout: bool, age: float) -> None:
        if dropout == self._dropout:
            return
        if dropout:
            self.dropouts += 1
            why = "no torque command yet" if math.isinf(age) else f"last command {age * 1e3:.0f} ms old"
            self.get_logger().error(f"command drop-out #{self.dropouts}: {why} (timeout "
                                    f"{self.config.command_timeout * 1e3:.0f} ms); "
                                    "gravity compensation only")
        elif self._dropout is not None:
            self.get_logger().info("torque commands are back: commanding resumed")
        self._dropout = dropout
        self._pub_dropout.publish(Bool(data=dropout))

    def _loop(self) -> None:
        """Realtime physics: one step per period on absolute monotonic deadlines."""
        period = self.dt
        timeout = self.config.command_timeout
        wake_slice = self.config.wake_slice
        enter_realtime_loop(self.config.rt_priority, self.get_logger())
        deadline = time.monotonic()
        last_step = -math.inf  # monotonic [s]
        while self._running:
            deadline += period
            delay = deadline - time.monotonic()
            if delay > 0.0:
                sleep_until(deadline, wake_slice)
            elif -delay > BEHIND_RESYNC_STEPS * period:
                self.overruns += 1
                self.get_logger().warning(f"physics {-delay * 1e3:.1f} ms behind wall clock, skipping ahead "
                                          f"({self.overruns} times)", throttle_duration_sec=LOG_THROTTLE)
                deadline = time.monotonic()
            if not rclpy.ok():
                break  # shutting down: the publishers' context is gone
            with self._lock:
                age = time.monotonic() - self._cmd_received
                dropout = self._cmd is None or age > timeout
                self._set_dropout(dropout, age)
                if dropout or self._cmd is None:
                    q, _, _ = self.world.joint_state()
                    tau = self.robot.gravity(q)
                else:
                    tau = self._applied(self._cmd)
                if self._cmd is not None:
                    self.commanded_steps += 1
                    self.fresh_steps += self._cmd_received > last_step
                last_step = time.monotonic()
                self.periods.mark()
                try:
                    self._step(tau)
                except RCLError:
                    if rclpy.ok():
                        raise
                    break

    # ----- publication
    def _publish_state(self, q: NDArray[np.float64] | None = None, dq: NDArray[np.float64] | None = None,
                       tau_m: NDArray[np.float64] | None = None, force_aux: bool = False) -> None:
        if q is None or dq is None or tau_m is None:
            q, dq, tau_m = self.world.joint_state()
        t_sim = self.world.time
        stamp = convert.seconds_to_stamp(self._time_offset + t_sim)
        self._pub_clock.publish(Clock(clock=stamp))
        self._pub_js.publish(self._js_encoder.encode(stamp, q, dq, tau_m))  # serialized
        if not force_aux and t_sim - self._last_aux < self._aux_period - 1e-9:
            return
        self._last_aux = t_sim
        self._publish_external(stamp, q)
        contact = WrenchStamped()
        contact.header.stamp, contact.header.frame_id = stamp, "world"
        contact.wrench = convert.wrench_to_msg(self.world.contact_wrench())
        self._pub_contact.publish(contact)
        p, quat = self.world.peg_pose()
        pose = PoseStamped()
        pose.header = contact.header
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        self._pub_pose.publish(pose)
        self._pub_depth.publish(Float64(data=self.world.insertion_depth()))


    def _publish_external(self, stamp: Any, q: NDArray[np.float64]) -> None:
        """The estimated external wrench in the profile's form (see ``__init__``), and the FRI state."""
        prof = self.profile
        if self._pub_fri is not None:
            fri = self._fri_type(sample_time=prof.control_period, session_state=COMMANDING_ACTIVE,
                                 time_stamp_sec=stamp.sec, time_stamp_nano_sec=stamp.nanosec)
            fri.measured_joint_position = q
            fri.external_torque = self.estimator.tau_ext
            self._pub_fri.publish(fri)
        if prof.external == "joint_torque":
            self._pub_ext.publish(JointState(header=Header(stamp=stamp), name=list(prof.joint_names),
                                             effort=self.estimator.tau_ext.tolist()))
            return
        ext = WrenchStamped()
        ext.header.stamp = stamp
        if prof.external == "wrench":
            ext.header.frame_id = prof.external_frame
            w = tcp_to_flange(self.robot, self.robot.data, q, self._ext_frame, self.estimator.wrench)
        else:
            ext.header.frame_id, w = "world", self.estimator.wrench
        ext.wrench = convert.wrench_to_msg(w)
        self._pub_ext.publish(ext)


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; ``--gui`` opens the PyBullet GUI."""
    argv = list(sys.argv if args is None else args)
    ros_argv = remove_ros_args(argv)
    parser = argparse.ArgumentParser(prog="sim_bridge", description=__doc__.split("\n")[0])
    parser.add_argument("--gui", action="store_true", help="PyBullet GUI window (needs a display)")
    opts = parser.parse_args(ros_argv[1:])
    rclpy.init(args=argv)
    try:
        node = SimBridgeNode(gui=opts.gui)
    except (ValueError, RuntimeError, FileNotFoundError) as exc:
        print(f"sim_bridge: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    executor = EventsExecutor()
    executor.add_node(node)
    prepare_control_process()
    node.start()
    try:
        # EventsExecutor.spin() of this rclpy busy-waits (60-85 % of a core, measured) and never returns on
        # SIGINT/SIGTERM; spin_once with a timeout idles and lets the signal handlers run.
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close()
        node.get_logger().info(
            f"stopped: {node.steps} steps, {node.rejected} rejected commands, "
            f"{node.clamped_steps} clamped steps, {node.dropouts} drop-outs, {node.overruns} overruns, "
            f"{node.fresh_steps} of {node.commanded_steps} commanded steps with a fresh command")
        if node.mode == "realtime":
            node.get_logger().info(f"physics loop: {node.periods.summary()}")
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
