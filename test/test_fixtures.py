"""The shared test fixtures themselves: per-process ROS_DOMAIN_ID and subprocess teardown."""

from __future__ import annotations

import os
import signal


def test_domain_id_is_valid_and_exported() -> None:
    domain = int(os.environ["ROS_DOMAIN_ID"])
    assert 0 <= domain <= 232
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_child_inherits_domain_id(ros_process) -> None:
    code = "import os; print('DOMAIN', os.environ['ROS_DOMAIN_ID'], flush=True)"
    proc = ros_process(["-c", code], name="env")
    match = proc.wait_for_output(r"DOMAIN (\d+)", timeout=20)
    assert match.group(1) == os.environ["ROS_DOMAIN_ID"]


def test_stop_escalates_to_sigkill(ros_process) -> None:
    code = (
        "import signal, time\n"
        "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "print('IGNORING', flush=True)\n"
        "time.sleep(120)\n"
    )
    proc = ros_process(["-c", code], name="stubborn")
    proc.wait_for_output("IGNORING", timeout=20)
    assert proc.stop(sigint_timeout=0.5) == -signal.SIGKILL
    assert not proc.running()
