"""eda-ros campaign end to end: a tiny campaign killed (SIGKILL, whole process group) mid-run and resumed."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import alive

from eda_ros.cli import main
from eda_ros.learn import CampaignConfig, load_dataset
from eda_ros.learn.space import overrides_for
from eda_ros.processes import descendants

REPO = Path(__file__).resolve().parents[1]
# Algorithm 1 trials that end fast: no contact within a 4 mm search (~2 s of sim time)
FAST = ["--sequence", "algorithm1", "--set", "search_distance=0.004", "--set", "search_step=0.004"]
LIMIT = 6


def _cmd(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "eda_ros.cli",
        "campaign",
        "--shape",
        "square",
        "--out",
        str(out),
        "--workers",
        "2",
        "--limit",
        str(LIMIT),
        *FAST,
        *extra,
    ]


def _keys(db: Path) -> list[tuple[int, int]]:
    con = sqlite3.connect(db)
    try:
        return [(int(c), int(s)) for c, s in con.execute("SELECT cell, sample FROM trials")]
    finally:
        con.close()


@pytest.mark.timeout(300)
@pytest.mark.slow  # campaigns in worker processes
def test_campaign_killed_and_resumed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "camp"
    db = out / "campaign.sqlite"
    proc = subprocess.Popen(
        _cmd(out), cwd=REPO, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 120:
            if db.exists() and proc.poll() is None:
                try:
                    if len(_keys(db)) >= 1:
                        break
                except sqlite3.OperationalError:
                    pass  # the table is being created
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    after_kill = _keys(db)
    assert 1 <= len(after_kill) < LIMIT, "the kill must land mid-run"

    done = subprocess.run(_cmd(out), cwd=REPO, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr
    assert f"running {LIMIT - len(after_kill)} of {LIMIT}" in done.stderr
    keys = _keys(db)
    assert len(keys) == LIMIT and len(set(keys)) == LIMIT
    assert set(after_kill) <= set(keys)
    cfg = CampaignConfig.from_yaml()
    assert set(keys) == set(cfg.keys(LIMIT))

    con = sqlite3.connect(db)
    rows = con.execute(
        "SELECT cell, sample, k_A, damp_r, shape, seed, success, reason, sim_time_s, wall_time_s, "
        "max_force_n, git_revision, package_version FROM trials"
    ).fetchall()
    con.close()
    for cell, sample, k_a, damp_r, shape, seed, success, reason, sim_t, wall_t, _, rev, ver in rows:
        z, s = cfg.sample(cell, sample)
        assert (k_a, damp_r, seed) == (z["k_A"], z["damp_r"], s)
        assert shape == "square" and success == 0 and "search distance" in reason
        assert 0 < sim_t < 5 and wall_t > 0 and rev and ver

    # complete: a re-run runs nothing; another configuration is refused with a clear error
    again = subprocess.run(_cmd(out), cwd=REPO, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "running 0 of" in again.stderr
    code = main(["campaign", "--shape", "circle", "--out", str(out), "--limit", "1", *FAST])
    assert code == 2
    assert "another campaign configuration" in capsys.readouterr().err
    assert len(_keys(db)) == LIMIT


def _workers(pid: int) -> list[int]:
    ps = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(line.split()[0]) for line in ps.stdout.splitlines() if "spawn_main" in line]


@pytest.mark.timeout(300)
@pytest.mark.slow  # campaigns in worker processes
def test_campaign_survives_a_killed_worker(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    proc = subprocess.Popen(
        _cmd(out, "--limit", "4"),
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        t0 = time.monotonic()
        while not _workers(proc.pid) and time.monotonic() - t0 < 60:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        time.sleep(1.0)  # inside its first trial
        os.kill(_workers(proc.pid)[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, err
    assert "a worker died" in err
    keys = _keys(out / "campaign.sqlite")
    assert len(keys) == 4 and len(set(keys)) == 4


# trials that make contact, align and insert 15 mm (~4 s wall each); the outcome depends on Z
SHORT = {"insert_distance": 0.015, "success_depth": 0.012, "partial_depth": 0.006}


def _rows(db: Path) -> dict[tuple[int, int], tuple[int, str, float, float]]:
    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT cell, sample, success, reason, final_depth_mm, max_force_n FROM trials")
        return {(int(c), int(s)): (int(ok), r, d, f) for c, s, ok, r, d, f in rows}
    finally:
        con.close()


@pytest.mark.slow
@pytest.mark.timeout(900)  # ~100 s on a quiet machine; a loaded one starts Ray's processes slowly
def test_ray_backend_matches_local_and_survives_a_killed_actor(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import dataclasses
    import threading

    import ray

    from eda_ros.campaign.driver import run_campaign
    from eda_ros.campaign.ray_backend import RayBackend
    from eda_ros.campaign.strategy import GridStrategy
    from eda_ros.learn import CampaignStore
    from eda_ros.sequencer import Algorithm1Params

    n = 3
    sets = [a for k, v in SHORT.items() for a in ("--set", f"{k}={v}")]
    local = tmp_path / "local"
    args = ["campaign", "--shape", "square", "--workers", "2", "--limit", str(n), "--sequence", "algorithm1",
            *sets]
    assert main([*args, "--out", str(local)]) == 0
    # the same keys through the CLI's ray backend (a local Ray instance of 2 CPUs)
    via_cli = tmp_path / "ray"
    assert main([*args, "--out", str(via_cli), "--backend", "ray"]) == 0
    assert not ray.is_initialized()  # the backend shut its instance down
    err = capsys.readouterr().err
    assert "(grid, ray)" in err and "running 3 of 3" in err
    expected = _rows(local / "campaign.sqlite")
    assert len(expected) == n
    assert _rows(via_cli / "campaign.sqlite") == expected  # deterministic trials: identical rows

    # an actor killed in its first trial: its jobs go to a new actor, nothing lost or duplicated
    cfg = dataclasses.replace(CampaignConfig.from_yaml(), overrides=SHORT, sequence="algorithm1")
    values = Algorithm1Params.from_values(SHORT).values
    base = {**SHORT, "align_stiffness": values["align_stiffness"], "align_damping": values["align_damping"]}
    store = CampaignStore(tmp_path / "killed.sqlite", cfg, "square")
    backend = RayBackend(2)
    try:
        victim = ray.get(backend.actors[0].pid.remote())
        timer = threading.Timer(2.0, os.kill, (victim, signal.SIGKILL))
        timer.start()
        summary = run_campaign(cfg, "square", base, store, GridStrategy(cfg, n), backend, progress=False)
        timer.join()
    finally:
        backend.close()
    assert summary.ran == n and store.count() == n
    assert "a worker died; resubmitting" in capsys.readouterr().err
    store.close()
    assert _rows(tmp_path / "killed.sqlite") == expected


@pytest.mark.timeout(300)
@pytest.mark.slow  # campaigns in worker processes
def test_active_campaign_end_to_end_and_resumed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "active.yaml"
    config.write_text(
        "campaign:\n  strategy: active\n  active: {initial_trials: 2, batch_per_worker: 1}\n"
        "  hole_offset_mm: {uniform: [-1, 1]}\n  hole_yaw_deg: {uniform: [-2, 2]}\n"
        "  parameters:\n    k_A: {bins: [[5, 10], [11, 80], [81, 200]]}\n"
        "    damp_r: {bins: [[0.1, 0.3], [0.4, 0.7]]}\n"
    )
    out = tmp_path / "camp"
    args = [
        "campaign",
        "--shape",
        "square",
        "--config",
        str(config),
        "--out",
        str(out),
        "--workers",
        "2",
        *FAST,
    ]
    assert main([*args, "--limit", "3"]) == 0
    assert "(active, local)" in capsys.readouterr().err
    first = _keys(out / "campaign.sqlite")
    assert len(first) == 3
    # resumed with a larger budget: the first keys stay, nothing runs twice
    assert main([*args, "--limit", "5"]) == 0
    assert "running 2 of 5" in capsys.readouterr().err
    keys = _keys(out / "campaign.sqlite")
    assert len(keys) == len(set(keys)) == 5 and set(first) <= set(keys)
    con = sqlite3.connect(out / "campaign.sqlite")
    holes = con.execute("SELECT hole_dx_mm, hole_dy_mm, hole_yaw_deg FROM trials").fetchall()
    con.close()
    cfg = CampaignConfig.from_yaml(config)
    assert sorted(holes) == sorted(cfg.hole_of(c, s) for c, s in keys)
    assert len({h[2] for h in holes}) == 5  # drawn per trial
    data = load_dataset(out)  # the training data carries each trial's hole too
    assert data.hole is not None and sorted(map(tuple, data.hole.tolist())) == sorted(holes)
    # a grid run of the same configuration shares the store: only the 6th cell is left
    assert main([*args, "--strategy", "grid"]) == 0
    assert "(grid, local)" in (err := capsys.readouterr().err) and "running 1 of 6" in err
    assert sorted(_keys(out / "campaign.sqlite")) == sorted(cfg.keys())
    # another configuration (other overrides) is refused; --force starts over
    other = [*args[:-4], "--set", "search_distance=0.005", "--set", "search_step=0.005", "--limit", "1"]
    assert main(other) == 2
    assert "another campaign configuration" in capsys.readouterr().err
    assert len(_keys(out / "campaign.sqlite")) == 6
    assert main([*other, "--force"]) == 0
    assert len(_keys(out / "campaign.sqlite")) == 1


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_ray_campaign_driver_killed_and_resumed(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    db = out / "campaign.sqlite"
    proc = subprocess.Popen(
        _cmd(out, "--backend", "ray"),
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 120 and proc.poll() is None:
            try:
                if db.exists() and len(_keys(db)) >= 1:
                    break
            except sqlite3.OperationalError:
                pass  # the table is being created
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and the Ray instance it started
        proc.wait()
    after_kill = _keys(db)
    assert 1 <= len(after_kill) < LIMIT, "the kill must land mid-run"
    done = subprocess.run(
        _cmd(out, "--backend", "ray"), cwd=REPO, capture_output=True, text=True, timeout=240
    )
    assert done.returncode == 0, done.stderr
    assert f"running {LIMIT - len(after_kill)} of {LIMIT}" in done.stderr
    keys = _keys(db)
    assert len(keys) == len(set(keys)) == LIMIT and set(after_kill) <= set(keys)


@pytest.mark.timeout(300)
@pytest.mark.slow  # campaigns in worker processes
def test_workers_die_with_a_killed_driver(tmp_path: Path) -> None:
    """SIGKILL to the driver alone (not its process group): the kernel ends its workers too."""
    proc = subprocess.Popen(
        _cmd(tmp_path / "camp", "--limit", "4"),
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[int] = []
    try:
        t0 = time.monotonic()
        while len(workers) < 2 and time.monotonic() - t0 < 60:
            assert proc.poll() is None
            workers = _workers(proc.pid)
            time.sleep(0.1)
        time.sleep(1.0)  # past their initializer
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        t0 = time.monotonic()
        while any(alive(w) for w in workers) and time.monotonic() - t0 < 30:
            time.sleep(0.1)
        assert workers and not any(alive(w) for w in workers), "workers outlived the driver"
    finally:
        if proc.poll() is None or any(alive(w) for w in workers):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_the_store_hash_covers_every_algorithm1_value_in_one_spelling() -> None:
    from eda_ros.commands.campaign import effective_config

    cfg = CampaignConfig.from_yaml()
    same = {effective_config(cfg, o, None, "algorithm1").config_hash("square")
            for o in ({}, {"timeout_search": 8}, {"timeout_search": 8.0})}  # 8 s is the default
    assert len(same) == 1
    assert effective_config(cfg, {}, None).config_hash("square") not in same  # the protocol's
    other = effective_config(cfg, {"timeout_search": 9.0}, None, "algorithm1")
    assert other.config_hash("square") not in same
    assert other.overrides["force_threshold"] == 15.0  # config/algorithm1.yaml's values are in it
    assert set(other.inputs) == {"sim_bridge.yaml", "workpieces.yaml", "urdf"}


def test_overrides_of_what_z_sets_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """align_stiffness / align_damping given by --set or the config's overrides, while the campaign's
    parameters set them per trial, were silently replaced by Z (and changed the hash): refused, exit 2,
    nothing run."""
    from eda_ros.commands.campaign import effective_config

    out = tmp_path / "camp"
    base = ["campaign", "--shape", "square", "--out", str(out), "--limit", "1"]
    assert main([*base, "--set", "align_stiffness=[100,100,100,5,100,100]"]) == 2
    err = capsys.readouterr().err
    assert "--set align_stiffness: set per trial by the campaign parameters k_x, k_y, k_z, k_A, k_B, k_C" in (
        err
    )
    assert main([*base, *FAST, "--set", "align_damping=[0.5,0.5,0.5,0.5,0.5,0.5]"]) == 2
    assert "--set align_damping: set per trial by the campaign parameters damp_t, damp_r" in (
        capsys.readouterr().err
    )
    assert not out.exists()

    config = tmp_path / "c.yaml"
    config.write_text(
        "campaign:\n  overrides: {align_damping: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5], search_step: 0.004}\n"
        "  parameters:\n    damp_t: {bins: [[0.1, 0.3]]}\n    damp_r: {bins: [[0.1, 0.3]]}\n"
    )
    assert main([*base, "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert f"{config}: overrides.align_damping: set per trial by the campaign parameters damp_t, damp_r" in (
        err
    )
    assert "search_step" not in err and not out.exists()
    # a key no parameter sets stays allowed, in the config and on the command line
    cfg = CampaignConfig.from_dict(
        {"campaign": {"overrides": {"align_damping": [0.5] * 6}, "parameters": {"k_A": {"bins": [[5, 10]]}}}}
    )
    eff = effective_config(cfg, {"align_damping": [0.6] * 6}, None)
    assert eff.overrides["align_damping"] == [0.6] * 6
    # so is one whose other entries it sets: a campaign over K_A alone keeps k_x = 500 from --set
    eff = effective_config(cfg, {"align_stiffness": [500.0, 400, 400, 5, 100, 100]}, None)
    z, _ = eff.sample(*next(iter(eff.keys())))
    assert overrides_for(z, eff.overrides)["align_stiffness"] == [500.0, 400, 400, z["k_A"], 100, 100]


@pytest.mark.slow  # campaigns in worker processes
def test_campaign_records_a_bag_per_trial_and_the_store_keeps_its_path(tmp_path: Path) -> None:
    """--bags DIR: every trial's rosbag2 bag, its path in the store; a bag left by a trial killed in flight
    is replaced when its key runs again; a store made before the bag_path column gets it."""
    import json
    import sqlite3

    from eda_ros.recording import read_bag

    out, bags = tmp_path / "camp", tmp_path / "bags"
    cell, sample = CampaignConfig.from_yaml().keys(1)[0]  # the grid's first key
    leftover = bags / f"cell{cell}_sample{sample}"
    leftover.mkdir(parents=True)  # what its trial killed in flight could leave behind
    (leftover / "junk").write_text("partial")
    args = ["campaign", "--shape", "square", "--out", str(out), "--limit", "2", "--workers", "1", *FAST]
    assert main([*args, "--bags", str(bags)]) == 0
    db = sqlite3.connect(out / "campaign.sqlite")
    rows = db.execute("SELECT cell, sample, success, reason, bag_path FROM trials").fetchall()
    db.close()
    assert len(rows) == 2
    for cell, sample, success, reason, bag_path in rows:
        assert bag_path == str((bags / f"cell{cell}_sample{sample}").resolve())
        bag = read_bag(bag_path)
        assert bag.counts["/joint_states"] > 1000 and bag.counts["/eda/trial_result"] == 1
        result = json.loads((Path(bag_path) / "trial.json").read_text())["result"]
        assert result["success"] == bool(success) and result["reason"] == reason
    assert not (leftover / "junk").exists()
    assert main([*args, "--bags", str(tmp_path / "camp" / "campaign.sqlite")]) == 2  # a file

    # an older store without the column: opened, the column added, earlier rows NULL
    db = sqlite3.connect(out / "campaign.sqlite")
    db.execute("ALTER TABLE trials DROP COLUMN bag_path")
    db.commit()
    db.close()
    assert main([*args[:-4], "--limit", "3", *FAST]) == 0
    db = sqlite3.connect(out / "campaign.sqlite")
    paths = [r[0] for r in db.execute("SELECT bag_path FROM trials ORDER BY finished_unix")]
    db.close()
    assert paths == [None, None, None]


# the two-node cluster test: trials (more for the README's figure) and stored trials at the kill
CLUSTER_TRIALS = int(os.environ.get("EDA_ROS_CLUSTER_TRIALS", "24"))
KILL_AFTER = max(2, CLUSTER_TRIALS // 4)
RUNNING_ACTOR = "ray::TrialActor.run"  # the title Ray gives an actor's process while it runs a trial


def _runs_a_trial(node: subprocess.Popen[bytes]) -> bool:
    """Whether a process of ``node`` is running a trial: its actor has started and holds jobs (while
    jobs wait, every started actor is handed some), so killing the node now loses at least one."""
    for pid in descendants(node.pid):
        try:
            title = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0]
        except OSError:
            continue  # ended meanwhile
        if title.decode(errors="replace").startswith(RUNNING_ACTOR):
            return True
    return False


@pytest.mark.slow
@pytest.mark.timeout(900)  # ~1-2 min on a quiet machine; Ray's processes start slowly on a loaded one
def test_campaign_on_two_nodes_survives_losing_one(tmp_path: Path) -> None:
    """A Ray cluster of two nodes on this machine; the second is killed mid-run (every process of it
    at once, as if its machine died): the campaign completes with every key stored exactly once."""
    import re

    from eda_ros.campaign.local_cluster import LocalCluster

    out = tmp_path / "camp"
    db = out / "campaign.sqlite"
    cluster = LocalCluster(cpus_per_node=1)
    proc = None
    try:
        address = cluster.start_head()
        node = cluster.add_node()
        cmd = [sys.executable, "-m", "eda_ros.cli", "campaign", "--shape", "square", "--out", str(out)]
        cmd += ["--workers", "2", "--limit", str(CLUSTER_TRIALS), "--backend", "ray", *FAST]
        cmd += ["--ray-address", address]
        t0 = time.monotonic()
        proc = subprocess.Popen(
            cmd, cwd=REPO, env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        stored = 0
        # the node's actor may start after the head's has run KILL_AFTER trials (a loaded machine):
        # then killing it would lose nothing, and nothing would be resubmitted
        while (stored < KILL_AFTER or not _runs_a_trial(node)) and time.monotonic() - t0 < 600:
            assert proc.poll() is None, proc.communicate()
            try:
                stored = len(_keys(db)) if db.exists() else 0
            except sqlite3.OperationalError:
                pass  # the table is being created
            time.sleep(0.1)
        killed = cluster.kill_node(node)
        at_kill = len(_keys(db))
        stdout, stderr = proc.communicate(timeout=600)
        wall = time.monotonic() - t0
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        pids = set(cluster._pids)
        cluster.close()
    assert proc.returncode == 0, stderr
    assert killed >= 2 and KILL_AFTER <= at_kill < CLUSTER_TRIALS, "the node must die mid-run"
    # every key of the campaign exactly once
    keys = _keys(db)
    assert len(keys) == len(set(keys)) == CLUSTER_TRIALS
    assert set(keys) == set(CampaignConfig.from_yaml().keys(CLUSTER_TRIALS))
    # the node's actor held trials: they ran again on the other node
    assert "a worker died; resubmitting" in stderr
    m = re.search(r"this run: (\d+) trials in [\d.]+ s, (\d+) resubmitted after a lost worker", stdout)
    assert m is not None, stdout
    assert int(m.group(1)) == CLUSTER_TRIALS and int(m.group(2)) >= 1
    # nothing of the cluster is left running
    assert not [p for p in pids if alive(p)]
    assert not cluster.tmp.exists()
    print(
        f"\ntwo-node Ray cluster, 1 CPU each: {CLUSTER_TRIALS} trials, second node killed at {at_kill} "
        f"stored ({killed} processes), {m.group(2)} resubmitted, every key once; {wall:.0f} s from the "
        "driver's start"
    )


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_local_cluster_ends_with_its_killed_owner() -> None:
    """The owner of a LocalCluster SIGKILLed (no finally runs): its node's reaper ends the node."""
    import shutil

    code = (
        "import time\nfrom eda_ros.campaign.local_cluster import LocalCluster\n"
        "c = LocalCluster()\nc.start_head()\nprint(c.tmp, flush=True)\ntime.sleep(300)\n"
    )
    owner = subprocess.Popen(
        [sys.executable, "-c", code], cwd=REPO, stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    below: list[int] = []
    tmp = ""
    try:
        assert owner.stdout is not None
        tmp = owner.stdout.readline().strip()  # once the head is up
        assert tmp, owner.communicate()
        below = descendants(owner.pid)[1:]
        assert len(below) >= 4  # the reaper, ray start, the GCS, the raylet, ...
        os.kill(owner.pid, signal.SIGKILL)
        owner.wait()
        t0 = time.monotonic()
        while any(alive(p) for p in below) and time.monotonic() - t0 < 30:
            time.sleep(0.1)
        assert not [p for p in below if alive(p)], "the node outlived its owner"
    finally:
        if owner.poll() is None:
            owner.kill()
            owner.wait()
        for p in below:
            if alive(p):
                os.kill(p, signal.SIGKILL)
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
