"""The campaign protocol: its table drives it, its speeds come from the joint speed limits, and real
trials in PyBullet insert with stiff Z and fail with soft Z once the drives have friction."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from eda_ros.core import so3
from eda_ros.core.robot_model import RobotModel
from eda_ros.sequencer import PROTOCOL_TRANSITIONS as TRANSITIONS
from eda_ros.sequencer import (
    SEQUENCES,
    CampaignProtocol,
    HoldPose,
    Observation,
    ProtocolParams,
    SendOscillation,
    SendSubmovement,
    SetImpedance,
    TaskFrame,
)
from eda_ros.sequencer import ProtocolState as State
from eda_ros.trial import TrialSpec, run_trial
from sim_bridge import SimConfig, SimWorld

R_DOWN = np.diag([-1.0, 1.0, -1.0])
HOLE = np.array([0.58, 0.0, 0.15])
JOINT_SPEED_LIMIT = np.radians([85, 85, 100, 75, 130, 135, 135])  # iiwa 14 datasheet [rad/s]


def _obs(t: float, depth: float = -0.03, f: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Observation:
    return Observation(t, HOLE + np.array([0.0, 0.0, -depth]), R_DOWN, np.array([*f, 0.0, 0.0, 0.0]))


def _advance(seq: CampaignProtocol, state: State, t: float, **kw: object) -> tuple[float, list[object]]:
    cmds: list[object] = []
    while seq.state is not state:
        assert t < 100.0, f"stuck in {seq.state}"
        cmds = seq.update(_obs(t, **kw))  # type: ignore[arg-type]
        t += 0.001
    return t, cmds


def test_the_table_runs_the_protocol_step_by_step() -> None:
    params = ProtocolParams.from_values({"align_damping": [0.3] * 6})
    seq = CampaignProtocol(params, TaskFrame(HOLE, R_DOWN))
    cmds = seq.start(_obs(0.0))
    assert seq.state is State.START
    assert isinstance(cmds[0], SetImpedance) and isinstance(cmds[1], SendSubmovement)
    tilt = np.arccos(np.clip(cmds[1].target[1][:, 2] @ R_DOWN[:, 2], -1.0, 1.0))
    assert tilt == pytest.approx(0.2)
    t, cmds = _advance(seq, State.DESCEND, 0.0)
    assert np.allclose(cmds[0].displacement, [0, 0, -0.02])
    t, cmds = _advance(seq, State.TOUCH, t)
    assert np.allclose(cmds[0].displacement, [-0.015, -0.020, -0.002])
    t, _ = _advance(seq, State.WAIT, t, f=(0.0, 0.0, 12.0))  # the force condition ends the move
    assert seq.touched
    t0 = t
    t, cmds = _advance(seq, State.ALIGN, t)
    assert t - t0 == pytest.approx(0.2, abs=0.002)
    assert isinstance(cmds[0], HoldPose) and isinstance(cmds[1], SetImpedance)
    assert np.allclose(cmds[2].target[0], HOLE + [0, 0, -0.041])  # final pose, 6 mm deeper
    t, cmds = _advance(seq, State.INSERT, t)
    osc = [c for c in cmds if isinstance(c, SendOscillation)]
    assert osc and osc[0].amplitude[5] == pytest.approx(0.6) and osc[0].frequency == 4.5
    # Z with Sunrise's default rotational damping in the sine mode (the trial's ratios here: 0.3)
    z = [c for c in cmds if isinstance(c, SetImpedance)]
    assert np.allclose(z[0].impedance.damping_ratio, [0.3, 0.3, 0.3, 0.7, 0.7, 0.7])
    t, _ = _advance(seq, State.HOLD, t, depth=0.032, f=(0.0, 0.0, 56.0))  # 55 N along the tool's Z
    t, _ = _advance(seq, State.LIFT, t, depth=0.032)
    assert seq.success and seq.final_depth == pytest.approx(0.032)
    _advance(seq, State.SUCCEEDED, t, depth=0.032)
    visited = [s for _, s in seq.timeline]
    assert visited == ["START", "DESCEND", "TOUCH", "WAIT", "ALIGN", "INSERT", "HOLD", "LIFT", "SUCCEEDED"]


@pytest.mark.parametrize("start", ["commanded", "measured"])
def test_the_insertion_starts_x0_where_insert_start_says(start: str) -> None:
    """insert_start: commanded continues x0 from the end of step 3's move; measured restarts it at the
    measured TCP position with the taught final orientation, then moves it down."""
    params = ProtocolParams.from_values({"insert_start": start})
    seq = CampaignProtocol(params, TaskFrame(HOLE, R_DOWN))
    seq.start(_obs(0.0))
    t, _ = _advance(seq, State.WAIT, 0.0, f=(0.0, 0.0, 12.0))
    tilted = so3.exp3(np.array([0.05, 0.0, 0.0])) @ R_DOWN
    t, _ = _advance(seq, State.ALIGN, t)
    while seq.state is State.ALIGN:
        cmds = seq.update(Observation(t, HOLE + [0.0, 0.0, -0.004], tilted, np.zeros(6)))
        t += 0.001
    holds = [c for c in cmds if isinstance(c, HoldPose)]
    if start == "commanded":
        assert holds == []
    else:
        assert np.allclose(holds[0].p, HOLE + [0.0, 0.0, -0.004]) and np.allclose(holds[0].R, R_DOWN)
        assert cmds.index(holds[0]) == 0
    moves = [c for c in cmds if isinstance(c, SendSubmovement)]
    assert np.allclose(moves[0].displacement, [0.0, 0.0, -0.09])


def test_every_state_in_the_table_and_no_transition_outside_it() -> None:
    states = {a for a, *_ in TRANSITIONS} | {b for _, _, b, _ in TRANSITIONS}
    assert states == set(State)
    seq = CampaignProtocol(ProtocolParams.from_values({}), TaskFrame(HOLE, R_DOWN))
    seq.start(_obs(0.0))
    with pytest.raises(RuntimeError, match="no transition from START on 'held'"):
        seq._fire("held", _obs(0.0))


@pytest.mark.parametrize("state, fault", [("START", True), ("DESCEND", True), ("INSERT", False)])
def test_a_timeout_before_align_is_a_fault_and_after_it_an_outcome(state: str, fault: bool) -> None:
    """A motion the controller never reports running ends in its state's timeout. Before ALIGN (under
    the protocol's fixed impedance, e.g. a controller that had just restarted) the trial's Z never
    acted: a fault, not a failure to learn from. From ALIGN on the timeout is an outcome of Z."""
    seq = CampaignProtocol(ProtocolParams.from_values({}), TaskFrame(HOLE, R_DOWN))
    seq.start(_obs(0.0))
    t = 0.0
    if state != "START":
        t, _ = _advance(seq, State(state), t)
    t_state = t
    while not seq.done:
        o = _obs(t)
        seq.update(Observation(o.t, o.p, o.R, o.wrench, frozenset()))  # nothing reported running
        t += 0.01
    timeout = seq.p[f"timeout_{state.lower()}"]
    assert seq.state is State.FAILED and f"timeout in {state} after {timeout:g} s" in seq.reason
    assert t - t_state == pytest.approx(timeout, abs=0.02)
    if fault:
        assert seq.fault.startswith(f"timeout in {state}") and "before ALIGN" in seq.fault
    else:
        assert seq.fault == ""


def test_a_shallow_peg_is_judged_a_failure_with_partial_success() -> None:
    seq = CampaignProtocol(ProtocolParams.from_values({"lift_distance": 0.0}), TaskFrame(HOLE, R_DOWN))
    seq.start(_obs(0.0, depth=0.015))
    _advance(seq, State.FAILED, 0.0, depth=0.015)
    assert not seq.success and seq.partial_success
    assert "15.0 mm" in seq.reason


@pytest.mark.parametrize(
    "key, fraction, direction",
    [
        ("descend_speed", 0.03, [0, 0, -1, 0, 0, 0]),
        ("touch_speed", 0.03, [-0.6, -0.8, 0, 0, 0, 0]),
        ("align_speed", 0.10, [0, 0, -1, 0, 0, 0]),
        ("insert_speed", 0.03, [0, 0, -1, 0, 0, 0]),
        ("align_angular_speed", 0.10, [0, 0, 0, 0, 1, 0]),
    ],
)
def test_speeds_are_the_fraction_of_the_joint_speed_limits(
    key: str, fraction: float, direction: list[float]
) -> None:
    robot = RobotModel.from_urdf()
    assert np.allclose(robot.model.velocityLimit, JOINT_SPEED_LIMIT, rtol=1e-5)
    q = np.array(SimConfig.from_yaml().q_home)
    dq = np.linalg.pinv(robot.jacobian(q)) @ np.array(direction, dtype=float)
    speed = fraction / np.max(np.abs(dq) / JOINT_SPEED_LIMIT)
    assert ProtocolParams.from_values({})[key] == pytest.approx(speed, rel=0.02)


@pytest.mark.parametrize(
    "values, message",
    [
        ({"touch_force": 0.0}, "touch_force: must be >= 1"),
        ({"align_stiffness": [1, 2, 3]}, "align_stiffness: expected 6 values"),
        ({"partial_depth": 0.05}, "partial_depth: must be <= success_depth"),
        ({"insert_speed": 0.4}, "insert_speed: the submovement peaks"),
        ({"unknown": 1}, "unknown: unknown parameter of campaign_protocol"),
        ({"insert_start": "actual"}, "insert_start: must be one of"),
    ],
)
def test_bad_parameters_refused_naming_them(values: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrialSpec(sequence="protocol", overrides=values).validate()


def test_unknown_sequence_refused() -> None:
    with pytest.raises(ValueError, match="sequence: must be one of algorithm1, protocol"):
        TrialSpec(sequence="algorithm2").validate()
    assert set(SEQUENCES) == {"algorithm1", "protocol"}


STIFF = [200.0, 200.0, 900.0, 50.0, 150.0, 150.0]  # k_z, k_B, k_C high, k_x, k_y low: the robot's 96 %
SOFT_Z = [200.0, 200.0, 100.0, 50.0, 150.0, 150.0]  # the same with k_z in its low bin: the robot's 0.3 %


def _trial(world: SimWorld, z: list[float]) -> object:
    return run_trial(
        TrialSpec("square", sequence="protocol", overrides={"align_stiffness": z, "lift_distance": 0.0}),
        world=world,
    )


def test_protocol_trial_inserts_the_square_with_ideal_drives() -> None:
    with SimWorld(dataclasses.replace(SimConfig.from_yaml(), joint_coulomb_friction=(0.0,) * 7)) as w:
        r = _trial(w, SOFT_Z)
    assert r.success, r.reason
    assert [s for _, s in r.timeline][:3] == ["START", "DESCEND", "TOUCH"]
    assert r.true_depth_mm > 30.0 and r.sequence == "protocol"


def test_drive_friction_stops_a_soft_peg_that_a_stiff_one_pushes_home() -> None:
    from eda_ros.learn import CampaignConfig

    calibrated = CampaignConfig.from_yaml().simulator  # the campaign's drive friction
    assert calibrated["joint_coulomb_friction"][0] > 0.0
    with SimWorld(SimConfig.from_yaml().replaced(calibrated)) as w:
        soft, stiff = _trial(w, SOFT_Z), _trial(w, STIFF)
    assert not soft.success, soft.reason
    assert stiff.success, stiff.reason
