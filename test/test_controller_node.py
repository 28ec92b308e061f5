"""The ``impedance_controller`` node over DDS, in a closed loop with the ``sim_bridge`` node.

Real nodes in subprocesses. One lockstep sim + controller pair serves the module (fixture ``loop``);
between tests the controller is deactivated, the sim reset (``/sim/reset``) and the controller
re-activated through its lifecycle services, so x0 starts at the measured home pose each time, and the
default impedance (with the default limits) is sent. The break-condition test runs a pair of its own
in a second ROS domain; the watchdog test, which kills a realtime bridge, is in
``test_controller_watchdog.py``.

Every torque command seen during the module is checked to be finite and within the iiwa 14 limits.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import rclpy
from conftest import REPO_ROOT, RosProcess
from geometry_msgs.msg import PoseStamped, Vector3, WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from eda_ros.controller.config import CONTROLLER_SCHEMA
from eda_ros.nodes.convert import seconds_to_stamp, stamp_to_seconds
from eda_ros_msgs.msg import (
    BreakCondition,
    Cancel,
    CartesianImpedance,
    ControllerState,
    MotionEvent,
    Oscillation,
    Submovement,
)
from eda_ros_msgs.srv import ResetSim

pytestmark = pytest.mark.slow

SIM = ["-m", "sim_bridge.node", "--ros-args", "-p"]
CTRL = ["-m", "eda_ros.nodes.impedance_controller", "--ros-args", "-p"]
TORQUE_LIMIT = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])  # [Nm] iiwa 14
JOINT_NAMES = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
DEFAULTS = CONTROLLER_SCHEMA.defaults()
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def default_impedance(transition: float = 0.0) -> CartesianImpedance:
    """The controller's configured impedance and limits as a message (stiffness frame tool)."""
    m = CartesianImpedance()
    m.header.frame_id = DEFAULTS["stiffness_frame"]
    m.stiffness = [float(v) for v in DEFAULTS["stiffness"]]
    m.damping_ratio = [float(v) for v in DEFAULTS["damping_ratio"]]
    m.nullspace_stiffness = float(DEFAULTS["nullspace_stiffness"])
    m.nullspace_damping_ratio = float(DEFAULTS["nullspace_damping_ratio"])
    m.max_control_force = [float(v) for v in DEFAULTS["max_control_force"]]
    m.max_path_deviation = [float(v) for v in DEFAULTS["max_path_deviation"]]
    m.max_cartesian_velocity = float(DEFAULTS["max_cartesian_velocity"])
    m.max_cartesian_angular_velocity = float(DEFAULTS["max_cartesian_angular_velocity"])
    m.transition_time = transition
    return m


def position(pose: Any) -> np.ndarray:
    return np.array([pose.position.x, pose.position.y, pose.position.z])


class Probe:
    """Test-side node: records the loop's topics, publishes primitives, calls the services."""

    def __init__(self, context: Context | None = None, name: str = "controller_node_test_probe") -> None:
        self.node = Node(name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.states: list[ControllerState] = []
        self.poses: list[tuple[float, np.ndarray]] = []  # (sim time [s], peg tip position [m])
        self.js_stamp = -1.0  # sim time of the last /joint_states [s]
        self.js_position: list[float] = []
        self.js_source_ns: list[int] = []  # publisher timestamps of /joint_states [ns, system clock]
        self.cmd_source_ns: list[int] = []  # publisher timestamps of torque commands [ns, system clock]
        self.n_cmd = 0
        self.bad_cmds: list[list[float]] = []  # non-finite, wrong length or over-limit commands
        self.max_torque_ratio = 0.0  # max |tau_i| / limit_i seen
        self.nodes: tuple[RosProcess, ...] = ()  # the nodes of a loop of the probe's own
        n = self.node
        n.create_subscription(ControllerState, "/eda/controller_state", self.states.append, 100)
        n.create_subscription(Float64MultiArray, "/eda/joint_torque_command", self._on_cmd, RELIABLE)  # type: ignore[arg-type]
        n.create_subscription(JointState, "/joint_states", self._on_js, qos_profile_sensor_data)  # type: ignore[arg-type]
        n.create_subscription(PoseStamped, "/sim/peg_pose", self._on_pose, 100)
        self.pub_sub = n.create_publisher(Submovement, "/eda/submovement", RELIABLE)
        self.pub_osc = n.create_publisher(Oscillation, "/eda/oscillation", RELIABLE)
        self.pub_imp = n.create_publisher(CartesianImpedance, "/eda/impedance", RELIABLE)
        self.pub_cancel = n.create_publisher(Cancel, "/eda/cancel", RELIABLE)
        self.pub_pose = n.create_publisher(PoseStamped, "/eda/virtual_trajectory", RELIABLE)
        self.pub_js = n.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)
        self.reset_client = n.create_client(ResetSim, "/sim/reset")
        self.lifecycle = n.create_client(ChangeState, "/impedance_controller/change_state")

    def watch_motion(self) -> None:
        """Also record /eda/motion_event and /eda/external_wrench (sim time [s], wrench (6,) [N, Nm])."""
        self.events: list[MotionEvent] = []
        self.wrenches: list[tuple[float, np.ndarray]] = []
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(MotionEvent, "/eda/motion_event", self.events.append, qos)
        self.node.create_subscription(WrenchStamped, "/eda/external_wrench", self._on_wrench, 1000)

    # ----- callbacks
    def _on_wrench(self, msg: WrenchStamped) -> None:
        f, m = msg.wrench.force, msg.wrench.torque
        self.wrenches.append((stamp_to_seconds(msg.header.stamp), np.array([f.x, f.y, f.z, m.x, m.y, m.z])))

    def _on_cmd(self, msg: Float64MultiArray, info: Any) -> None:
        self.n_cmd += 1
        self.cmd_source_ns.append(int(info["source_timestamp"]))
        tau = np.asarray(msg.data, dtype=np.float64)
        if tau.shape != (7,) or not np.all(np.isfinite(tau)) or np.any(np.abs(tau) > TORQUE_LIMIT + 1e-9):
            self.bad_cmds.append(list(msg.data))
        elif tau.size:
            self.max_torque_ratio = max(self.max_torque_ratio, float(np.max(np.abs(tau) / TORQUE_LIMIT)))

    def _on_js(self, msg: JointState, info: Any) -> None:
        self.js_stamp = stamp_to_seconds(msg.header.stamp)
        self.js_position = list(msg.position)
        self.js_source_ns.append(int(info["source_timestamp"]))

    def _on_pose(self, msg: PoseStamped) -> None:
        self.poses.append((stamp_to_seconds(msg.header.stamp), position(msg.pose)))

    # ----- helpers
    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, cond, timeout)

    def spin_for_sim(self, seconds: float, timeout: float = 120.0) -> float:
        """Spin until the sim clock advanced by ``seconds``; returns the sim time reached."""
        t_end = self.js_stamp + seconds
        assert self.spin_until(lambda: self.js_stamp >= t_end, timeout), (
            f"sim time stuck at {self.js_stamp:.3f} s (wanted {t_end:.3f} s)"
        )
        return self.js_stamp

    def state_after(self, t: float, timeout: float = 60.0) -> ControllerState:
        """The first controller_state stamped at or after sim time ``t``."""
        def found() -> bool:
            return bool(self.states) and stamp_to_seconds(self.states[-1].header.stamp) >= t

        assert self.spin_until(found, timeout), f"no controller_state at or after t = {t:.3f} s"
        return next(s for s in self.states if stamp_to_seconds(s.header.stamp) >= t)

    def call(self, client: Any, request: Any, timeout: float = 30.0) -> Any:
        assert client.wait_for_service(timeout_sec=timeout), f"service {client.srv_name} not available"
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f"service {client.srv_name} did not answer"
        return future.result()

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request()
        req.transition.id = transition_id
        return bool(self.call(self.lifecycle, req).success)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def start_node(args: list[str], name: str, env: dict[str, str] | None = None) -> RosProcess:
    return RosProcess([sys.executable, *args], env, REPO_ROOT, name)


# ---------------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def loop(request: pytest.FixtureRequest) -> Iterator[tuple[Probe, RosProcess, RosProcess]]:
    """One lockstep sim_bridge + impedance_controller pair and a probe, for the module."""
    sim = start_node([*SIM, "mode:=lockstep"], "sim_bridge")
    ctrl = start_node([*CTRL, "mode:=lockstep"], "impedance_controller")
    rclpy.init()
    probe = Probe()
    failed_before = request.session.testsfailed
    try:
        sim.wait_for_output("ready: mode lockstep", timeout=90.0)
        ctrl.wait_for_output("commanding", timeout=90.0)
        assert probe.spin_until(lambda: len(probe.states) > 0, 60.0), "no controller_state"
        yield probe, sim, ctrl
        if request.session.testsfailed > failed_before:
            raise AssertionError("a test of the module failed")  # show the nodes' output below
    except BaseException:
        for p in (sim, ctrl):
            sys.stderr.write(f"\n----- output of {p.name} -----\n{p.output()[-20000:]}\n")
        if request.session.testsfailed == failed_before:
            raise
    finally:
        probe.close()
        rclpy.try_shutdown()
        for p in (ctrl, sim):
            p.close()


@pytest.fixture
def press_loop() -> Iterator[Probe]:
    """A lockstep pair of its own (another ROS domain) whose bridge publishes its wrench estimate at every
    step, with a probe that records the motion events and the estimate; ``probe.nodes`` = (sim, ctrl)."""
    domain = (int(os.environ.get("ROS_DOMAIN_ID", "0")) + 131) % 233
    env = {"ROS_DOMAIN_ID": str(domain)}
    sim = start_node([*SIM, "mode:=lockstep", "-p", "aux_publish_rate:=1000.0"], "sim_bridge_press", env)
    ctrl = start_node([*CTRL, "mode:=lockstep"], "impedance_controller_press", env)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    probe = Probe(context, "controller_press_probe")
    probe.watch_motion()
    probe.nodes = (sim, ctrl)
    try:
        sim.wait_for_output("ready: mode lockstep", timeout=90.0)
        ctrl.wait_for_output("commanding", timeout=90.0)
        assert probe.spin_until(lambda: len(probe.states) > 0, 60.0), "no controller_state"
        rearm(probe, sim, ctrl)
        yield probe
    except BaseException:
        for p in (sim, ctrl):
            sys.stderr.write(f"\n----- output of {p.name} -----\n{p.output()[-20000:]}\n")
        raise
    finally:
        probe.close()
        rclpy.try_shutdown(context=context)
        for p in (ctrl, sim):
            p.close()


def rearm(probe: Probe, sim: RosProcess, ctrl: RosProcess) -> None:
    """From the home pose: controller deactivated, sim reset, controller activated, default impedance
    sent; the probe's records cleared."""
    assert sim.running() and ctrl.running(), "a node of the loop died"
    assert probe.transition(Transition.TRANSITION_DEACTIVATE)
    res = probe.call(probe.reset_client, ResetSim.Request(workpiece="square"))
    assert res.success, res.message
    n_js = len(probe.js_source_ns)
    # the sim re-publishes the reset state at its idle rate (same stamp: the clock stands still without
    # commands); the controller sees it before activation
    assert probe.spin_until(lambda: len(probe.js_source_ns) > n_js + 1, 30.0)
    assert probe.transition(Transition.TRANSITION_ACTIVATE)
    t_active = probe.js_stamp
    probe.pub_imp.publish(default_impedance())
    state = probe.state_after(t_active + 0.05)
    assert not state.path_deviation_stop and not state.watchdog_tripped
    probe.states.clear()
    probe.poses.clear()


@pytest.fixture
def fresh(loop: tuple[Probe, RosProcess, RosProcess], request: pytest.FixtureRequest) -> Iterator[Probe]:
    """The module's loop from the home pose (:func:`rearm`). Fails the test if any torque command was bad
    or a node died."""
    probe, sim, ctrl = loop
    rearm(probe, sim, ctrl)
    yield probe
    assert sim.running() and ctrl.running(), "a node of the module's loop died during the test"
    assert not probe.bad_cmds, f"bad torque commands: {probe.bad_cmds[:3]}"


def _tcp(probe: Probe, t_from: float, t_to: float) -> np.ndarray:
    """Peg tip positions (ground truth, /sim/peg_pose) stamped in [t_from, t_to] [s], shape (n, 3). Waits
    for a pose stamped at or after ``t_to`` first: the poses come on a topic of their own and can lag
    the controller states behind on a loaded machine."""
    assert probe.spin_until(lambda: bool(probe.poses) and probe.poses[-1][0] >= t_to, 60.0), (
        f"no /sim/peg_pose at or after t = {t_to:.3f} s"
    )
    return np.array([p for t, p in probe.poses if t_from <= t <= t_to])


# ---------------------------------------------------------------------------------------------- tests
def test_submovement_moves_the_tcp_to_its_target(fresh: Probe) -> None:
    probe = fresh
    t0 = probe.js_stamp
    start = probe.state_after(t0)
    p_start = position(start.x)
    msg = Submovement(id=7, duration=1.0, frame=Submovement.FRAME_WORLD, mode=Submovement.RELATIVE)
    msg.displacement.y = 0.02
    probe.pub_sub.publish(msg)
    mid = probe.state_after(t0 + 0.5)
    assert 7 in mid.active_submovements
    probe.spin_for_sim(2.2)  # 1 s move (+ delivery), 1 s settling
    end = probe.states[-1]
    target = p_start + np.array([0.0, 0.02, 0.0])
    assert list(end.active_submovements) == []
    assert np.allclose(position(end.x0), target, atol=1e-6), position(end.x0) - target
    t_end = stamp_to_seconds(end.header.stamp)
    tip = _tcp(probe, t_end - 0.2, t_end)
    err = np.max(np.linalg.norm(tip - target, axis=1))
    assert err < 1e-3, f"TCP {err * 1e3:.3f} mm from the target after settling"
    assert np.linalg.norm(position(end.x) - target) < 1e-3
    # it actually moved (x at mid-course between start and target)
    assert 0.002 < position(mid.x)[1] - p_start[1] < 0.018


def test_oscillation_shows_at_its_frequency(fresh: Probe) -> None:
    probe = fresh
    f, amp = 2.0, 0.005
    t0 = probe.js_stamp
    msg = Oscillation(id=3, frequency=f, rise_time=0.25, fall_time=0.1, frame=Oscillation.FRAME_WORLD,
                      amplitude_type=Oscillation.DISPLACEMENT, pattern=Oscillation.SINE)
    msg.amplitude = [0.0, amp, 0.0, 0.0, 0.0, 0.0]
    probe.pub_osc.publish(msg)
    probe.spin_for_sim(4.0)
    probe.pub_cancel.publish(Cancel(ids=[3]))
    probe.spin_for_sim(0.3)
    # 6 whole periods from 0.75 s after the send (envelope risen, transient decayed)
    t = np.array([t for t, _ in probe.poses])
    y = np.array([p[1] for _, p in probe.poses])
    window = (t >= t0 + 0.75) & (t < t0 + 0.75 + 6 / f)
    t, y = t[window], y[window] - np.mean(y[window])
    assert t.size > 500, f"only {t.size} pose samples in 3 s"
    # least-squares sine fit over a frequency grid (the samples are uniform in sim time)
    grid = np.arange(1.0, 3.0005, 0.001)
    power = [np.linalg.lstsq(np.column_stack([np.sin(2 * np.pi * g * t), np.cos(2 * np.pi * g * t)]),
                             y, rcond=None)[0] for g in grid]
    mags = np.hypot(*np.array(power).T)
    f_peak = float(grid[int(np.argmax(mags))])
    crossings = int(np.count_nonzero(np.diff(np.sign(y)) != 0))
    assert abs(f_peak - f) <= 0.1, f"dominant frequency {f_peak:.3f} Hz"
    assert 11 <= crossings <= 13, f"{crossings} zero crossings in 6 periods"
    measured_amp = float(np.max(mags))
    assert 0.5 * amp < measured_amp < 3.0 * amp, f"amplitude {measured_amp * 1e3:.2f} mm"
    # x0 itself carries exactly the commanded sine
    x0y = np.array([s.x0.position.y for s in probe.states if 3 in s.active_oscillations])
    assert abs((x0y.max() - x0y.min()) / 2 - amp) < 2e-4


def test_impedance_change_blends_over_its_transition_time(fresh: Probe) -> None:
    probe = fresh
    T = 0.5
    msg = default_impedance(transition=T)
    msg.stiffness = [100.0, 100.0, 100.0, 80.0, 80.0, 80.0]
    probe.spin_for_sim(0.05)  # some states at the old stiffness first
    probe.pub_imp.publish(msg)
    probe.spin_for_sim(1.5)
    ts = np.array([stamp_to_seconds(s.header.stamp) for s in probe.states])
    kx = np.array([s.impedance.stiffness[0] for s in probe.states])
    assert kx[0] == 800.0 and kx[-1] == 100.0
    t_a = ts[np.flatnonzero(kx < 800.0)[0]]  # first state blending
    t_b = ts[np.flatnonzero(kx == 100.0)[0]]  # first state at the new value
    # states come every 10 ms of sim time: the blend ends 0.5 s (+- one state period) after it began
    assert T - 0.015 <= t_b - t_a <= T + 0.015, f"blend took {t_b - t_a:.3f} s"
    blending = (ts >= t_a) & (ts < t_b)
    assert np.all((kx[blending] < 800.0) & (kx[blending] > 100.0))
    assert np.all(np.diff(kx[blending]) <= 0.0), "stiffness does not decrease monotonically"
    half = kx[np.argmin(np.abs(ts - (t_a + T / 2)))]
    assert 300.0 < half < 600.0, f"stiffness {half} halfway through the blend"
    assert all(abs(s.impedance.stiffness[3] - 80.0) < 1e-9 for s in probe.states)


def _bad_inputs(t_now: float) -> list[tuple[str, Any, str]]:
    """(publisher attribute, message, field named in last_error) for every bad-input class."""
    cases: list[tuple[str, Any, str]] = []

    def sub(field: str, **kw: Any) -> Submovement:
        m = Submovement(id=90, duration=1.0, frame="world")
        m.displacement.x = 0.01
        for k, v in kw.items():
            setattr(m, k, v)
        cases.append(("pub_sub", m, field))
        return m

    sub("displacement").displacement.y = float("nan")
    sub("rotation").rotation.z = float("inf")
    sub("duration", duration=0.0)
    sub("duration", duration=-1.0)
    sub("duration", duration=float("nan"))
    sub("duration", duration=float("inf"))
    sub("basis", basis="cubic")
    sub("frame", frame="base_link")
    sub("mode", mode=7)
    sub("start_time", start_time=seconds_to_stamp(t_now - 5.0) if t_now > 5.0 else seconds_to_stamp(-5.0))
    sub("rotation").rotation.x = 4.0  # angle >= pi
    sub("duration", duration=0.01)  # 10 mm in 10 ms: peak speed beyond max_cartesian_velocity
    m = sub("target.orientation", mode=Submovement.ABSOLUTE)
    m.target.position.x, m.target.orientation.w = 0.5, 0.0  # zero quaternion
    m = sub("target.position", mode=Submovement.ABSOLUTE)
    m.target.position.x, m.target.orientation.w = float("nan"), 1.0

    def brk(**kw: Any) -> BreakCondition:
        c = BreakCondition(type=BreakCondition.FORCE, threshold=10.0)
        for k, v in kw.items():
            setattr(c, k, v)
        return c

    sub("break_conditions[0].threshold", break_conditions=[brk(threshold=-10.0)])
    sub("break_conditions[1].threshold", break_conditions=[brk(), brk(threshold=float("nan"))])
    sub("break_conditions[0].threshold", break_conditions=[brk(threshold=float("inf"))])
    sub("break_conditions[0].threshold", break_conditions=[brk(threshold=0.0)])
    sub("break_conditions[0].min_duration", break_conditions=[brk(min_duration=-0.01)])
    sub("break_conditions[0].frame", break_conditions=[brk(frame="flange", use_axis=True)])
    sub("break_conditions[0].type", break_conditions=[brk(type=7)])
    sub("break_conditions[0].axis", break_conditions=[brk(use_axis=True)])  # zero length
    sub("break_conditions[0].axis", break_conditions=[brk(use_axis=True, axis=Vector3(x=float("nan")))])
    sub("break_conditions[0].axis", break_conditions=[brk(axis=Vector3(z=1.0))])  # axis without use_axis
    sub("break_conditions[0].joint", break_conditions=[brk(type=BreakCondition.JOINT_TORQUE, joint=7)])
    sub("break_conditions: at most 8", break_conditions=[brk() for _ in range(9)])

    def osc(field: str, **kw: Any) -> Oscillation:
        m = Oscillation(id=91, frequency=2.0, frame="world")
        m.amplitude = [0.0, 0.002, 0.0, 0.0, 0.0, 0.0]
        for k, v in kw.items():
            setattr(m, k, v)
        cases.append(("pub_osc", m, field))
        return m

    osc("amplitude").amplitude[0] = float("nan")
    osc("amplitude").amplitude[1] = 10.0  # 10 m
    osc("amplitude").amplitude[3] = -7.0  # rad
    osc("frequency", frequency=0.0)
    osc("frequency", frequency=-2.0)
    osc("frequency", frequency=5000.0)
    osc("frequency", frequency=float("nan"))
    osc("pattern", pattern="square_wave")
    osc("frame", frame="base_link")
    osc("amplitude_type", amplitude_type=9)
    osc("phase").phase[2] = float("inf")
    osc("rise_time", rise_time=-1.0)
    osc("duration", duration=-1.0)
    osc("start_time", start_time=seconds_to_stamp(t_now - 5.0) if t_now > 5.0 else seconds_to_stamp(-5.0))
    osc("break_conditions[0].threshold",
        break_conditions=[BreakCondition(type=BreakCondition.TORQUE, threshold=-1.0)])
    osc("break_conditions: at most 8",
        break_conditions=[BreakCondition(type=BreakCondition.TORQUE, threshold=1.0) for _ in range(9)])

    def imp(field: str, **kw: Any) -> CartesianImpedance:
        m = default_impedance()
        for k, v in kw.items():
            setattr(m, k, v)
        cases.append(("pub_imp", m, field))
        return m

    imp("stiffness").stiffness[0] = float("nan")
    imp("stiffness").stiffness[2] = float("inf")
    imp("stiffness").stiffness[1] = -100.0
    imp("stiffness").stiffness[0] = 1e9
    imp("damping_ratio").damping_ratio[0] = 5.0
    imp("damping_ratio").damping_ratio[4] = -0.1
    imp("damping_ratio").damping_ratio[5] = float("nan")
    imp("stiffness_matrix", stiffness_matrix=[1.0] * 35)
    imp("stiffness_matrix", stiffness_matrix=[float("nan")] * 36)
    indefinite = np.diag([800.0, 800.0, -800.0, 80.0, 80.0, 80.0])
    imp("stiffness_matrix", stiffness_matrix=indefinite.ravel().tolist())
    asymmetric = np.diag([800.0, 800.0, 800.0, 80.0, 80.0, 80.0])
    asymmetric[0, 1] = 300.0
    imp("stiffness_matrix", stiffness_matrix=asymmetric.ravel().tolist())
    imp("damping_matrix", damping_matrix=[1.0] * 7)
    imp("transition_time", transition_time=-0.5)
    imp("transition_time", transition_time=float("nan"))
    imp("max_path_deviation").max_path_deviation[0] = -0.01
    imp("max_control_force").max_control_force[2] = float("nan")
    imp("max_cartesian_velocity", max_cartesian_velocity=-1.0)
    imp("frame_id").header.frame_id = "base_link"

    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.pose.position.x, pose.pose.orientation.w = float("nan"), 1.0
    cases.append(("pub_pose", pose, "position"))
    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.pose.position.x, pose.pose.orientation.w = 0.5, 2.0
    cases.append(("pub_pose", pose, "orientation"))
    pose = PoseStamped()
    pose.header.frame_id = "base_link"
    pose.pose.position.x, pose.pose.orientation.w = 0.5, 1.0
    cases.append(("pub_pose", pose, "frame_id"))

    js = JointState(name=JOINT_NAMES, position=[0.0] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
    js.header.stamp = seconds_to_stamp(t_now)
    js.position[3] = float("nan")
    cases.append(("pub_js", js, "position"))
    js = JointState(name=JOINT_NAMES, position=[0.0] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
    js.header.stamp = seconds_to_stamp(t_now)
    js.velocity[0] = float("inf")
    cases.append(("pub_js", js, "velocity"))
    js = JointState(name=JOINT_NAMES, position=[0.0] * 6, velocity=[0.0] * 7, effort=[0.0] * 7)
    js.header.stamp = seconds_to_stamp(t_now)
    cases.append(("pub_js", js, "position"))
    return cases


def _lissajous_inputs(t_now: float) -> list[tuple[str, Any, str]]:
    """Bad Lissajous fields: rejected, but last_error names the core's field (or none), see the xfail."""
    cases: list[tuple[str, Any, str]] = []
    for field, axes, ratio in (("lissajous_axes", [1, 9], 2.0), ("lissajous_ratio", [0, 1], float("nan"))):
        m = Oscillation(id=92, frequency=2.0, frame="world", pattern="lissajous", lissajous_axes=axes,
                        lissajous_ratio=ratio)
        m.amplitude = [0.002, 0.002, 0.0, 0.0, 0.0, 0.0]
        cases.append(("pub_osc", m, field))
    m = Oscillation(id=93, frequency=2.0, frame="world", pattern="spiral", lissajous_axes=[0, 1],
                    spiral_growth=-1.0)
    m.amplitude = [0.002, 0.002, 0.0, 0.0, 0.0, 0.0]
    cases.append(("pub_osc", m, "spiral_growth"))
    return cases


def test_every_bad_input_is_rejected_with_safe_torques(fresh: Probe) -> None:
    _check_rejections(fresh, _bad_inputs)


def test_bad_lissajous_fields_are_named(fresh: Probe) -> None:
    _check_rejections(fresh, _lissajous_inputs)


def _check_rejections(probe: Probe, make_cases: Callable[[float], list[tuple[str, Any, str]]]) -> None:
    """Publish each bad message; each must be counted once, named in last_error, and change nothing."""
    probe.spin_for_sim(0.1)
    state0 = probe.states[-1]
    n_cmd0 = probe.n_cmd
    failures = []
    for attr, msg, field in make_cases(probe.js_stamp):
        before = probe.states[-1].rejected_inputs
        getattr(probe, attr).publish(msg)
        def counted(b: int = before) -> bool:
            return bool(probe.states[-1].rejected_inputs > b)

        got = probe.spin_until(counted, 30.0)
        # wait for one more state, so that a second (wrong) rejection or an acceptance would show
        t_seen = probe.js_stamp
        probe.state_after(t_seen + 0.02)
        last = probe.states[-1]
        label = f"{type(msg).__name__}.{field}"
        if not got:
            failures.append(f"{label}: not rejected (rejected_inputs stays {before})")
        elif last.rejected_inputs != before + 1:
            failures.append(f"{label}: rejected_inputs {before} -> {last.rejected_inputs}")
        elif field not in last.last_error:
            failures.append(f"{label}: last_error does not name it: {last.last_error!r}")
    probe.spin_for_sim(0.15)  # the loop must go on commanding after the rejections (>= 100 more commands)
    last = probe.states[-1]
    # nothing took effect: same impedance, no primitive, x0 where it was
    assert list(last.impedance.stiffness) == list(state0.impedance.stiffness)
    assert list(last.impedance.damping_ratio) == list(state0.impedance.damping_ratio)
    assert list(last.active_submovements) == [] and list(last.active_oscillations) == []
    assert np.linalg.norm(position(last.x0) - position(state0.x0)) < 1e-9
    assert not last.path_deviation_stop
    assert probe.n_cmd > n_cmd0 + 100, "the loop stopped commanding"
    assert not probe.bad_cmds, f"bad torque commands: {probe.bad_cmds[:3]}"
    assert probe.max_torque_ratio < 1.0
    assert not failures, "\n".join(failures)


def test_joint_state_with_wrong_names_is_rejected(fresh: Probe) -> None:
    probe = fresh
    probe.spin_for_sim(0.1)
    before = probe.states[-1].rejected_inputs
    # Deactivated, the lockstep sim's clock stands still and it re-publishes its state after 1 s: a state
    # stamped like that one is not "back in time", so only the names can make it invalid.
    assert probe.transition(Transition.TRANSITION_DEACTIVATE)
    n = len(probe.js_source_ns)
    assert probe.spin_until(lambda: len(probe.js_source_ns) > n + 1, 30.0)
    js = JointState(name=[f"other_joint_{i}" for i in range(7)], position=list(probe.js_position),
                    velocity=[0.0] * 7, effort=[0.0] * 7)
    js.header.stamp = seconds_to_stamp(probe.js_stamp)
    probe.pub_js.publish(js)
    probe.spin_until(lambda: False, 0.3)
    assert probe.transition(Transition.TRANSITION_ACTIVATE)
    last = probe.state_after(probe.js_stamp + 0.02)
    assert last.rejected_inputs == before + 1 and "name" in last.last_error, (
        f"a JointState with unknown joint names: rejected_inputs {before} -> {last.rejected_inputs}, "
        f"last_error {last.last_error!r}"
    )


def test_path_deviation_stop_when_the_tcp_is_blocked(fresh: Probe) -> None:
    probe = fresh
    t0 = probe.js_stamp
    p_home = position(probe.state_after(t0).x)
    # off the hole: the peg's bottom face over the fixture's top surface
    side = Submovement(id=11, duration=1.0, frame="world")
    side.displacement.y = 0.02
    probe.pub_sub.publish(side)
    probe.spin_for_sim(1.5)
    assert not probe.states[-1].path_deviation_stop
    down = Submovement(id=12, duration=3.0, frame="world")
    down.displacement.z = -0.12
    probe.pub_sub.publish(down)
    assert probe.spin_until(lambda: probe.states[-1].path_deviation_stop, 120.0), (
        f"no path deviation stop; last x0 - x = "
        f"{(position(probe.states[-1].x0) - position(probe.states[-1].x)) * 1e3} mm"
    )
    t_stop = stamp_to_seconds(next(s for s in probe.states if s.path_deviation_stop).header.stamp)
    probe.spin_for_sim(0.5)
    last = probe.states[-1]
    x, x0 = position(last.x), position(last.x0)
    assert last.path_deviation_stop, "the flag must stay set until re-activation"
    assert list(last.active_submovements) == []
    assert np.linalg.norm(x0 - x) < 5e-3, f"x0 - x = {(x0 - x) * 1e3} mm after the stop"
    # the peg stands on the fixture's top surface (z = 0.15), ~40 mm below home, not in the hole
    assert abs(x[2] - 0.15) < 3e-3, f"tip at z = {x[2]:.4f} m"
    assert abs(x[1] - (p_home[1] + 0.02)) < 2e-3
    # it stopped on the deviation: x0 was ~50 mm below x when it fired (within 1.4 s of the 3 s move)
    assert t_stop - t0 < 1.5 + 3.0
    assert not probe.bad_cmds


# ---------------------------------------------------------------------------------------- break conditions
def test_a_press_into_the_table_stops_at_its_break_condition(press_loop: Probe) -> None:
    """Over the fixture's top surface (z = 0.15 m), a submovement of x0 30 mm into it: with a 10 N force
    condition it stops within two control cycles of the estimated force (the bridge's /eda/external_wrench,
    here at 1 kHz) crossing 10 N, and /eda/motion_event names the condition; without it the same motion
    presses to the impedance's force, K_z 30 mm = 24 N."""
    probe = press_loop
    surface = 0.15

    def press(conditions: list[BreakCondition], sub_id: int) -> tuple[float, np.ndarray]:
        """To 3 mm over the surface, then the 33 mm press; (its start [s], x0 after it)."""
        side = Submovement(id=sub_id - 2, duration=1.0, frame="world")
        side.displacement.y = 0.02
        probe.pub_sub.publish(side)
        probe.spin_for_sim(1.4)
        above = Submovement(id=sub_id - 1, duration=1.0, frame="world")
        above.displacement.z = surface + 0.003 - position(probe.states[-1].x)[2]
        probe.pub_sub.publish(above)
        probe.spin_for_sim(1.4)
        down = Submovement(id=sub_id, duration=2.0, frame="world", break_conditions=conditions)
        down.displacement.z = -0.033
        t_start = probe.js_stamp
        probe.pub_sub.publish(down)
        probe.spin_for_sim(3.0)
        assert probe.spin_until(lambda: probe.wrenches[-1][0] >= t_start + 2.9, 60.0), "wrench samples lag"
        return t_start, position(probe.states[-1].x0)

    n_wrench = len(probe.wrenches)
    t_start, x0_end = press([BreakCondition(type=BreakCondition.FORCE, threshold=10.0)], 22)
    broken = [e for e in probe.events if e.event == MotionEvent.BROKEN]
    assert len(broken) == 1, [(e.id, e.event) for e in probe.events]
    event = broken[0]
    assert (event.kind, event.id, event.condition) == (MotionEvent.SUBMOVEMENT, 22, 0)
    assert event.value >= 10.0 and "10 N" in event.reason
    t_event = stamp_to_seconds(event.header.stamp)
    samples = [(t, w) for t, w in probe.wrenches[n_wrench:] if t >= t_start]
    k = next(i for i, (t, w) in enumerate(samples) if np.linalg.norm(w[:3]) >= 10.0)
    crossing = samples[k][0]
    gaps = np.diff([t for t, _ in samples[max(0, k - 5): k + 1]])
    assert k >= 5 and np.all(gaps < 0.0015), f"estimate samples lost before the crossing: {gaps}"
    assert 0.0 <= t_event - crossing <= 0.002 + 1e-6, (
        f"stopped {1e3 * (t_event - crossing):.1f} ms after the estimate crossed 10 N"
    )
    w = event.wrench.force
    assert np.linalg.norm([w.x, w.y, w.z]) == pytest.approx(event.value)
    started = [e for e in probe.events if e.id == 22 and e.event == MotionEvent.STARTED]
    assert len(started) == 1 and stamp_to_seconds(started[0].header.stamp) <= t_event
    # x0 stood still from the break on, K_z (x0 - x) ~ 10 N below the surface instead of 30 mm
    after = [position(st.x0) for st in probe.states if stamp_to_seconds(st.header.stamp) >= t_event]
    assert after and max(np.linalg.norm(p - x0_end) for p in after) < 1e-9
    assert surface - 0.02 < x0_end[2] < surface, f"x0 stopped at {x0_end[2]:.4f} m"
    last = probe.states[-1]
    assert 22 in last.broken_submovements and 22 not in last.active_submovements
    held = np.linalg.norm(probe.wrenches[-1][1][:3])
    x0_depth = surface - x0_end[2]
    assert held < 15.0, f"{held:.1f} N after the break"
    # refused: REJECTED names the field
    bad = Submovement(id=23, duration=1.0, frame="world",
                      break_conditions=[BreakCondition(type=BreakCondition.FORCE, threshold=-1.0)])
    probe.pub_sub.publish(bad)
    assert probe.spin_until(lambda: any(e.event == MotionEvent.REJECTED for e in probe.events), 30.0)
    rejected = next(e for e in probe.events if e.event == MotionEvent.REJECTED)
    assert rejected.id == 23 and "break_conditions[0].threshold" in rejected.reason

    rearm(probe, *press_loop.nodes)
    probe.events.clear()
    n_wrench = len(probe.wrenches)
    t_start, x0_end = press([], 32)
    assert not [e for e in probe.events if e.event == MotionEvent.BROKEN]
    assert x0_end[2] == pytest.approx(surface - 0.030, abs=1e-3)
    forces = [np.linalg.norm(w[:3]) for t, w in probe.wrenches[n_wrench:] if t >= t_start + 2.5]
    k_z = DEFAULTS["stiffness"][2]
    sys.stderr.write(f"break condition: stopped {1e3 * (t_event - crossing):.1f} ms after the estimate "
                     f"crossed 10 N, x0 {1e3 * x0_depth:.1f} mm below the surface, {held:.1f} N held; "
                     f"without it {np.mean(forces):.1f} N; event at {t_event:.3f} s: value "
                     f"{event.value:.4f}, wrench {event.wrench}\n")
    assert np.mean(forces) == pytest.approx(k_z * 0.030, rel=0.15), f"{np.mean(forces):.1f} N"
    assert not probe.bad_cmds
