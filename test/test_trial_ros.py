"""`eda-ros trial --ros`: sim_bridge, impedance_controller and primitive_sequencer as separate processes."""

import os
import signal
import subprocess
import sys
import time

import pytest
from ros_helpers import alive

from eda_ros.trial import TrialSpec, run_trial
from eda_ros.trial.ros_runner import run_ros_trial

pytestmark = pytest.mark.slow  # real nodes over DDS


def test_one_trial_over_dds_inserts_the_square_peg():
    result = run_ros_trial(TrialSpec("square"), timeout=900.0)
    assert result.success, f"{result.reason} (logs: {result.logs})"
    assert result.true_depth_mm > 30.0
    assert result.runner == "ros" and result.robot_profile == "sim"
    # the JSON of the in-process runner: same states in the same order, times from the start of the goal
    res, local = result.to_dict(), run_trial(TrialSpec("square")).to_dict()
    assert set(local) - set(res) == {"max_penetration_mm"}  # the nodes do not measure it
    assert set(res) - set(local) == {"ros_domain_id", "logs"}
    assert local["runner"] == "in-process lockstep" and local["robot_profile"] == "sim"
    assert [s for _, s in res["timeline"]] == [s for _, s in local["timeline"]]
    times = [t for t, _ in res["timeline"]]
    assert times[0] == 0.0 and times == sorted(times)
    assert times[-1] == pytest.approx(res["sim_time_s"], abs=1e-3)
    assert res["partial_success"] is local["partial_success"] is True  # deeper than partial_depth too


def _descendants(pid: int) -> list[int]:
    ps = subprocess.run(["ps", "-e", "-o", "pid=,ppid="], capture_output=True, text=True).stdout.split()
    children: dict[int, list[int]] = {}
    for child, parent in zip(ps[::2], ps[1::2], strict=True):
        children.setdefault(int(parent), []).append(int(child))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


@pytest.mark.timeout(180)
def test_ctrl_c_during_a_ros_trial_stops_every_node():
    """SIGINT to the driver of `eda-ros trial --ros` (what Ctrl-C does): exit 130, no node left running
    (rclpy's own signal handler used to shut the context down and skip the cleanup)."""
    proc = subprocess.Popen([sys.executable, "-m", "eda_ros.cli", "trial", "--shape", "square", "--ros"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    nodes: list[int] = []
    try:
        t0 = time.monotonic()
        while len(nodes) < 3 and time.monotonic() - t0 < 60:
            nodes = [p for p in _descendants(proc.pid) if alive(p)]
            time.sleep(0.2)
        assert len(nodes) >= 3, "the three nodes did not start"
        time.sleep(3.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        t0 = time.monotonic()
        while any(alive(p) for p in nodes) and time.monotonic() - t0 < 20:
            time.sleep(0.2)
        assert not any(alive(p) for p in nodes), "nodes outlived the interrupted trial"
    finally:
        for p in nodes:
            if alive(p):
                os.kill(p, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
