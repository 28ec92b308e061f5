"""Algorithm 1 state machine on synthetic observations: every guard and every timeout."""

import numpy as np
import pytest

from eda_ros.sequencer import (
    ALGORITHM1_SCHEMA,
    SEQUENCES,
    TRANSITIONS,
    Algorithm1,
    Algorithm1Params,
    Cancel,
    Observation,
    SendOscillation,
    SendSubmovement,
    SetImpedance,
    State,
    TaskFrame,
)

R_DOWN = np.diag([-1.0, 1.0, -1.0])  # tool z pointing down (world -z)
HOLE = np.array([0.58, 0.0, 0.15])


def _seq(**overrides):
    return Algorithm1(Algorithm1Params.from_values(overrides), TaskFrame(HOLE, R_DOWN))


def _obs(t, p=None, R=None, f=0.0):
    return Observation(t, HOLE + np.array([0, 0, 0.04]) if p is None else p, R_DOWN if R is None else R,
                       np.array([0.0, 0.0, f, 0.0, 0.0, 0.0]))


def _run_until(seq, state, t0, dt=0.01, **kw):
    t = t0
    cmds = []
    while seq.state is not state and t < t0 + 100:
        cmds = seq.update(_obs(t, **kw))
        t += dt
    assert seq.state is state
    return t, cmds


def test_transition_table_covers_every_state_and_cites_lines():
    states = {s for s, *_ in TRANSITIONS} | {s for _, _, s, _ in TRANSITIONS}
    assert states == set(State)
    assert all(line for *_, line in TRANSITIONS)


def test_the_table_is_what_runs():
    """A handler names an event: the table gives the next state; an event missing from it raises."""
    seq = _seq()
    seq.start(_obs(0.0))
    with pytest.raises(RuntimeError, match="no transition from APPROACH on 'rotation finished and settled'"):
        seq._fire("rotation finished and settled", _obs(0.0))
    ok = [row for row in TRANSITIONS if row[0] is State.APPROACH and row[2] is State.SEARCH]
    seq._fire(ok[0][1], _obs(0.1))
    assert seq.state is State.SEARCH and seq.timeline[-1] == (0.1, "SEARCH")


@pytest.mark.parametrize("name", sorted(SEQUENCES))
def test_every_timeout_parameter_is_a_row_of_the_table(name):
    machine, params = SEQUENCES[name]
    keys = params.from_values({}).values
    timed = {k.removeprefix("timeout_").upper() for k in keys if k.startswith("timeout_")}
    assert timed == {a.value for a, event, *_ in machine.TRANSITIONS if event == "timeout"}


def test_start_commands_approach_impedance_and_inclined_target():
    seq = _seq()
    cmds = seq.start(_obs(0.0))
    assert seq.state is State.APPROACH
    assert isinstance(cmds[0], SetImpedance) and isinstance(cmds[1], SendSubmovement)
    p, R = cmds[1].target
    tilt = np.degrees(np.arccos(np.clip(R[:, 2] @ R_DOWN[:, 2], -1, 1)))
    assert tilt == pytest.approx(np.degrees(0.2), abs=1e-6)
    with pytest.raises(RuntimeError):
        seq.start(_obs(0.0))


def test_full_success_path_through_every_guard():
    seq = _seq(retract_distance=0.01)
    seq.start(_obs(0.0))
    t, cmds = _run_until(seq, State.SEARCH, 0.0)  # approach done + settle
    assert isinstance(cmds[0], SendSubmovement)
    t, cmds = _run_until(seq, State.ALIGN, t, f=20.0)  # |F| >= 15 N
    assert any(isinstance(c, Cancel) for c in cmds)
    imp = next(c for c in cmds if isinstance(c, SetImpedance)).impedance
    assert np.allclose(imp.stiffness, [400, 400, 400, 100, 100, 5])  # core order rx ry rz = C B A
    t, cmds = _run_until(seq, State.INSERT, t)
    assert any(isinstance(c, SendOscillation) for c in cmds)
    deep = HOLE + np.array([0, 0, -0.033])
    t, cmds = _run_until(seq, State.RETRACT, t, p=deep, f=20.0)
    assert seq.success and seq.final_depth == pytest.approx(0.033)
    assert any(isinstance(c, Cancel) for c in cmds) and any(isinstance(c, SendSubmovement) for c in cmds)
    _run_until(seq, State.SUCCEEDED, t, p=deep)
    assert seq.done and [s for _, s in seq.timeline][-1] == "SUCCEEDED"


def test_shallow_insertion_is_a_failure_with_partial_success():
    seq = _seq()
    seq.start(_obs(0.0))
    t, _ = _run_until(seq, State.SEARCH, 0.0)
    t, _ = _run_until(seq, State.ALIGN, t, f=20.0)
    t, _ = _run_until(seq, State.INSERT, t)
    t, _ = _run_until(seq, State.FAILED, t, p=HOLE + np.array([0, 0, -0.012]), f=20.0)
    assert not seq.success and seq.partial_success
    assert "12.0 mm" in seq.reason


def test_search_without_contact_fails_after_the_search_distance():
    seq = _seq(search_distance=0.012, search_step=0.006)
    seq.start(_obs(0.0))
    t, _ = _run_until(seq, State.SEARCH, 0.0)
    _run_until(seq, State.FAILED, t)
    assert "no contact within the search distance" in seq.reason


def test_contact_during_approach_fails():
    seq = _seq()
    seq.start(_obs(0.0))
    seq.update(_obs(0.1, f=30.0))
    assert seq.state is State.FAILED and "APPROACH" in seq.reason


@pytest.mark.parametrize("state", ["APPROACH", "SEARCH", "ALIGN", "INSERT"])
def test_every_state_has_a_timeout(state):
    seq = _seq(**{f"timeout_{state.lower()}": 0.5, "approach_duration": 5.0, "align_duration": 5.0,
                  "insert_distance": 0.1, "search_distance": 0.2, "search_speed": 0.001})
    seq.start(_obs(0.0))
    t = 0.0
    if state != "APPROACH":
        seq.p = seq.p.replaced({"timeout_approach": 100.0})
        t, _ = _run_until(seq, State.SEARCH, t)
    if state in ("ALIGN", "INSERT"):
        t, _ = _run_until(seq, State.ALIGN, t, f=20.0)
    if state == "INSERT":
        seq.p = seq.p.replaced({"timeout_align": 100.0})
        t, _ = _run_until(seq, State.INSERT, t)
    _run_until(seq, State.FAILED, t)
    assert f"timeout in {state}" in seq.reason
    # before ALIGN the trial's Z never acted: a fault, no outcome; from ALIGN on an outcome of Z
    if state in ("APPROACH", "SEARCH"):
        assert f"timeout in {state}" in seq.fault and "before ALIGN" in seq.fault
    else:
        assert seq.fault == ""


def test_parameters_are_validated_with_the_key_named():
    with pytest.raises(ValueError, match="incline_angle"):
        Algorithm1Params.from_values({"incline_angle": 2.0})
    with pytest.raises(ValueError, match="partial_depth"):
        Algorithm1Params.from_values({"partial_depth": 0.05, "success_depth": 0.03})
    with pytest.raises(ValueError, match="nonsense"):
        ALGORITHM1_SCHEMA.parse_overrides(["nonsense=1"])
    with pytest.raises(ValueError, match=r"align_stiffness\[3\]"):
        ALGORITHM1_SCHEMA.parse_overrides(["align_stiffness=[1, 2, 3, -4, 5, 6]"])


def test_shipped_config_file_holds_every_parameter_at_its_documented_default():
    assert Algorithm1Params.configured_defaults() == ALGORITHM1_SCHEMA.defaults()


def test_abort_ends_the_trial_and_cancels_running_primitives():
    seq = _seq()
    cmds = seq.start(_obs(0.0))
    sub_id = next(c for c in cmds if isinstance(c, SendSubmovement)).id
    stop = seq.abort("cancelled by the client", 0.2)
    assert seq.state is State.FAILED and seq.reason == "cancelled by the client"
    assert stop == [Cancel((sub_id,))]
    assert seq.update(_obs(0.3)) == []


def _obs_ids(t, ids):
    o = _obs(t)
    return Observation(o.t, o.p, o.R, o.wrench, frozenset(ids))


def test_reported_ids_hold_a_state_until_the_controller_ran_the_motion():
    """A controller that starts APPROACH late (lagging network): the sequencer waits for its report."""
    seq = _seq(settle_time=0.2)
    approach = seq.start(_obs(0.0))[1]
    duration = seq.p["approach_duration"]
    t = 0.0
    while t < duration + 1.0:  # long after its command time + duration: not yet reported running
        assert seq.update(_obs_ids(t, [])) == []
        t += 0.01
    assert seq.state is State.APPROACH
    start = t
    while t < start + duration:  # running
        seq.update(_obs_ids(t, [approach.id]))
        t += 0.01
    end = t
    while seq.state is State.APPROACH:  # ended: settle, then SEARCH
        seq.update(_obs_ids(t, []))
        t += 0.01
    assert seq.state is State.SEARCH
    assert seq.timeline[-1][0] - end == pytest.approx(0.2, abs=0.011)  # within one 10 ms observation


def test_a_motion_never_reported_running_ends_in_the_state_timeout():
    seq = _seq(timeout_approach=3.0)
    seq.start(_obs(0.0))
    t = 0.0
    while not seq.done:
        seq.update(_obs_ids(t, []))
        t += 0.01
    assert seq.state is State.FAILED and "timeout in APPROACH" in seq.reason
    assert "the trial did not run as specified" in seq.fault


def test_depth_is_measured_along_the_hole_axis_from_the_surface():
    """A tilted hole: depth is the distance below the entry along the axis; sideways motion adds none."""
    c, s = np.cos(0.3), np.sin(0.3)
    R_tilted = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ R_DOWN
    seq = Algorithm1(Algorithm1Params.from_values({}), TaskFrame(HOLE, R_tilted))
    axis, side = R_tilted[:, 2], R_tilted[:, 0]
    assert seq.depth_of(HOLE) == pytest.approx(0.0, abs=1e-15)
    assert seq.depth_of(HOLE + 0.012 * axis + 0.003 * side) == pytest.approx(0.012, abs=1e-12)
    assert seq.depth_of(HOLE - 0.02 * axis) == pytest.approx(-0.02, abs=1e-12)


def test_search_never_goes_beyond_the_search_distance():
    """45 mm in 6 mm steps: seven full steps and one of 3 mm, 45 mm in all (not 48)."""
    seq = _seq()
    cmds = seq.start(_obs(0.0))
    t, cmds = _run_until(seq, State.SEARCH, 0.0)
    lateral = []
    while seq.state is State.SEARCH and t < 100.0:
        lateral += [np.linalg.norm(c.displacement[:2]) for c in cmds if isinstance(c, SendSubmovement)]
        cmds = seq.update(_obs(t))
        t += 0.01
    assert seq.state is State.FAILED
    assert sum(lateral) == pytest.approx(0.045) and lateral[-1] == pytest.approx(0.003)
    assert (State.APPROACH, "|F| >= force_threshold (contact before the search)", State.FAILED, "1") \
        in TRANSITIONS


def test_cross_field_limits_are_checked_before_anything_runs():
    with pytest.raises(ValueError, match=r"approach_stiffness\[5\]: rotational stiffness at most 2000"):
        Algorithm1Params.from_values({"approach_stiffness": [800, 800, 800, 150, 150, 5000]})
    with pytest.raises(ValueError, match=r"oscillation_amplitude: .*align_stiffness\[3\]"):
        Algorithm1Params.from_values({"align_stiffness": [400, 400, 400, 0, 100, 100]})
    Algorithm1Params.from_values({"align_stiffness": [400, 400, 400, 0, 100, 100],
                                  "oscillation_amplitude": 0.0})
    params = Algorithm1Params.from_values({"retract_distance": 0.01, "retract_speed": 0.3})
    with pytest.raises(ValueError, match="retract_speed: the submovement peaks at 0.562 m/s"):
        params.check_speeds(0.5)
    params.check_speeds(0.0)  # no limit
    Algorithm1Params.from_values({}).check_speeds(0.5)  # the defaults pass


def test_integer_parameters_refuse_inf_and_nan_naming_the_key():
    from eda_ros.params import Param

    p = Param("seed", "int", 0, "seed", "", 0, 100)
    for bad in (float("inf"), float("nan")):
        with pytest.raises(ValueError, match="seed: expected an integer"):
            p.validate(bad)
    assert p.validate(7.0) == 7


def _obs_broken(t, broken, f=0.0):
    o = _obs(t, f=f)
    o.broken_submovements = frozenset(broken)
    return o


def test_search_steps_carry_the_force_condition_and_end_on_the_controller_s_break():
    seq = _seq()
    seq.start(_obs(0.0))
    t, cmds = _run_until(seq, State.SEARCH, 0.0)
    (step,) = [c for c in cmds if isinstance(c, SendSubmovement)]
    (cond,) = step.break_conditions
    assert (cond.type, cond.threshold, cond.axis) == ("force", 15.0, None)
    # the controller reports breaks: a force observed here does not end the search, the reported break does
    assert seq.update(_obs_broken(t, (), f=20.0)) == [] and seq.state is State.SEARCH
    cmds = seq.update(_obs_broken(t + 0.01, (step.id,), f=20.0))
    assert seq.state is State.ALIGN and Cancel((step.id,)) in cmds


def test_an_id_reported_broken_before_its_motion_was_sent_does_not_end_it():
    """Ids start at 1 in every trial: a controller that ran an earlier trial still lists its broken ids."""
    seq = _seq()
    seq.start(_obs(0.0))
    t, cmds = _run_until(seq, State.SEARCH, 0.0)
    (step,) = [c for c in cmds if isinstance(c, SendSubmovement)]
    # the step's id was already listed before it was sent (at the last observation of APPROACH)
    fresh = _seq()
    fresh.start(_obs(0.0))
    t = 0.0
    while fresh.state is not State.SEARCH:
        fresh.update(_obs_broken(t, (step.id,)))
        t += 0.01
    assert fresh.update(_obs_broken(t, (step.id,), f=5.0)) == [] and fresh.state is State.SEARCH
    fresh.update(_obs_broken(t + 0.01, (step.id,), f=15.0))  # then the force observed here counts
    assert fresh.state is State.ALIGN
