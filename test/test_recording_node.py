"""The trial_recorder node against a real publisher process: no message lost at 1 kHz, clean SIGINT
close with Jazzy metadata, a SIGKILLed recorder's bag still readable."""

from __future__ import annotations

import json
import signal
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from eda_ros.recording import read_bag

TEST_DIR = Path(__file__).resolve().parent


def _start(ros_process: Callable[..., object], out: Path, duration: float, *extra: str) -> tuple:
    recorder = ros_process(
        ["-m", "eda_ros.nodes.trial_recorder", "--ros-args",
         "-p", f"output_dir:={out}", "-p", "trial_id:=run"],
        name="trial_recorder",
    )
    recorder.wait_for_output("READY", timeout=30)  # type: ignore[attr-defined]
    publisher = ros_process([TEST_DIR / "recording_publisher.py", "--duration", str(duration), *extra])
    return recorder, publisher


def _run_and_check(ros_process: Callable[..., object], tmp_path: Path, duration: float) -> None:
    recorder, publisher = _start(ros_process, tmp_path, duration, "--trial-result")
    counts = json.loads(publisher.wait_for_output(r"COUNTS (\{.*\})", timeout=duration + 60).group(1))
    recorder.wait_for_output(r"CLOSED \S+run ", timeout=15)  # closed by the TrialResult
    assert recorder.stop() == 0
    bag = read_bag(tmp_path / "run")
    assert bag.complete and bag.reader == "rosbags"
    assert bag.counts == counts, recorder.output()
    stamps = [m.position[0] for _, m in bag.messages("/joint_states")]
    assert stamps == sorted(stamps) and len(set(stamps)) == counts["/joint_states"]
    assert bag.result is not None and bag.result["success"]
    assert bag.result["parameters"] == {"stiffness": 800.0}
    info = yaml.safe_load((tmp_path / "run" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (info["version"], info["storage_identifier"], info["ros_distro"]) == (9, "mcap", "jazzy")
    assert json.loads(info["custom_data"]["result"])["trial_id"] == "t-1"
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert entry["message_count"] == counts[meta["name"]]
        offered = meta["offered_qos_profiles"]
        expected = "best_effort" if meta["name"] == "/joint_states" else "reliable"
        assert offered and offered[0]["reliability"] == expected
        channel = bag.topics[meta["name"]].channel_metadata
        assert yaml.safe_load(channel["offered_qos_profiles"]) == offered
        assert channel["topic_type_hash"] == meta["type_description_hash"] != ""


@pytest.mark.slow  # real nodes over DDS
def test_records_every_message_at_1khz(ros_process: Callable[..., object], tmp_path: Path) -> None:
    _run_and_check(ros_process, tmp_path, 3.0)


@pytest.mark.slow
def test_records_20s_at_1khz_without_loss(ros_process: Callable[..., object], tmp_path: Path) -> None:
    _run_and_check(ros_process, tmp_path, 20.0)


def test_sigkill_leaves_readable_bag(ros_process: Callable[..., object], tmp_path: Path) -> None:
    recorder, publisher = _start(ros_process, tmp_path, 10.0)
    publisher.wait_for_output(r"PROGRESS .*\"/joint_states\": 3001", timeout=60)
    recorder.popen.send_signal(signal.SIGKILL)
    recorder.popen.wait(timeout=10)
    time.sleep(0.2)
    bag = read_bag(tmp_path / "run")
    assert not bag.complete and bag.reader == "mcap-recovery"
    # flush period 0.5 s: at most ~0.5 s (+ scheduling) of the 1 kHz stream is lost
    assert bag.counts["/joint_states"] >= 2000, bag.counts
    assert bag.messages("/eda/controller_state")[-1][1].x.position.x > 0.5
    meta = yaml.safe_load((tmp_path / "run" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["trial_id"] == '"run"'
