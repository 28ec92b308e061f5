"""`eda-ros trial --ros`: sim_bridge, impedance_controller and primitive_sequencer as separate processes."""

from eda_ros.trial import TrialSpec
from eda_ros.trial.ros_runner import run_ros_trial


def test_one_trial_over_dds_inserts_the_square_peg():
    res = run_ros_trial(TrialSpec("square"), timeout=900.0)
    assert res["success"], f"{res['reason']} (logs: {res['logs']})"
    assert res["true_depth_mm"] > 30.0
    assert res["runner"] == "ros"
