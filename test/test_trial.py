"""In-process trials with real PyBullet contact: each shape inserts; impossible settings fail for the
right reason; the CLI rejects bad input with exit code 2 before running anything."""

import json
import subprocess
import sys

import pytest

from eda_ros.trial import TrialSpec, run_trial


@pytest.mark.parametrize("shape", ["square", "hexagon", "circle"])
def test_default_parameters_insert_each_shape_at_zero_offset(shape):
    r = run_trial(TrialSpec(shape))
    assert r.success, r.reason
    assert r.true_depth_mm > 30.0  # ground truth agrees with the sequencer's own judgement
    assert abs(r.true_depth_mm - r.final_depth_mm) < 0.5
    assert r.max_penetration_mm <= 0.1
    assert [s for _, s in r.timeline][-1] == "SUCCEEDED"


def test_same_seed_same_result():
    a = run_trial(TrialSpec("square", 0.001, -0.002, seed=3))
    b = run_trial(TrialSpec("square", 0.001, -0.002, seed=3))
    assert a.timeline == b.timeline and a.final_depth_mm == b.final_depth_mm


def test_a_search_too_short_to_reach_the_wall_fails_with_that_reason():
    r = run_trial(TrialSpec("square", overrides={"search_distance": 0.004, "search_step": 0.004}))
    assert not r.success
    assert "no contact within the search distance" in r.reason


def test_a_command_the_controller_refuses_ends_the_trial_as_a_failure():
    """A 50 ms alignment would peak above the controller's speed limit: refused mid-trial, the trial
    fails with the controller's reason and the depth at that moment (no exception)."""
    r = run_trial(TrialSpec("square", overrides={"align_duration": 0.05}))
    assert not r.success and "the controller refused a command in ALIGN" in r.reason
    assert "max_cartesian_velocity" in r.reason and [s for _, s in r.timeline][-1] == "FAILED"


def test_the_sim_time_limit_lets_every_state_timeout_fire():
    spec = TrialSpec("square", overrides={"timeout_insert": 60.0})
    params = spec.validate()
    assert spec.sim_time_limit(params) == pytest.approx(5.0 + 8.0 + 4.0 + 60.0 + 6.0 + 1.0)
    r = run_trial(TrialSpec("square", max_sim_time=2.0))
    assert not r.success and "did not finish within 2 s" in r.reason
    assert [s for _, s in r.timeline][-1] == "FAILED"


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "eda_ros.cli", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (["trial", "--shape", "cube"], "invalid choice"),
        (["trial", "--shape", "square", "--hole-offset-mm", "9", "0"], "hole_dx"),
        (["trial", "--shape", "square", "--set", "nonsense=1"], "nonsense"),
        (["trial", "--shape", "square", "--set", "incline_angle=3"], "incline_angle"),
        (["trial", "--shape", "square", "--set", "incline_angle"], "key=value"),
        (["sweep", "--shape", "square", "--range-mm", "9"], "--range-mm"),
        (["trial", "--shape", "square", "--seed", "-1"], "seed"),
        (["trial", "--shape", "square", "--ros", "--calibrated"], "--calibrated: in-process only"),
        (["sweep", "--shape", "square", "--calibrated", "--sim", "lateral_friction=-1"], "lateral_friction"),
        (["trial", "--shape", "square", "--set", "retract_distance=0.01", "--set", "retract_speed=0.3"],
         "retract_speed"),
    ],
)
def test_cli_rejects_bad_input_with_exit_code_2(args, needle):
    proc = _cli(*args)
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr


def test_cli_trial_json_is_one_object():
    proc = _cli(
        "trial", "--shape", "square", "--json", "--set", "search_distance=0.004", "--set", "search_step=0.004"
    )
    assert proc.returncode == 1
    data = json.loads(proc.stdout)
    for key in (
        "success",
        "reason",
        "sim_time_s",
        "wall_time_s",
        "final_depth_mm",
        "max_force_n",
        "parameters",
        "timeline",
    ):
        assert key in data
    assert data["parameters"]["search_distance"] == 0.004
    # the TrialResult of both runners; only a --ros trial has the nodes' domain and logs
    assert data["runner"] == "in-process lockstep" and data["robot_profile"] == "sim"
    assert "ros_domain_id" not in data and "logs" not in data and data["max_penetration_mm"] >= 0.0


@pytest.mark.slow  # ten eda-ros processes
def test_sweep_and_demo_refuse_to_overwrite_and_check_before_running(tmp_path):
    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep_square.png").write_bytes(b"precious")
    proc = _cli("sweep", "--shape", "square", "--range-mm", "0", "--out", str(out))
    assert proc.returncode == 2 and "sweep_square.png exists" in proc.stderr
    assert (out / "sweep_square.png").read_bytes() == b"precious"
    proc = _cli("sweep", "--shape", "square", "--range-mm", "0", "--out", str(tmp_path / "new"),
                "--set", "retract_distance=0.01", "--set", "retract_speed=0.3")
    assert proc.returncode == 2 and "retract_speed" in proc.stderr and not (tmp_path / "new").exists()
    (tmp_path / "afile").write_text("x")
    for cmd in (["sweep", "--shape", "square", "--range-mm", "0"], ["demo"]):
        proc = _cli(*cmd, "--out", str(tmp_path / "afile"))
        assert proc.returncode == 2 and "is not a directory" in proc.stderr
    demo = tmp_path / "demo"
    demo.mkdir()
    (demo / "square_result.json").write_text("{}")
    proc = _cli("demo", "--out", str(demo))
    assert proc.returncode == 2 and "square_result.json exists from an earlier demo" in proc.stderr
    proc = _cli("trial", "--shape", "square", "--seed", str(2**32))
    assert proc.returncode == 2 and "--seed: seed: expected an integer in [0, 4294967295]" in proc.stderr


def test_sweep_ticks_are_exact_multiples():
    from eda_ros.commands.sweep import grid

    ticks = sorted({dx for dx, _ in grid(0.3, 0.1)})
    assert ticks == [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
