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

from eda_ros.cli import main
from eda_ros.learn import CampaignConfig

REPO = Path(__file__).resolve().parents[1]
# trials that end fast: no contact within a 4 mm search (~2 s of sim time)
FAST = ["--set", "search_distance=0.004", "--set", "search_step=0.004"]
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
