"""TrialBagWriter / read_bag in process: round trip of our message types, Jazzy layout, recovery of a
killed bag, unwritable targets, and the report/bags commands on a synthetic bag."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from eda_ros.cli import main as cli_main
from eda_ros.commands.report import trial_threshold
from eda_ros.recording import DEFAULT_TOPIC_QOS, RecordingError, TrialBagWriter, read_bag
from eda_ros.recording.qos import profiles_from_yaml
from eda_ros.recording.types import TypeRegistry, installed_type_hash
from eda_ros_msgs.msg import ControllerState, SequencerState, Submovement, TrialResult

T0 = 1_700_000_000_000_000_000  # [ns]
META = {"trial_id": "t-7", "shape": "hexagon", "hole_offset": [0.002, -0.001], "parameters": {"k": 800.0}}


def _synthetic_bag(path: Path, seconds: float = 2.0) -> TrialBagWriter:
    w = TrialBagWriter(path, META)
    states = ["approach", "search", "insert", "done"]
    for i in range(int(seconds * 1000)):
        t = T0 + i * 1_000_000
        w.write("/joint_states", None, JointState(name=["a"], position=[i * 1e-3]), t)
        if i % 10 == 0:
            ws = WrenchStamped()
            ws.wrench.force.z = -20.0 * i / (seconds * 1000)
            w.write("/eda/external_wrench", None, ws, t)
            w.write("/sim/insertion_depth", None, Float64(data=0.01 * i / (seconds * 1000)), t)
            cs = ControllerState()
            cs.x.position.x, cs.x0.position.x = 0.5 + i * 1e-6, 0.5 + i * 2e-6
            w.write("/eda/controller_state", None, cs, t)
        if i % 250 == 0:
            w.write("/eda/sequencer/state", None, SequencerState(state=states[(i // 500) % 4]), t)
    return w


def test_round_trip_custom_types(tmp_path: Path) -> None:
    path = tmp_path / "t-7"
    w = TrialBagWriter(path, META)
    sub = Submovement(id=3, duration=0.7, basis="bump")
    sub.displacement.z = -0.04
    result = TrialResult(trial_id="t-7", shape="hexagon", success=True, max_force=11.5, parameters_json="{}")
    result.hole_offset = [0.002, -0.001]
    w.write("/eda/submovement", None, sub, T0)
    w.write("/eda/trial_result", "eda_ros_msgs/msg/TrialResult", serialize_message(result), T0 + 5)
    w.set_result({"success": True, "max_force": 11.5})
    w.close()

    bag = read_bag(path)
    assert bag.complete and bag.reader == "rosbags"
    assert bag.counts == {"/eda/submovement": 1, "/eda/trial_result": 1}
    got = bag.messages("/eda/submovement")[0][1]
    assert (got.id, got.duration, got.basis, got.displacement.z) == (3, 0.7, "bump", -0.04)
    assert list(bag.messages("/eda/trial_result")[0][1].hole_offset) == [0.002, -0.001]
    assert bag.result == {"success": True, "max_force": 11.5}
    custom = bag.custom_data
    assert custom["shape"] == "hexagon" and custom["parameters"] == {"k": 800.0}
    assert custom["git_revision"] and custom["package_version"]
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == ["t-7_0.mcap"]
    assert all(isinstance(v, str) for v in info["custom_data"].values())
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    meta = topics["/eda/submovement"]["topic_metadata"]
    assert meta["type_description_hash"] == installed_type_hash("eda_ros_msgs/msg/Submovement")
    assert meta["type_description_hash"].startswith("RIHS01_")
    assert meta["offered_qos_profiles"][0]["reliability"] == "reliable"
    # the same profiles in the MCAP channel metadata, where Jazzy reads them
    channel = bag.topics["/eda/submovement"].channel_metadata
    assert yaml.safe_load(channel["offered_qos_profiles"]) == meta["offered_qos_profiles"]
    assert channel["topic_type_hash"] == meta["type_description_hash"]
    assert "rosbag2" not in (bag.rosbag2_record or "") and "version: 9" in (bag.rosbag2_record or "")
    sidecar = json.loads((path / "trial.json").read_text())
    assert sidecar["complete"] and sidecar["result"]["success"] and sidecar["metadata"] == META


def test_typestore_hashes_match_installed() -> None:
    registry = TypeRegistry()
    for msgtype in ("eda_ros_msgs/msg/ControllerState", "eda_ros_msgs/msg/Oscillation",
                    "eda_ros_msgs/msg/TrialResult", "sensor_msgs/msg/JointState"):
        registry.ensure(msgtype)
        assert registry.store.hash_rihs01(msgtype) == installed_type_hash(msgtype)
    text = registry.definition("eda_ros_msgs/msg/Submovement")
    assert 'string basis "min_jerk"' in text and "\nMSG: geometry_msgs/Pose\n" in text


def test_killed_bag_is_recovered_up_to_last_chunk(tmp_path: Path) -> None:
    path = tmp_path / "killed"
    w = TrialBagWriter(path, META, chunk_size=16 * 1024)
    for i in range(3000):
        w.write("/joint_states", None, JointState(name=["a"], position=[float(i)]), T0 + i * 1_000_000)
    flushed = os.path.getsize(w.mcap_path)
    w.abort()  # as SIGKILL: no summary, no final metadata
    (path / "metadata.yaml").unlink()
    bag = read_bag(path)
    assert not bag.complete and bag.reader == "mcap-recovery" and flushed > 0
    n = bag.counts["/joint_states"]
    assert 2000 < n <= 3000
    assert [m.position[0] for _, m in bag.messages("/joint_states")] == [float(i) for i in range(n)]
    assert profiles_from_yaml(bag.topics["/joint_states"].channel_metadata["offered_qos_profiles"])


def test_time_flush_bounds_loss(tmp_path: Path) -> None:
    now = [0.0]
    w = TrialBagWriter(tmp_path / "b", META, flush_period=0.5, clock=lambda: now[0])
    for i in range(100):
        now[0] = i * 0.01
        w.write("/joint_states", None, JointState(position=[float(i)]), T0 + i)
    w.abort()
    assert read_bag(tmp_path / "b").counts["/joint_states"] >= 51


def test_unwritable_targets_fail_at_open(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(RecordingError, match="not a directory"):
        TrialBagWriter(blocker / "bag", META)
    with pytest.raises(RecordingError, match="MiB free"):
        TrialBagWriter(tmp_path / "big", META, min_free_bytes=2**62)
    (tmp_path / "exists").mkdir()
    with pytest.raises(RecordingError, match="exists already"):
        TrialBagWriter(tmp_path / "exists", META)
    if Path("/proc/self").is_dir():
        with pytest.raises(RecordingError, match="cannot create bag"):
            TrialBagWriter(Path("/proc/self/eda_bag"), META)
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o555)
        with pytest.raises(RecordingError, match="not writable"):
            TrialBagWriter(ro / "bag", META)
    with pytest.raises(ValueError, match="reserved"):
        TrialBagWriter(tmp_path / "r", {"result": 1})


def test_report_and_bags_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    w = _synthetic_bag(tmp_path / "bags" / "t-7")
    w.set_result(
        {"trial_id": "t-7", "shape": "hexagon", "success": True, "reason": "inserted", "max_force": 20.0}
    )
    w.close()
    _synthetic_bag(tmp_path / "bags" / "t-8", seconds=0.5).abort()
    assert cli_main(["report", str(tmp_path / "bags" / "t-7"), "--out", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "max |F|: 19.90 N" in out and "final depth: 9.95 mm" in out and "success=True" in out
    for name in ("force.png", "depth.png", "x_vs_x0.png", "states.png"):
        png = tmp_path / "rep" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000, name
    report = ["report", str(tmp_path / "bags" / "t-7"), "--out"]
    assert cli_main([*report, str(tmp_path / "rep")]) == 2
    assert "force.png" in capsys.readouterr().err  # not overwritten without --force
    assert cli_main([*report, str(tmp_path / "rep"), "--force"]) == 0
    capsys.readouterr()
    assert cli_main([*report, str(tmp_path / "rep" / "force.png")]) == 2
    assert "is not a directory" in capsys.readouterr().err
    (tmp_path / "bags" / "junk").mkdir()
    (tmp_path / "bags" / "junk" / "trial.json").write_text("[1, 2]")
    (tmp_path / "bags" / "junk" / "metadata.yaml").write_text("{not: yaml: at all")
    assert cli_main(["bags", str(tmp_path / "bags")]) == 0
    table = capsys.readouterr().out
    assert "t-7" in table and "success" in table and "no result*" in table and "unreadable" in table
    header, *lines = table.splitlines()
    assert header.split()[:4] == ["bag", "trial", "shape", "outcome"] and header.endswith("reason")
    done = next(line for line in lines if line.startswith("t-7"))
    assert done.endswith(" inserted") and done.index("success") == header.index("outcome")  # aligned
    killed = next(line for line in lines if line.startswith("t-8"))
    assert killed.split()[-2:] == ["?", "-"] and " ? " in killed  # counts of a killed bag are not known
    assert cli_main(["bags", str(tmp_path / "nowhere")]) == 2
    assert "nowhere: not a directory" in capsys.readouterr().err
    assert cli_main(["report", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err


def test_flush_if_due_puts_a_quiet_topic_on_disk(tmp_path: Path) -> None:
    """Three messages, then silence: a timer's flush_if_due writes them out within the flush period, so
    a SIGKILL after the quiet spell loses none."""
    now = [0.0]
    w = TrialBagWriter(tmp_path / "q", META, flush_period=0.5, clock=lambda: now[0])
    for i in range(3):
        w.write("/joint_states", None, JointState(position=[float(i)]), T0 + i)
    w.flush_if_due()  # not due yet
    now[0] = 0.6
    w.flush_if_due()
    w.abort()
    assert read_bag(tmp_path / "q").counts["/joint_states"] == 3


def test_report_threshold_is_the_trials_force_threshold(tmp_path: Path) -> None:
    w = TrialBagWriter(tmp_path / "th", {**META, "parameters": {"force_threshold": 10.0}})
    w.write("/joint_states", None, JointState(position=[1.0]), T0)
    w.close()
    assert trial_threshold(read_bag(tmp_path / "th")) == 10.0
    w = _synthetic_bag(tmp_path / "default", seconds=0.1)
    w.close()
    assert trial_threshold(read_bag(tmp_path / "default")) == 15.0


def test_in_process_bags_record_the_qos_the_nodes_offer() -> None:
    from eda_ros.nodes import primitive_sequencer

    assert DEFAULT_TOPIC_QOS["/eda/submovement"].depth == primitive_sequencer.RELIABLE.depth
    assert DEFAULT_TOPIC_QOS["/joint_states"].reliability == "best_effort"
    assert "/eda/external_wrench" not in DEFAULT_TOPIC_QOS  # sim_bridge offers it reliable, depth 10


def test_a_bag_that_cannot_be_written_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    assert cli_main(["trial", "--shape", "square", "--bag", str(blocker / "bag")]) == 2
    assert "cannot create bag" in capsys.readouterr().err


def test_report_skips_missing_topics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    w = TrialBagWriter(tmp_path / "only_js", META)
    w.write("/joint_states", None, JointState(position=[1.0]), T0)
    w.close()
    assert cli_main(["report", str(tmp_path / "only_js")]) == 0
    out = capsys.readouterr().out
    assert out.count("note:") == 4 and "result: none recorded" in out
