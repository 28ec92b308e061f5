"""Break conditions (Sunrise's breakWhen) of submovements and oscillations, evaluated by EdaController's step:
the kernel's values, the stop where x0 is, min_duration, frames, joint torques, motion events, validation."""

import numpy as np
import pinocchio as pin
import pytest

from eda_ros.controller.eda_controller import BROKEN, CANCELLED, FINISHED, STARTED, EdaController
from eda_ros.core.control_law import LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.kernels.breaks import (
    BRK_COLUMNS,
    BRK_FIRED,
    BRK_SINCE,
    BRK_START,
    BRK_VALUE,
    evaluate_breaks,
)
from eda_ros.core.robot_model import RobotModel
from eda_ros.core.wrench_estimator import ExternalWrenchEstimator
from eda_ros.primitives import MAX_BREAK_CONDITIONS, BreakCondition, Oscillation, Submovement

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])
Z = CartesianImpedance([800] * 3 + [80] * 3, [0.7] * 6)
DT = 1e-3


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _controller(robot):
    c = EdaController(robot, Z, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    c.activate(Q_HOME, 0.0)
    return c


def _force(fz, fx=0.0):
    return np.array([fx, 0.0, fz, 0.0, 0.0, 0.0])


def _events(ctrl, event=None):
    return [e for e in ctrl.motion_events if event is None or e.event == event]


# ------------------------------------------------------------------------------------------- the kernel
def _row(cond, start=0.0):
    row = np.zeros(BRK_COLUMNS)
    row[: len(cond.kernel_constants)] = cond.kernel_constants
    row[BRK_START], row[BRK_SINCE] = start, -1.0
    return row


def test_the_kernel_values_are_the_wrench_magnitudes_components_and_joint_torques(robot):
    rng = np.random.default_rng(3)
    q = Q_HOME + rng.uniform(-0.3, 0.3, 7)
    R = robot.tcp_pose(q)[1]
    J = robot.jacobian(q)
    w = rng.normal(0.0, 5.0, 6)
    axis = np.array([0.3, -0.5, 0.8])
    unit = axis / np.linalg.norm(axis)
    cases = [
        (BreakCondition("force", 1.0), np.linalg.norm(w[:3])),
        (BreakCondition("torque", 1.0), np.linalg.norm(w[3:])),
        (BreakCondition("force", 1.0, axis), abs(unit @ w[:3])),
        (BreakCondition("force", 1.0, axis, "tool"), abs((R.T @ w[:3]) @ unit)),
        (BreakCondition("torque", 1.0, axis, "tool"), abs((R.T @ w[3:]) @ unit)),
        (BreakCondition("joint_torque", 1.0, joint=5), abs((J.T @ w)[5])),
    ]
    rows = np.array([_row(c) for c, _ in cases])
    evaluate_breaks(rows, 0.0, w, R, J)
    assert rows[:, BRK_VALUE] == pytest.approx([v for _, v in cases], rel=1e-12)


def test_the_kernel_waits_for_the_start_holds_min_duration_and_ignores_a_nan_wrench(robot):
    R, J = np.eye(3), robot.jacobian(Q_HOME)
    rows = np.array([_row(BreakCondition("force", 10.0, min_duration=0.003), start=0.010)])
    above, below = _force(11.0), _force(9.0)
    assert evaluate_breaks(rows, 0.009, above, R, J) == 0 and rows[0, BRK_SINCE] == -1.0  # not started
    for k, w in enumerate([above, above, below, above, above, above]):
        assert evaluate_breaks(rows, 0.010 + k * DT, w, R, J) == 0
    assert evaluate_breaks(rows, 0.016, above, R, J) == 1 and rows[0, BRK_FIRED] == 1.0  # 3 ms held
    assert evaluate_breaks(rows, 0.017, above, R, J) == 0  # fires once
    nan = np.array([_row(BreakCondition("force", 1.0))])
    assert evaluate_breaks(nan, 0.0, np.full(6, np.nan), R, J) == 0 and nan[0, BRK_SINCE] == -1.0


# ------------------------------------------------------------------------------------------- the controller
def test_a_broken_submovement_stops_where_x0_is_and_the_others_go_on(robot):
    ctrl = _controller(robot)
    p_start = ctrl.trajectory.pose_at(0.0)[0]
    down = Submovement(0.0, 1.0, [0.0, 0.0, -0.03], id=1, break_conditions=(BreakCondition("force", 10.0),))
    side = Submovement(0.0, 1.0, [0.02, 0.0, 0.0], id=2)
    ctrl.add_submovement(down, 0.0)
    ctrl.add_submovement(side, 0.0)
    x0 = []
    for k in range(1200):
        t = k * DT
        out = ctrl.step(Q_HOME, np.zeros(7), t, _force(12.0 if t >= 0.4 else 3.0))
        x0.append(out.p0.copy())
    broken = _events(ctrl, BROKEN)
    assert [(e.id, e.t, e.condition, e.value) for e in broken] == [(1, 0.4, 0, 12.0)]
    assert "10 N" in broken[0].reason and np.allclose(broken[0].wrench, _force(12.0))
    s_break = down.profile(0.4)[0]
    assert x0[400][2] == pytest.approx(p_start[2] - 0.03 * s_break, abs=1e-12)  # frozen in that step
    assert all(p[2] == pytest.approx(x0[400][2], abs=1e-12) for p in x0[400:])
    assert x0[-1][0] == pytest.approx(p_start[0] + 0.02, abs=1e-9)  # the lateral one finished
    assert list(ctrl.broken["submovement"]) == [1]
    assert [(e.id, e.event) for e in _events(ctrl) if e.event != BROKEN] == [
        (1, STARTED), (2, STARTED), (2, FINISHED)
    ]


def test_a_broken_oscillation_fades_out_over_its_fall_time(robot):
    ctrl = _controller(robot)
    osc = Oscillation(0.0, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.05]), 4.5, rise_time=0.1, fall_time=0.2, id=7,
                      break_conditions=(BreakCondition("torque", 2.0, np.array([0.0, 0.0, 1.0]), "tool"),))
    ctrl.add_oscillation(osc, 0.0)
    R_start = ctrl.trajectory.pose_at(0.0)[1]
    torque_z = R_start @ np.array([0.0, 0.0, 3.0])  # about the tool's z
    wrench_at = {True: np.array([0.0, 0.0, 0.0, *torque_z]), False: np.zeros(6)}
    angles = []
    for k in range(800):
        t = k * DT
        out = ctrl.step(Q_HOME, np.zeros(7), t, wrench_at[t >= 0.3])
        angles.append(np.linalg.norm(pin.log3(out.R0 @ R_start.T)))
    broken = _events(ctrl, BROKEN)
    assert [(e.kind, e.id, e.t) for e in broken] == [("oscillation", 7, 0.3)]
    assert max(angles[300:310]) > 0.01  # no jump: it falls from where it was
    assert max(angles[501:]) < 1e-12  # gone after the fall time
    assert list(ctrl.broken["oscillation"]) == [7]


def test_conditions_in_the_tool_frame_follow_the_measured_tcp_and_joint_torques_use_jt_f(robot):
    ctrl = _controller(robot)
    R = robot.tcp_pose(Q_HOME)[1]
    J = robot.jacobian(Q_HOME)
    w = np.array([*(R @ np.array([0.0, 0.0, 8.0])), 0.0, 0.0, 0.0])  # 8 N along the tool's z
    tau = J.T @ w
    j = int(np.argmax(np.abs(tau)))
    conds = {
        1: BreakCondition("force", 7.0, np.array([0.0, 0.0, 1.0]), "tool"),  # holds
        2: BreakCondition("force", 7.0, np.array([1.0, 0.0, 0.0]), "tool"),  # does not: across
        3: BreakCondition("joint_torque", 0.99 * abs(tau[j]), joint=j),  # holds
        4: BreakCondition("joint_torque", 1.01 * abs(tau[j]), joint=j),  # does not
    }
    for i, c in conds.items():
        ctrl.add_submovement(Submovement(0.0, 1.0, [0.0, 0.0, -0.01], id=i, break_conditions=(c,)), 0.0)
    ctrl.step(Q_HOME, np.zeros(7), 0.0, w)
    assert sorted(e.id for e in _events(ctrl, BROKEN)) == [1, 3]


def test_motion_events_name_start_finish_and_cancel(robot):
    ctrl = _controller(robot)
    ctrl.add_submovement(Submovement(0.25, 0.05, [0.0, 0.0, -0.001], id=1), 0.0)
    ctrl.add_submovement(Submovement(0.0, 5.0, [0.0, 0.0, -0.001], id=2), 0.0)
    ctrl.add_oscillation(Oscillation(0.0, np.array([0.0, 0.0, 0.001, 0, 0, 0]), 2.0, id=3), 0.0)
    for k in range(400):
        ctrl.step(Q_HOME, np.zeros(7), k * DT)
    ctrl.cancel({2}, 0.4)
    ctrl.set_virtual_pose(*robot.tcp_pose(Q_HOME), 0.45)
    got = [(e.id, e.event, round(e.t, 6)) for e in ctrl.motion_events]
    assert got == [(2, STARTED, 0.0), (3, STARTED, 0.0), (1, STARTED, 0.25), (1, FINISHED, 0.3),
                   (2, CANCELLED, 0.4), (3, CANCELLED, 0.45)]


def test_break_conditions_are_validated_naming_the_field(robot):
    for kwargs, field in [
        ({"type": "force", "threshold": -1.0}, "threshold"),
        ({"type": "force", "threshold": float("nan")}, "threshold"),
        ({"type": "force", "threshold": float("inf")}, "threshold"),
        ({"type": "force", "threshold": 1.0, "min_duration": -0.1}, "min_duration"),
        ({"type": "force", "threshold": 1.0, "frame": "base"}, "frame"),
        ({"type": "force", "threshold": 1.0, "axis": np.zeros(3)}, "axis"),
        ({"type": "force", "threshold": 1.0, "axis": np.array([0.0, np.inf, 0.0])}, "axis"),
        ({"type": "grip", "threshold": 1.0}, "type"),
        ({"type": "joint_torque", "threshold": 1.0, "joint": -1}, "joint"),
        ({"type": "joint_torque", "threshold": 1.0, "axis": np.ones(3)}, "axis"),
    ]:
        with pytest.raises(ValueError, match=f"break_condition.{field}"):
            BreakCondition(**kwargs)
    many = tuple(BreakCondition("force", 10.0 + i) for i in range(MAX_BREAK_CONDITIONS + 1))
    with pytest.raises(ValueError, match=f"submovement.break_conditions: at most {MAX_BREAK_CONDITIONS}"):
        Submovement(0.0, 1.0, break_conditions=many)
    with pytest.raises(ValueError, match="oscillation.break_conditions: at most"):
        Oscillation(0.0, np.zeros(6), 1.0, break_conditions=many)
    ctrl = _controller(robot)
    with pytest.raises(ValueError, match=r"submovement.break_conditions\[0\].joint: a joint index 0 .. 6"):
        ctrl.add_submovement(Submovement(0.0, 1.0, break_conditions=(BreakCondition("joint_torque", 1.0,
                                                                                    joint=7),)), 0.0)
    assert ctrl.trajectory.submovements == []


def test_a_press_into_a_table_stops_at_the_estimated_force_or_goes_on_to_the_impedance_force(robot):
    """Closed loop on the Pinocchio model against a stiff table 10 mm below the TCP, the wrench estimated from
    the joint torques by the momentum observer: with a 10 N break condition the 30 mm press stops within two
    cycles of the estimate crossing 10 N and the force stays near it; without, it presses to
    K (x0 - x) = 800 N/m * 20 mm = 16 N."""
    data = robot.model.createData()
    table_z = robot.tcp_pose(Q_HOME)[0][2] - 0.01

    def press(conditions):
        ctrl = _controller(robot)
        est = ExternalWrenchEstimator(robot)
        q, dq = Q_HOME.copy(), np.zeros(7)
        est.reset(q, dq)
        ctrl.add_submovement(Submovement(0.0, 1.5, [0.0, 0.0, -0.03], id=5, break_conditions=conditions), 0.0)
        wrench, crossed, forces = np.zeros(6), None, []
        for k in range(2500):
            t = k * DT
            out = ctrl.step(q, dq, t, wrench)
            p = robot.tcp_pose(q)[0]
            f_table = np.array([0, 0, 2e5 * max(0.0, table_z - p[2]), 0, 0, 0])
            ext = robot.jacobian(q).T @ f_table
            wrench = est.update(q, dq, out.law.tau, DT)
            forces.append(np.linalg.norm(wrench[:3]))
            if crossed is None and forces[-1] >= 10.0:
                crossed = t  # the estimate the controller reads in the next step
            dq = dq + DT * pin.aba(robot.model, data, q, dq, out.law.tau + ext)
            q = q + DT * dq
        return ctrl, crossed, forces

    ctrl, crossed, forces = press((BreakCondition("force", 10.0),))
    (event,) = _events(ctrl, BROKEN)
    assert crossed is not None and 0.0 < event.t - crossed <= 2 * DT + 1e-9
    assert event.value >= 10.0 and event.condition == 0
    assert forces[-1] < 12.0
    free, _, forces_free = press(())
    assert not _events(free, BROKEN)
    assert forces_free[-1] == pytest.approx(800.0 * 0.02, rel=0.08)


# ------------------------------------------------------------------------------------------- the sequences
def _trial_breaks(sequence, overrides):
    """An in-process trial; (result, [(t, state, ids the controller broke)] at each change of them)."""
    from eda_ros.trial.runner import TrialSpec, run_trial

    seen = [(0.0, "", ())]

    def hook(t, world, ctrl, seq, wrench, out, cmds):
        ids = tuple(ctrl.broken["submovement"])
        if ids != seen[-1][2]:
            seen.append((t, seq.state.value, ids))

    result = run_trial(TrialSpec("square", sequence=sequence, overrides=overrides), on_step=hook)
    return result, seen[1:]


def test_algorithm1_s_search_ends_on_the_controller_s_break_of_its_linrel():
    result, breaks = _trial_breaks("algorithm1", {})
    assert result.success
    align = next(t for t, s in result.timeline if s == "ALIGN")
    (t_break, state, ids), = breaks
    assert state == "ALIGN" and len(ids) == 1 and t_break == pytest.approx(align, abs=1.5e-3)


def test_the_protocol_s_touch_ends_on_the_controller_s_break_of_its_move():
    result, breaks = _trial_breaks("protocol", {"touch_force": 2.0})
    wait = next(t for t, s in result.timeline if s == "WAIT")
    assert breaks and breaks[0][1] == "WAIT" and breaks[0][0] == pytest.approx(wait, abs=1.5e-3)
    assert result.sim_time_s > wait


def test_the_external_wrench_is_taken_as_an_array_of_six(robot):
    ctrl = _controller(robot)
    ctrl.add_submovement(Submovement(0.0, 1.0, [0.0, 0.0, -0.01], id=3,
                                     break_conditions=(BreakCondition("force", 10.0),)), 0.0)
    ro = _force(12.0)
    ro.setflags(write=False)  # as read from a message: copied, not a second compiled specialization
    ctrl.step(Q_HOME, np.zeros(7), 0.0, ro)
    assert [e.id for e in _events(ctrl, BROKEN)] == [3]
    with pytest.raises(ValueError, match="external_wrench: expected 6 values"):
        ctrl.step(Q_HOME, np.zeros(7), 0.001, [1.0, 2.0, 3.0])
