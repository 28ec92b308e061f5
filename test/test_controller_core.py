"""EdaController (ROS-free): activation without a jump, blending, safety stops, force-type amplitudes."""

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pinocchio as pin
import pytest

from eda_ros.controller.eda_controller import EdaController, SafetyLimits
from eda_ros.core import realtime
from eda_ros.core.control_law import LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.realtime import PeriodStats, raise_other_threads, set_realtime_priority, sleep_until
from eda_ros.core.robot_model import RobotModel
from eda_ros.primitives import Oscillation, Submovement

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])
Z = CartesianImpedance([800] * 3 + [80] * 3, [0.7] * 6)


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _controller(robot, limits=None):
    c = EdaController(robot, Z, LawConfig(nullspace=JointImpedance(5.0, 0.7)), limits)
    c.activate(Q_HOME, 0.0)
    return c


def _loop(robot, ctrl, seconds, q=None, dt=1e-3, t0=0.0, hook=None):
    data = robot.model.createData()
    q = Q_HOME.copy() if q is None else q
    dq = np.zeros(7)
    outs = []
    for k in range(int(round(seconds / dt))):
        t = t0 + k * dt
        out = ctrl.step(q, dq, t)
        outs.append(out)
        ext = hook(q, t) if hook else np.zeros(7)
        dq = dq + dt * pin.aba(robot.model, data, q, dq, out.law.tau + ext)
        q = q + dt * dq
    return q, outs


def test_activation_holds_the_current_pose(robot):
    ctrl = _controller(robot)
    out = ctrl.step(Q_HOME, np.zeros(7), 0.0)
    assert np.allclose(out.law.tau, robot.gravity(Q_HOME), atol=1e-9)
    assert np.allclose(out.p0, out.p)


def test_impedance_change_blends_over_its_transition_time(robot):
    ctrl = _controller(robot)
    soft = CartesianImpedance([100] * 3 + [10] * 3, [0.7] * 6)
    ctrl.set_impedance(soft, 0.5, 1.0)
    assert np.allclose(ctrl.impedance_at(1.0).stiffness, Z.stiffness)
    mid = ctrl.impedance_at(1.25).stiffness[0]
    assert 100 < mid < 800 and mid == pytest.approx(450.0)
    assert ctrl.impedance_at(1.5) is soft


def test_force_type_oscillation_amplitude_goes_through_stiffness(robot):
    ctrl = _controller(robot)
    amp = ctrl.displacement_amplitude(np.array([0, 0, 0, 0, 0, 8.0]))
    assert amp[5] == pytest.approx(0.1)
    osc = ctrl.add_oscillation(Oscillation(0.0, amp, 4.5, hold_time=1.0), 0.0)
    assert osc.amplitude[5] == pytest.approx(0.1)


def test_path_deviation_stop_freezes_x0_at_the_measured_pose(robot):
    limits = SafetyLimits(max_path_deviation=np.array([0.01, 0.01, 0.01, 0.0, 0.0, 0.0]))
    ctrl = _controller(robot, limits)
    ctrl.add_submovement(Submovement(0.0, 1.0, [0.0, 0.0, -0.1]), 0.0)
    p_start = robot.tcp_pose(Q_HOME)[0]
    blocked_z = p_start[2] - 0.02

    def wall(q, t):
        """A stiff floor 20 mm below the start blocks the TCP."""
        p = robot.tcp_pose(q)[0]
        if p[2] < blocked_z:
            return robot.jacobian(q).T @ np.array([0, 0, 2e5 * (blocked_z - p[2]), 0, 0, 0])
        return np.zeros(7)

    q, outs = _loop(robot, ctrl, 1.5, hook=wall)
    assert ctrl.path_deviation_stop and any("path deviation" in e for e in ctrl.events)
    last = outs[-1]
    assert np.linalg.norm(last.p0 - last.p) < 0.005
    assert ctrl.trajectory is not None and ctrl.trajectory.submovements == []


@pytest.mark.parametrize(
    "impedance",
    [
        Z,
        CartesianImpedance([500] * 3 + [40] * 3, [0.6] * 6, frame="world"),
        Z + CartesianImpedance([100] * 3 + [10] * 3, [0.3] * 6, frame="world"),  # matrices: the other path
    ],
    ids=["tool", "world", "sum"],
)
def test_the_compiled_step_is_the_law_at_the_evaluated_x0(robot, impedance):
    """compute_along (x0 and the law in one call) gives what evaluate + compute give."""
    limits = np.zeros(8)
    ctrl = _controller(robot)
    ctrl.add_submovement(Submovement(0.0, 1.0, [0.02, -0.01, -0.03], [0.0, 0.1, 0.0]), 0.0)
    ctrl.add_oscillation(Oscillation(0.0, np.array([0, 0, 0, 0.0, 0.0, 0.05]), 4.5, rise_time=0.2), 0.0)
    twin = _controller(robot)
    twin.add_submovement(Submovement(0.0, 1.0, [0.02, -0.01, -0.03], [0.0, 0.1, 0.0]), 0.0)
    twin.add_oscillation(Oscillation(0.0, np.array([0, 0, 0, 0.0, 0.0, 0.05]), 4.5, rise_time=0.2), 0.0)
    q, dq = Q_HOME + 0.05, np.full(7, 0.2)
    for t in (0.1, 0.35, 0.6):
        rows = ctrl.trajectory.kernel_inputs(t)
        out, _, x0, checks = ctrl.law.compute_along(q, dq, rows, impedance, limits)
        ref_x0 = twin.trajectory.evaluate(t)
        ref, ref_st = twin.law.compute(q, dq, ref_x0.p, ref_x0.R, ref_x0.twist, impedance)
        assert np.allclose(x0.p, ref_x0.p, atol=1e-12) and np.allclose(x0.twist, ref_x0.twist, atol=1e-12)
        assert np.allclose(out.tau, ref.tau, atol=1e-9) and np.allclose(out.wrench, ref.wrench, atol=1e-9)
        assert np.allclose(out.pose_error, ref.pose_error, atol=1e-12)
        assert out.energy == pytest.approx(ref.energy)
        assert np.allclose(checks.twist, ref_st.J @ dq, atol=1e-12) and checks.path_dof == -1
        assert not checks.too_fast and not out.error


def test_a_non_finite_x0_in_the_compiled_step_gets_the_safe_torque(robot):
    ctrl = _controller(robot)
    good = ctrl.step(Q_HOME, np.zeros(7), 0.0)
    p_base, R_base, subs, oscs = ctrl.trajectory.kernel_inputs(0.001)
    bad = (np.array([np.nan, 0.0, 0.0]), R_base, subs, oscs)
    out, st, _, checks = ctrl.law.compute_along(Q_HOME, np.zeros(7), bad, Z, np.zeros(8))
    assert "non-finite input" in out.error and st is None and checks.path_dof == -1
    assert np.all(np.isfinite(out.tau)) and np.all(np.abs(out.tau - good.law.tau) <= 20.0 + 1e-9)


def test_a_measured_speed_over_the_limit_freezes_x0(robot):
    ctrl = _controller(robot, SafetyLimits(max_cartesian_velocity=0.2))
    ctrl.add_submovement(Submovement(0.0, 2.0, [0.1, 0.0, 0.0]), 0.0)
    slow = ctrl.step(Q_HOME, np.full(7, 0.01), 0.5)
    assert not slow.velocity_limited and ctrl.trajectory.submovements
    fast = ctrl.step(Q_HOME, np.full(7, 1.0), 0.6)
    assert fast.velocity_limited and np.allclose(fast.p0, fast.p) and not ctrl.trajectory.submovements
    assert any("velocity limit" in e for e in ctrl.events)


def test_a_non_finite_joint_state_gets_the_safe_torque(robot):
    ctrl = _controller(robot)
    ctrl.add_submovement(Submovement(0.0, 1.0, [0.0, 0.0, -0.05]), 0.0)
    good = ctrl.step(Q_HOME, np.zeros(7), 0.1)
    bad_q = Q_HOME.copy()
    bad_q[2] = np.nan
    out = ctrl.step(bad_q, np.zeros(7), 0.101)
    assert "non-finite" in out.law.error and out.state is None
    # finite, and within one step of the torque-rate limit (20000 Nm/s over 1 ms) of the last good torque
    assert np.all(np.isfinite(out.law.tau)) and np.all(np.abs(out.law.tau - good.law.tau) <= 20.0 + 1e-9)


def test_submovement_faster_than_the_velocity_limit_is_rejected(robot):
    ctrl = _controller(robot, SafetyLimits(max_cartesian_velocity=0.1))
    with pytest.raises(ValueError, match="max_cartesian_velocity"):
        ctrl.add_submovement(Submovement(0.0, 0.5, [0.1, 0.0, 0.0]), 0.0)
    ctrl.add_submovement(Submovement(0.0, 2.0, [0.1, 0.0, 0.0]), 0.0)


def test_absolute_target_and_cancel(robot):
    ctrl = _controller(robot)
    p, R = robot.tcp_pose(Q_HOME)
    ctrl.add_target(0.0, 1.0, p + np.array([0.02, 0.0, 0.0]), R, "min_jerk", 4, 0.0)
    assert ctrl.cancel({4}, 0.5) == [4]
    x_mid = ctrl.trajectory.evaluate(0.5).p
    assert np.allclose(ctrl.trajectory.evaluate(2.0).p, x_mid)


def test_step_before_activation_is_an_error(robot):
    ctrl = EdaController(robot, Z)
    with pytest.raises(RuntimeError, match="activate"):
        ctrl.step(Q_HOME, np.zeros(7), 0.0)


def test_shipped_controller_config_file_holds_overrides_of_the_schema_only():
    from eda_ros.config_paths import config_file
    from eda_ros.controller.config import CONTROLLER_SCHEMA

    shipped = CONTROLLER_SCHEMA.load_yaml(config_file("impedance_controller.yaml"), overrides_only=True)
    defaults = CONTROLLER_SCHEMA.defaults()
    assert not {k for k, v in shipped.items() if v == defaults[k]}, "a default repeated in the file"


# ------------------------------------------------------------------------------------------- loop timing
def test_realtime_priority_applies_to_the_calling_thread_or_says_why_not() -> None:
    seen: dict[str, object] = {}

    def loop() -> None:
        seen["refused"] = set_realtime_priority(12)
        seen["policy"] = os.sched_getscheduler(0)
        seen["priority"] = os.sched_getparam(0).sched_priority

    thread = threading.Thread(target=loop)
    thread.start()
    thread.join()
    if seen["refused"] == "":
        assert (seen["policy"], seen["priority"]) == (os.SCHED_FIFO, 12)
    else:  # an unprivileged user: the loop runs on under the normal scheduler, and says so
        assert "refused" in str(seen["refused"]) and seen["policy"] == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # only that thread changed
    assert set_realtime_priority(0) == ""
    for bad in (-1, 100, 1.5, True):
        with pytest.raises(ValueError, match="rt_priority"):
            set_realtime_priority(bad)  # type: ignore[arg-type]


_RAISE_OTHERS = """
import json, os, threading
from eda_ros.core.realtime import raise_other_threads
waiting = threading.Event()
helper = threading.Thread(target=waiting.wait)
helper.start()
seen = {}
def loop():
    seen["raised"], seen["why"] = raise_other_threads(7)
    seen["caller"] = os.sched_getscheduler(0)
caller = threading.Thread(target=loop)
caller.start()
caller.join()
seen["main"] = [os.sched_getscheduler(0), os.sched_getparam(0).sched_priority]
seen["helper"] = os.sched_getscheduler(helper.native_id)
waiting.set()
helper.join()
print(json.dumps(seen))
"""


def test_the_loop_raises_the_other_threads_of_its_process_or_says_why_not() -> None:
    """In a process of its own (it changes every thread of the process): the main thread and a helper
    go under SCHED_FIFO at the given priority, the calling thread is left alone."""
    done = subprocess.run([sys.executable, "-c", _RAISE_OTHERS], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    assert seen["caller"] == os.SCHED_OTHER
    if seen["why"] == "":
        assert seen["raised"] >= 2  # the main thread and the helper (and any the interpreter started)
        assert seen["main"] == [os.SCHED_FIFO, 7] and seen["helper"] == os.SCHED_FIFO
    else:  # an unprivileged user: the threads stay under the normal scheduler, and it says why
        assert "refused" in seen["why"] and seen["main"][0] == os.SCHED_OTHER
    assert raise_other_threads(0) == (0, "")


def test_sleep_until_returns_at_the_deadline_sleeping_in_slices(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a fake clock (a loaded machine must not change the count): a slept slice advances it by the
    slice plus 10 us of wake-up latency, each busy-wait read by 1 us."""
    clock = {"now": 100.0}
    sleeps: list[float] = []

    def fake_sleep(seconds: float) -> None:
        sleeps.append(seconds)
        clock["now"] += seconds + 1e-5

    def fake_monotonic() -> float:
        clock["now"] += 1e-6
        return clock["now"]

    monkeypatch.setattr(realtime.time, "sleep", fake_sleep)
    monkeypatch.setattr(realtime.time, "monotonic", fake_monotonic)
    deadline = clock["now"] + 0.003
    sleep_until(deadline, 1e-4, spin=2e-4)
    assert deadline <= clock["now"] < deadline + 1e-5  # returns at the deadline, busy-waiting the end
    assert len(sleeps) >= 20 and max(sleeps) <= 1e-4  # never one long sleep: the vCPU stays
    sleeps.clear()
    deadline = clock["now"] + 0.002
    sleep_until(deadline, 0.0)  # 0 = one sleep for the whole wait
    assert clock["now"] >= deadline and len(sleeps) == 1
    sleeps.clear()
    sleep_until(clock["now"] - 1.0, 1e-4, spin=2e-4)  # already late: no sleep at all
    assert sleeps == []


def test_period_stats_keep_the_newest_periods_and_count_late_ones() -> None:
    times = iter([0, 1_000_000, 2_000_000, 5_000_000, 6_000_000, 7_000_000])  # [ns]
    stats = PeriodStats(0.001, capacity=4, clock=lambda: next(times))
    assert stats.summary() == "0 cycles, no period measured"
    with pytest.raises(ValueError, match="nominal_period"):
        PeriodStats(0.0)
    for _ in range(6):
        stats.mark()
    assert stats.count == 6
    # the ring keeps the last 4 marks: 2, 5, 6, 7 ms
    np.testing.assert_allclose(stats.periods(), [0.003, 0.001, 0.001])
    assert "6 cycles, last 3 periods over 0.005 s" in stats.summary()
    assert "max 1.000 / 2.960 / 3.000 ms" in stats.summary()
    assert "33.33 % > 1.2 x 1 ms" in stats.summary()
    stats = PeriodStats(0.001)
    stats.mark()
    stats.mark()
    assert stats.count == 2 and stats.periods().shape == (1,) and stats.periods()[0] >= 0.0
    stats.reset()
    assert stats.count == 0 and stats.periods().size == 0


def test_an_impedance_that_cannot_be_blended_is_refused_when_set(robot):
    """A damping ratio blended into an explicit damping matrix has no meaning: refused by set_impedance
    (it used to pass and raise at every later step); with no transition it is a plain switch."""
    ctrl = _controller(robot)
    explicit = CartesianImpedance([800] * 3 + [80] * 3, [0.7] * 6, damping_matrix=np.eye(6) * 20.0)
    with pytest.raises(ValueError, match="cannot blend an explicit damping matrix"):
        ctrl.set_impedance(explicit, 0.5, 0.0)
    assert ctrl.impedance_at(1.0) is Z
    ctrl.set_impedance(explicit, 0.0, 0.0)
    assert np.all(np.isfinite(ctrl.step(Q_HOME, np.zeros(7), 0.001).law.tau))


def test_a_safety_stop_keeps_the_torque_rate_limit(robot):
    """The stop recomputes the torque from the measured pose; its rate limit starts from the torque last
    sent, not from the discarded first computation (which allowed twice the step)."""
    ctrl = _controller(robot, SafetyLimits(max_cartesian_velocity=0.5))
    cfg = ctrl.law.config
    allowed = cfg.torque_rate_limit * cfg.dt
    prev = ctrl.step(Q_HOME, np.zeros(7), 0.0).law.tau
    worst = 0.0
    for k in range(1, 30):
        q, dq = Q_HOME.copy(), np.zeros(7)
        if k >= 5:
            q[1] += 0.25  # measured away from x0
        if k == 5:
            dq[1] = 3.0  # and fast: the velocity stop
        tau = ctrl.step(q, dq, 1e-3 * k).law.tau
        worst = max(worst, float(np.max(np.abs(tau - prev) / allowed)))
        prev = tau
    assert ctrl.velocity_limited
    assert worst <= 1.0 + 1e-9


def test_re_arming_during_a_blend_holds_the_impedance_in_force(robot):
    ctrl = _controller(robot)
    soft = CartesianImpedance([200] * 3 + [20] * 3, [0.7] * 6)
    ctrl.set_impedance(soft, 1.0, 0.0)
    k_mid = ctrl.impedance_at(0.95).stiffness[0]
    ctrl.deactivate()
    ctrl.activate(Q_HOME, 0.95)
    assert ctrl.impedance_at(0.951).stiffness[0] == pytest.approx(k_mid)  # no jump back to 800
    assert ctrl.impedance_at(5.0).stiffness[0] == pytest.approx(k_mid)


def test_force_type_amplitude_uses_the_full_stiffness_matrix(robot):
    ctrl = _controller(robot)
    full = CartesianImpedance(
        [800] * 3 + [80] * 3, [0.7] * 6, stiffness_matrix=np.diag([2000.0] * 3 + [80.0] * 3)
    )
    ctrl.set_impedance(full, 0.0, 0.0)
    amp = ctrl.displacement_amplitude(np.array([10.0, 0, 0, 0, 0, 0]))
    assert amp[0] == pytest.approx(10.0 / 2000.0)
