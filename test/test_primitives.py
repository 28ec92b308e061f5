"""Analytic checks of the EDA primitives: bases, submovements, oscillations, superposition."""

import math
from collections.abc import Callable

import numpy as np
import pytest

from eda_ros.core import so3
from eda_ros.core.kernels.so3 import left_jacobian, left_jacobian_rate
from eda_ros.primitives import (
    BASES,
    Oscillation,
    Submovement,
    VirtualTrajectory,
    force_amplitude_to_displacement,
    get_basis,
)


@pytest.mark.parametrize("name", sorted(BASES))
def test_sigma_hat_peak_one_and_finite_support(name):
    basis = get_basis(name)
    tau = np.linspace(-0.5, 1.5, 20001)
    sig = np.array([basis.sigma_hat(t) for t in tau])
    assert sig.max() == pytest.approx(1.0, abs=1e-6)
    assert basis.sigma_hat(0.5) == pytest.approx(1.0, abs=1e-12)
    assert np.all(sig[(tau <= 0.0) | (tau >= 1.0)] == 0.0)
    inside = sig[(tau > 0) & (tau < 1)]
    assert np.all(inside >= 0.0)
    assert np.all(sig[(tau > 0.05) & (tau < 0.95)] > 0.0)  # the bump underflows to 0 only at its very edges
    # unimodal: increasing then decreasing
    peak = int(np.argmax(inside))
    assert np.all(np.diff(inside[: peak + 1]) >= -1e-15)
    assert np.all(np.diff(inside[peak:]) <= 1e-15)


@pytest.mark.parametrize("name", sorted(BASES))
def test_basis_derivatives_consistent(name):
    prof = get_basis(name).profile
    for tau in (0.1, 0.33, 0.5, 0.77, 0.95):
        h = 1e-6
        assert (prof(tau + h)[0] - prof(tau - h)[0]) / (2 * h) == pytest.approx(
            prof(tau)[1], rel=1e-6, abs=1e-9
        )
        assert (prof(tau + h)[1] - prof(tau - h)[1]) / (2 * h) == pytest.approx(
            prof(tau)[2], rel=1e-5, abs=1e-7
        )


@pytest.mark.parametrize("name", sorted(BASES))
def test_submovement_endpoints_exact(name):
    d = np.array([0.01, -0.02, 0.03])
    w = np.array([0.0, 0.2, -0.1])
    sm = Submovement(1.0, 0.8, d, w, basis=name)
    pose0, twist0, _ = sm.evaluate(1.0)
    pose1, twist1, acc1 = sm.evaluate(1.8)
    assert np.all(pose0 == 0.0) and np.all(twist0 == 0.0)
    assert np.array_equal(pose1, np.concatenate([d, w]))
    assert np.all(twist1 == 0.0) and np.all(acc1 == 0.0)
    assert np.array_equal(sm.evaluate(5.0)[0], np.concatenate([d, w]))
    # peak speed v = |D| * peak / T at mid-time
    assert np.linalg.norm(sm.evaluate(1.4)[1][:3]) == pytest.approx(sm.peak_speed(), rel=1e-9)


def test_translation_superposition_is_linear():
    a = Submovement(0.0, 1.0, [0.1, 0.0, 0.0])
    b = Submovement(0.3, 0.5, [0.0, -0.05, 0.02], basis="bump")
    traj = VirtualTrajectory(np.zeros(3), np.eye(3))
    traj.add_submovement(a, 0.0)
    traj.add_submovement(b, 0.0)
    for t in np.linspace(0.0, 1.5, 31):
        pt = traj.evaluate(t)
        expected = a.evaluate(t)[0][:3] + b.evaluate(t)[0][:3]
        assert np.allclose(pt.p, expected, atol=1e-15)
        assert np.allclose(pt.twist[:3], a.evaluate(t)[1][:3] + b.evaluate(t)[1][:3], atol=1e-14)


def test_rotations_about_one_axis_add_and_others_compose_on_so3():
    R_base = so3.exp3(np.array([0.1, 0.2, -0.3]))
    traj = VirtualTrajectory(np.zeros(3), R_base)
    traj.add_submovement(Submovement(0.0, 1.0, rotation=[0.0, 0.0, 0.3]), 0.0)
    traj.add_submovement(Submovement(0.5, 1.0, rotation=[0.0, 0.0, -0.1]), 0.0)
    end = traj.evaluate(2.0)
    assert np.allclose(end.R, so3.exp3(np.array([0.0, 0.0, 0.2])) @ R_base, atol=1e-12)
    traj2 = VirtualTrajectory(np.zeros(3), np.eye(3))
    traj2.add_submovement(Submovement(0.0, 1.0, rotation=[0.3, 0.0, 0.0]), 0.0)
    traj2.add_submovement(Submovement(0.2, 1.0, rotation=[0.0, 0.4, 0.0]), 0.0)
    R = traj2.evaluate(3.0).R
    assert np.allclose(
        R, so3.exp3(np.array([0.0, 0.4, 0.0])) @ so3.exp3(np.array([0.3, 0.0, 0.0])), atol=1e-12
    )
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)


def _check_against_finite_differences(
    make: Callable[[], VirtualTrajectory], times: tuple[float, ...], h: float, atol: float,
    atol_accel: float | None = None,
) -> None:
    """x0's twist (and acceleration, with ``atol_accel``) at each of ``times`` [s] against central differences
    of fresh trajectories from ``make`` at t +- h."""
    for t in times:
        plus, mid, minus = (make().evaluate(t + s) for s in (h, 0.0, -h))
        assert np.allclose(mid.twist[:3], (plus.p - minus.p) / (2 * h), atol=atol)
        assert np.allclose(mid.twist[3:], so3.log3(plus.R @ minus.R.T) / (2 * h), atol=atol)
        if atol_accel is not None:
            assert np.allclose(mid.accel, (plus.twist - minus.twist) / (2 * h), atol=atol_accel)


def test_twist_and_accel_match_finite_differences_with_overlapping_rotations():
    def make():
        traj = VirtualTrajectory(np.array([0.5, 0.0, 0.4]), so3.exp3(np.array([math.pi, 0.0, 0.0])))
        traj.add_submovement(Submovement(0.0, 1.0, [0.02, 0.0, -0.03], [0.2, 0.0, 0.1]), 0.0)
        traj.add_submovement(Submovement(0.3, 0.9, [0.0, 0.01, 0.0], [0.0, -0.3, 0.0], basis="bump"), 0.0)
        return traj

    _check_against_finite_differences(make, (0.2, 0.5, 0.8, 1.1), 1e-5, 1e-7, 1e-5)


def test_tool_frame_submovement_uses_x0_axes():
    R = so3.exp3(np.array([math.pi, 0.0, 0.0]))  # tool z points down
    traj = VirtualTrajectory(np.zeros(3), R)
    traj.add_submovement(Submovement(0.0, 1.0, [0.0, 0.0, 0.01], frame="tool"), 0.0)
    assert np.allclose(traj.evaluate(1.0).p, [0.0, 0.0, -0.01], atol=1e-15)


def test_target_submovement_reaches_the_pose():
    R_to = so3.exp3(np.array([0.0, 0.5, 0.2]))
    sm = Submovement.to_target(0.0, 1.0, [0.1, 0, 0], np.eye(3), [0.2, 0.1, 0.0], R_to)
    traj = VirtualTrajectory(np.array([0.1, 0, 0]), np.eye(3))
    traj.add_submovement(sm, 0.0)
    end = traj.evaluate(1.0)
    assert np.allclose(end.p, [0.2, 0.1, 0.0]) and np.allclose(end.R, R_to, atol=1e-12)


def test_finished_submovements_fold_into_the_base_without_a_jump():
    traj = VirtualTrajectory(np.zeros(3), np.eye(3))
    traj.add_submovement(Submovement(0.0, 0.5, [0.1, 0, 0], [0, 0, 0.2]), 0.0)
    before = traj.evaluate(0.5)
    traj.evaluate(0.6)
    assert traj.submovements == []
    after = traj.evaluate(0.7)
    assert np.allclose(before.p, after.p) and np.allclose(before.R, after.R)


def test_cancel_freezes_a_submovement():
    traj = VirtualTrajectory(np.zeros(3), np.eye(3))
    traj.add_submovement(Submovement(0.0, 1.0, [0.1, 0, 0], id=7), 0.0)
    p_mid = traj.evaluate(0.5).p.copy()
    assert traj.cancel({7}, 0.5) == [7]
    assert np.allclose(traj.evaluate(2.0).p, p_mid)
    assert traj.active_ids(2.0) == ([], [])


def test_rows_kept_between_steps_follow_every_change_of_the_primitives():
    """x0 evaluated at every step (rows kept and updated in place) equals a trajectory built afresh for
    each sample from the same primitives: through adds, folds, a cancel, and an oscillation before its
    start (its envelope is zero, so its row is left out); at every step the stepped one has folded and
    dropped exactly the primitives the fresh one has."""
    ops = [
        (0.0, lambda tr: tr.add_submovement(Submovement(0.0, 0.5, [0.02, 0, 0], [0, 0, 0.1], id=1), 0.0)),
        (0.2, lambda tr: tr.add_oscillation(
            Oscillation(0.4, np.array([0.0, 0.003, 0, 0, 0, 0.02]), 4.0, rise_time=0.1, frame="tool", id=2))),
        (0.3, lambda tr: tr.add_submovement(Submovement(0.3, 0.7, [0, 0.01, -0.01], [0.05, 0, 0], id=3),
                                            0.3)),
        (0.5, lambda tr: tr.add_oscillation(Oscillation(0.5, np.array([0.002, 0, 0, 0, 0, 0]), 3.0, id=5))),
        (0.7, lambda tr: tr.cancel({2}, 0.7)),
        (1.2, lambda tr: tr.add_submovement(Submovement(1.2, 0.4, [0, 0, 0.01], [0, 0.1, 0], id=4), 1.2)),
    ]
    stepped = VirtualTrajectory(np.zeros(3), np.eye(3))
    done = 0
    for k in range(1800):
        t = k * 1e-3
        while done < len(ops) and ops[done][0] <= t:
            ops[done][1](stepped)
            done += 1
        x0 = stepped.evaluate(t)
        fresh = VirtualTrajectory(np.zeros(3), np.eye(3))
        for _, op in ops[:done]:
            op(fresh)
        ref = fresh.evaluate(t)
        kept = [[m.id for m in tr.submovements] + [o.id for o in tr.oscillations] for tr in (stepped, fresh)]
        assert kept[0] == kept[1], f"t = {t}"
        if k % 97 == 0:
            for a, b in ((x0.p, ref.p), (x0.R, ref.R), (x0.twist, ref.twist), (x0.accel, ref.accel)):
                np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12, err_msg=f"t = {t}")


@pytest.mark.parametrize("basis", ["min_jerk", "bump"])
def test_a_submovement_cancelled_before_its_start_is_done_at_once(basis: str) -> None:
    traj = VirtualTrajectory(np.zeros(3), np.eye(3))
    traj.add_submovement(Submovement(2.0, 1.0, [0.1, 0, 0], [0, 0, 0.2], basis=basis, id=3), 0.0)
    assert traj.active_ids(0.4) == ([3], [])
    assert traj.cancel({3}, 0.5) == [3]
    assert traj.active_ids(0.5) == ([], [])  # not listed until its start time (2 s) any more
    for t in (0.6, 2.5, 4.0):
        x0 = traj.evaluate(t)
        assert np.array_equal(x0.p, np.zeros(3)) and np.array_equal(x0.R, np.eye(3))
        assert not x0.twist.any()


def test_oscillation_is_periodic_during_hold():
    osc = Oscillation(0.0, [0.001, 0, 0, 0, 0, 0.1], 4.5, rise_time=0.2, hold_time=5.0, fall_time=0.2)
    period = 1.0 / 4.5
    for t in np.linspace(0.3, 2.0, 17):
        assert np.allclose(osc.evaluate(t)[0], osc.evaluate(t + period)[0], atol=1e-12)
        assert np.allclose(osc.evaluate(t)[1], osc.evaluate(t + period)[1], atol=1e-10)
    assert np.all(osc.evaluate(0.0)[0] == 0.0)
    assert np.all(osc.evaluate(5.4 + 1e-9)[0] == 0.0)
    assert osc.finished(5.41)


def test_oscillation_envelope_is_smooth_and_derivatives_consistent():
    for pattern in ("sine", "lissajous", "spiral"):
        osc = Oscillation(
            0.1,
            [0.002, 0.001, 0, 0, 0, 0.05],
            2.0,
            pattern=pattern,
            axes=(0, 1),
            ratio=2.0,
            growth=0.5,
            rise_time=0.3,
            fall_time=0.3,
            duration=2.0,
        )
        h = 1e-6
        for t in (0.2, 0.35, 1.0, 1.9, 2.05):
            o_p, o_m = osc.evaluate(t + h)[0], osc.evaluate(t - h)[0]
            assert np.allclose(osc.evaluate(t)[1], (o_p - o_m) / (2 * h), atol=1e-7), pattern
            d_p, d_m = osc.evaluate(t + h)[1], osc.evaluate(t - h)[1]
            assert np.allclose(osc.evaluate(t)[2], (d_p - d_m) / (2 * h), atol=1e-4), pattern


def test_spiral_radius_grows():
    osc = Oscillation(
        0.0, [0.001, 0.001, 0, 0, 0, 0], 1.0, pattern="spiral", axes=(0, 1), growth=1.0, hold_time=10.0
    )
    r = [np.hypot(*osc.evaluate(t)[0][:2]) for t in (0.5, 1.5, 2.5)]
    assert r[0] < r[1] < r[2]
    assert r[2] == pytest.approx(0.001 * 3.5, rel=1e-9)


def test_oscillation_cancel_falls_smoothly():
    osc = Oscillation(0.0, [0, 0, 0.001, 0, 0, 0], 3.0, rise_time=0.1, fall_time=0.2, id=3)
    assert osc.end_time == math.inf
    osc.cancel(1.0)
    assert osc.end_time == pytest.approx(1.2)
    assert abs(osc.evaluate(1.0)[0][2] - osc.evaluate(1.0 - 1e-9)[0][2]) < 1e-9
    assert np.all(osc.evaluate(1.2)[0] == 0.0)


def test_tool_frame_oscillation_in_trajectory_matches_finite_difference():
    def make():
        traj = VirtualTrajectory(np.array([0.5, 0.0, 0.3]), so3.exp3(np.array([math.pi, 0.0, 0.0])))
        traj.add_submovement(Submovement(0.0, 2.0, [0.0, 0.0, -0.02], [0.0, 0.0, 0.3]), 0.0)
        traj.add_oscillation(
            Oscillation(0.1, [0.001, 0, 0, 0, 0, 0.1], 4.5, rise_time=0.2, hold_time=3.0, frame="tool")
        )
        return traj

    _check_against_finite_differences(make, (0.15, 0.6, 1.3), 1e-6, 1e-6)


@pytest.mark.parametrize("frames", [("world",), ("tool",), ("tool", "tool"), ("world", "tool")])
def test_oscillations_about_several_axes_twist_and_accel_match_finite_differences(frames):
    """Angular acceleration exact for oscillations about several axes at once (the d/dt J_l(o) term),
    tool-frame ones in the submovements' axes whatever other oscillations are overlaid."""

    def make():
        traj = VirtualTrajectory(np.array([0.5, 0.0, 0.3]), so3.exp3(np.array([math.pi, 0.0, 0.0])))
        traj.add_submovement(Submovement(0.0, 2.0, [0.0, 0.01, -0.02], [0.1, 0.0, 0.3]), 0.0)
        for i, frame in enumerate(frames):
            amp = [0.001, 0, 0.0005, 0.08, 0.05, 0.12] if i == 0 else [0, 0.0007, 0, 0.0, 0.1, 0.06]
            phase = [0.0, 0.5, 1.0, 0.0, 1.2, 2.1] if i == 0 else [0.3, 0.0, 0.0, 0.0, 0.0, 1.7]
            traj.add_oscillation(
                Oscillation(0.1, amp, 4.5 + 1.3 * i, phase=phase, rise_time=0.2, hold_time=3.0, frame=frame)
            )
        return traj

    _check_against_finite_differences(make, (0.15, 0.6, 1.3, 1.9), 1e-5, 1e-6, 1e-4)


@pytest.mark.parametrize("scale", [1.0, 0.1, 0.02, 0.0])  # 0.02: the series branch
def test_left_jacobian_rate_is_the_derivative_of_the_left_jacobian(scale: float) -> None:
    w, w_dot, h = scale * np.array([0.9, -0.4, 1.3]), np.array([0.7, 0.2, -0.5]), 1e-5
    jl = left_jacobian
    numeric = (jl(w + h * w_dot) - jl(w - h * w_dot)) / (2 * h) @ w_dot
    assert np.allclose(left_jacobian_rate(w, w_dot), numeric, atol=1e-8)


def test_two_tool_frame_oscillations_use_the_submovement_axes():
    """A tool-frame oscillation's axes are x0's without the oscillations: a second one is not turned by
    the first (the offsets compose in the order they were added)."""
    R0 = so3.exp3(np.array([math.pi, 0.0, 0.0]))
    first = Oscillation(0.0, [0, 0, 0, 0, 0, 0.3], 1.0, phase=[0, 0, 0, 0, 0, math.pi / 2], frame="tool")
    second = Oscillation(0.0, [0.002, 0, 0, 0, 0, 0], 1.0, phase=[math.pi / 2, 0, 0, 0, 0, 0], frame="tool")
    traj = VirtualTrajectory(np.zeros(3), R0)
    traj.add_oscillation(first)
    traj.add_oscillation(second)
    x0 = traj.evaluate(2.0)  # both at their peak: 0.3 rad about tool z, 2 mm along tool x
    assert np.allclose(x0.p, R0 @ [0.002, 0.0, 0.0], atol=1e-12)
    assert np.allclose(x0.R, so3.exp3(R0 @ np.array([0.0, 0.0, 0.3])) @ R0, atol=1e-12)


def test_force_amplitude_converts_through_stiffness():
    amp = force_amplitude_to_displacement(
        np.array([0, 0, 0, 0, 0, 0.6]), np.array([400, 400, 400, 100, 100, 5.0])
    )
    assert amp[5] == pytest.approx(0.12)
    with pytest.raises(ValueError, match=r"amplitude\[5\]"):
        force_amplitude_to_displacement(np.array([0, 0, 0, 0, 0, 0.6]), np.zeros(6))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(start_time=0.0, duration=0.0), "duration"),
        (dict(start_time=0.0, duration=-1.0), "duration"),
        (dict(start_time=math.nan, duration=1.0), "start_time"),
        (dict(start_time=0.0, duration=1.0, displacement=[0, 0]), "displacement"),
        (dict(start_time=0.0, duration=1.0, displacement=[0, math.inf, 0]), "displacement"),
        (dict(start_time=0.0, duration=1.0, basis="cubic"), "basis"),
        (dict(start_time=0.0, duration=1.0, frame="flange"), "frame"),
        (dict(start_time=0.0, duration=1.0, rotation=[4.0, 0, 0]), "rotation"),
    ],
)
def test_submovement_rejects_bad_input(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Submovement(**kwargs)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(frequency=0.0), "frequency"),
        (dict(frequency=500.0), "frequency"),
        (dict(amplitude=[0, 0, 0, 0, 0, 3.0]), r"amplitude\[5\]"),
        (dict(amplitude=[0, 0, math.nan, 0, 0, 0]), "amplitude"),
        (dict(pattern="square"), "pattern"),
        (dict(axes=(2, 2)), "axes"),
        (dict(rise_time=-1.0), "rise_time"),
        (dict(duration=0.1, rise_time=0.1, fall_time=0.1), "duration"),
    ],
)
def test_oscillation_rejects_bad_input(kwargs, field):
    base = dict(start_time=0.0, amplitude=[0.001, 0, 0, 0, 0, 0], frequency=1.0)
    base.update(kwargs)
    with pytest.raises(ValueError, match=field):
        Oscillation(**base)


def test_kuka_abc_are_z_y_x_rotations_and_round_trip():
    a, b, c = 0.3, -0.4, 1.1
    R = so3.kuka_abc_to_matrix(a, b, c)
    assert np.allclose(
        R, so3.exp3(np.array([0, 0, a])) @ so3.exp3(np.array([0, b, 0])) @ so3.exp3(np.array([c, 0, 0]))
    )
    assert np.allclose(so3.matrix_to_kuka_abc(R), [a, b, c])
    q = so3.matrix_to_quat(R)
    assert np.allclose(so3.quat_to_matrix(q), R)


def test_oscillation_without_fall_time_still_falls_when_cancelled():
    """fall_time 0 (as Algorithm 1 sends it): the cancel falls over max(rise_time, one period), x0 and the
    envelope continuous (it used to drop to zero in one step)."""
    osc = Oscillation(0.0, np.array([0, 0, 0, 0, 0, 0.03]), 4.5, rise_time=0.2)
    osc.cancel(1.0)
    e_before, _, _ = osc.envelope(1.0 - 1e-7)
    e_after, _, _ = osc.envelope(1.0 + 1e-7)
    assert e_before == pytest.approx(1.0) and e_after == pytest.approx(1.0, abs=1e-6)
    fall = max(0.2, 1.0 / 4.5)  # the rise time or one period
    assert not osc.finished(1.0 + fall - 1e-3) and osc.finished(1.0 + fall + 1e-9)
    fast = Oscillation(0.0, np.array([0, 0, 0, 0, 0, 0.03]), 2.0)
    fast.cancel(1.0)
    assert fast.end_time == pytest.approx(1.5)  # one period of 2 Hz
    o_before, _, _ = fast.evaluate(1.0 - 1e-7)
    o_after, _, _ = fast.evaluate(1.0 + 1e-7)
    assert np.allclose(o_before, o_after, atol=1e-6)


@pytest.mark.parametrize("bad", [True, "0.5", np.bool_(False)])
def test_booleans_and_strings_are_not_numbers(bad):
    with pytest.raises(ValueError, match="submovement.duration|expected a number"):
        Submovement(0.0, bad, np.array([0.0, 0.0, 0.01]))
    with pytest.raises(ValueError, match="expected numbers"):
        Submovement(0.0, 1.0, np.array([bad, 0.0, 0.01], dtype=object))
