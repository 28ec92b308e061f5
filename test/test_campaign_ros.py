"""eda-ros campaign --backend ros: the campaign protocol trial after trial over DDS, through the nodes that
the real ``ros2 launch`` of launch/sim.launch.py starts (sim_bridge under the kuka_drivers profile, its
limits raised to the protocol's as docs/robot_campaign.md asks of a campaign's profile).

The launch tools (launch, launch_ros, ros2launch, ros2cli) are not on PyPI: the fixture installs the
upstream sources of ../shared/tools/ros2-python into build/ros2_tools once (~4 min on a fresh checkout)
and builds their composition_interfaces with colcon.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import pty
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import REPO_ROOT, RosProcess, campaign_profile

from eda_ros.cli import main
from eda_ros.learn import CampaignConfig

TOOLS_SOURCE = REPO_ROOT.parent / "shared" / "tools" / "ros2-python"
TOOLS = REPO_ROOT / "build" / "ros2_tools"
DEFERRED_FIX = REPO_ROOT / "test" / "interfaces" / "drop_missing_include_dirs_deferred.cmake"
LIMIT = 6


def _tools_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(TOOLS_SOURCE.rglob("*")):
        if path.is_file():
            h.update(str(path.relative_to(TOOLS_SOURCE)).encode() + b"\0" + str(path.stat().st_size).encode())
    return h.hexdigest()


@pytest.fixture(scope="session")
def launch_env() -> dict[str, str]:
    """The environment in which ``ros2 launch`` runs: the upstream tools and composition_interfaces."""
    if not (TOOLS_SOURCE / "install.sh").is_file():
        pytest.fail(f"{TOOLS_SOURCE}: the ROS 2 launch sources are missing (../shared/tools/ros2-python)")
    python, install = TOOLS / "python", TOOLS / "install"
    TOOLS.mkdir(parents=True, exist_ok=True)
    stamp = TOOLS / "source.sha256"
    with open(TOOLS / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not stamp.is_file() or stamp.read_text() != _tools_hash():
            env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
            done = subprocess.run(["bash", str(TOOLS_SOURCE / "install.sh"), "--target", str(python)],
                                  env=env, capture_output=True, text=True, timeout=1500)
            assert done.returncode == 0, f"installing the launch tools failed:\n{done.stderr[-5000:]}"
            cmd = [str(Path(sys.executable).parent / "colcon"), "--log-base", str(TOOLS / "log"), "build",
                   "--base-paths", str(TOOLS_SOURCE / "composition_interfaces"), "--merge-install",
                   "--install-base", str(install), "--build-base", str(TOOLS / "build"), "--cmake-args",
                   f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF",
                   f"-DCMAKE_PROJECT_INCLUDE={DEFERRED_FIX}"]
            done = subprocess.run(cmd, env=dict(os.environ, CMAKE_PREFIX_PATH=sys.prefix),
                                  capture_output=True, text=True, timeout=900)
            assert done.returncode == 0, f"building composition_interfaces failed:\n{done.stdout[-5000:]}"
            stamp.write_text(_tools_hash())

    def prepend(var: str, *paths: Path) -> str:
        return os.pathsep.join([*map(str, paths), *filter(None, [os.environ.get(var)])])

    return {
        "PYTHONPATH": prepend("PYTHONPATH", python, install / "lib" / "python3.11" / "site-packages"),
        "PATH": prepend("PATH", python / "bin", Path(sys.executable).parent),
        "AMENT_PREFIX_PATH": prepend("AMENT_PREFIX_PATH", install, Path(sys.prefix)),
        "LD_LIBRARY_PATH": prepend("LD_LIBRARY_PATH", install / "lib"),
    }


def _campaign(out: Path, profile: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "eda_ros.cli", "campaign", "--shape", "square", "--backend", "ros",
            "--robot-profile", str(profile), "--out", str(out), "--limit", str(LIMIT), *extra]


def _count(db: Path, table: str = "trials") -> int:
    try:
        con = sqlite3.connect(db)
        try:
            return int(con.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0])
        finally:
            con.close()
    except sqlite3.OperationalError:  # not created yet
        return 0


def _wait(
    cond: object, proc: subprocess.Popen[bytes], what: str, timeout: float = 300.0, poll: float = 0.2
) -> None:
    deadline = time.monotonic() + timeout
    while not cond():  # type: ignore[operator]
        assert proc.poll() is None, f"the campaign exited ({proc.returncode}) before {what}"
        assert time.monotonic() < deadline, f"no {what} within {timeout:g} s"
        time.sleep(poll)


def _node_pids(launch: RosProcess, node: str) -> list[int]:
    """The pids of the launched processes of ``node`` (its ``__node:=`` remap)."""
    ps = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "-g", str(launch.pid)],
                        capture_output=True, text=True)
    return [int(line.split()[0]) for line in ps.stdout.splitlines() if f"__node:={node} " in line + " "]


def _kill_node(launch: RosProcess, node: str) -> None:
    pids = _node_pids(launch, node)
    assert len(pids) == 1, (node, pids)
    os.kill(pids[0], signal.SIGKILL)


def _controller_states(count: int, timeout: float = 20.0) -> list[object]:
    """The first ``count`` /eda/controller_state messages a new listener gets (fewer after ``timeout``
    [s] of wall time: DDS discovery takes a while)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from eda_ros_msgs.msg import ControllerState

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("campaign_test_listener", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    states: list[object] = []
    node.create_subscription(ControllerState, "/eda/controller_state", states.append, 10)
    try:
        deadline = time.monotonic() + timeout
        while len(states) < count and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return states
    finally:
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def _into_the_trial_after(launch: RosProcess, db: Path, stored: int, proc: subprocess.Popen[bytes]) -> None:
    """Return 0.8 s into the START of the trial after the ``stored``-th: the store holds that many
    trials and the sequencer's last goal line in the launch output is a start (a result line follows each
    goal's start)."""
    _wait(lambda: _count(db) >= stored, proc, f"trial {stored}", poll=0.02)
    _wait(lambda: _goal_lines(launch)[-1:] == ["started"], proc, f"the start of trial {stored + 1}",
          poll=0.02)
    time.sleep(0.8)


def _goal_lines(launch: RosProcess) -> list[str]:
    """The first word of each of primitive_sequencer's goal lines (``assemble: started ...``, then
    ``assemble: success ...`` or another result) in the launch output, in order."""
    return re.findall(r"\[primitive_sequencer\]: assemble: (\w+)", launch.output())


def _sim_launch(profile: Path, env: dict[str, str], name: str, *args: str) -> RosProcess:
    """The real ``ros2 launch eda_ros sim.launch.py robot_profile:=PROFILE ARGS...`` in ``env``."""
    ros2 = Path(env["PATH"].split(os.pathsep)[0]) / "ros2"
    return RosProcess([sys.executable, str(ros2), "launch", "eda_ros", "sim.launch.py",
                       f"robot_profile:={profile}", *args], env, REPO_ROOT, name)


def _run(out: Path, profile: Path, env: dict[str, str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen(_campaign(out, profile), cwd=REPO_ROOT, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


@pytest.mark.slow  # real nodes over DDS, started by ros2 launch
@pytest.mark.timeout(1800)
def test_a_campaign_on_the_robot_survives_kills_and_never_learns_a_fault(
    tmp_path: Path, launch_env: dict[str, str]
) -> None:
    profile = campaign_profile(tmp_path, "kuka_drivers")
    launch = _sim_launch(profile, launch_env, "sim_launch")
    out = tmp_path / "robot"
    db = out / "campaign.sqlite"
    env = dict(os.environ, **launch_env)
    text = ""
    try:
        launch.wait_for_output(r"commanding: x0 set to the measured TCP pose", timeout=180.0)
        # 1. SIGKILL the campaign during its third trial; re-running completes every key once
        proc = _run(out, profile, env)
        try:
            _wait(lambda: _count(db) >= 2, proc, "two trials")
            time.sleep(3.0)  # into the third trial
        finally:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        assert _count(db) == 2
        # 2. the re-run: the controller killed in a trial (the launch file respawns it), then the robot
        # stack (sim_bridge, respawned at its home pose): each trial a fault, run again; then Ctrl-C.
        # Each kill comes in a trial's START, the peg above the workpiece: a fault later, with the peg in
        # the hole, pauses the campaign for the operator, as it must on a robot
        proc = _run(out, profile, env)
        try:
            _into_the_trial_after(launch, db, 3, proc)  # the third ran again after the kill
            _kill_node(launch, "impedance_controller")
            _into_the_trial_after(launch, db, 4, proc)
            _kill_node(launch, "sim_bridge")
            _into_the_trial_after(launch, db, 5, proc)
            proc.send_signal(signal.SIGINT)
            stdout, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
        text = stdout.decode(errors="replace")
        assert proc.returncode == 130, text
        assert "stopped by the operator (Ctrl-C), the trial in progress ended held" in text, text
        assert _count(db) == 5 and _count(db, "faults") >= 3, text
        # held: the sequencer cancelled its motions, x0 stays where it is
        states = _controller_states(20)
        assert states and not any(s.active_submovements for s in states), states[-1:]  # type: ignore[attr-defined]
        # 3. the same command again completes the campaign
        done = subprocess.run(_campaign(out, profile), cwd=REPO_ROOT, env=env, capture_output=True,
                              timeout=600)
        text = done.stdout.decode(errors="replace") + done.stderr.decode(errors="replace")
        assert done.returncode == 0, text
    except BaseException:
        sys.stderr.write(f"\n----- ros2 launch -----\n{launch.output()[-200_000:]}\n")
        raise
    finally:
        launch.stop()
        output = launch.output()
        launch.close()
    assert output.count("[impedance_controller-2]: process started") >= 2, "the controller was not respawned"
    assert output.count("[sim_bridge-1]: process started") >= 2, "sim_bridge was not respawned"
    cfg = CampaignConfig.from_yaml()
    con = sqlite3.connect(db)
    try:
        keys = [(int(c), int(s)) for c, s in con.execute("SELECT cell, sample FROM trials")]
        reasons = [str(r) for (r,) in con.execute("SELECT reason FROM trials")]
        faults = con.execute("SELECT cell, sample, reason FROM faults").fetchall()
    finally:
        con.close()
    each_key_once = sorted(keys) == sorted(cfg.keys(LIMIT)) and len(set(keys)) == LIMIT
    assert each_key_once, (faults, text)
    fault_reasons = [r for _, _, r in faults]
    assert any("Ctrl-C" in r for r in fault_reasons), fault_reasons
    assert sum("controller_state" in r or "watchdog" in r for r in fault_reasons) >= 2, fault_reasons
    # a fault is never an outcome: the stored reasons are the task's own
    assert not any("controller_state" in r or "watchdog" in r or "cancelled" in r or "Ctrl-C" in r
                   for r in reasons), reasons
    assert all((c, s) in keys for c, s, _ in faults)  # each faulted key ran again
    # no trial mislabeled: each outcome is the one the same key has in-process under the physics of the
    # launched sim_bridge (its own config: the trials after its respawn included)
    outcomes = _outcomes(db)
    assert outcomes == _in_process_outcomes(tmp_path), (outcomes, faults)


def _in_process_outcomes(tmp_path: Path) -> dict[tuple[int, int], int]:
    """Success per key of the campaign's first LIMIT keys run in-process with sim_bridge's own config
    (the packaged campaign with no simulator settings over it)."""
    data = yaml.safe_load((REPO_ROOT / "config" / "campaign.yaml").read_text())
    data["campaign"]["simulator"] = {}
    config = tmp_path / "campaign_sim_bridge_physics.yaml"
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / "in_process"
    run = subprocess.run([sys.executable, "-m", "eda_ros.cli", "campaign", "--shape", "square", "--config",
                          str(config), "--out", str(out), "--limit", str(LIMIT), "--workers", "1"],
                         cwd=REPO_ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    return _outcomes(out / "campaign.sqlite")


def _outcomes(db: Path) -> dict[tuple[int, int], int]:
    """Success (0/1) per key (cell, sample) of a campaign store."""
    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT cell, sample, success FROM trials").fetchall()
        return {(int(c), int(s)): int(ok) for c, s, ok in rows}
    finally:
        con.close()


@pytest.mark.slow  # real nodes over DDS, started by ros2 launch
@pytest.mark.timeout(900)
def test_the_operator_confirms_pauses_and_resumes_a_campaign(
    tmp_path: Path, launch_env: dict[str, str]
) -> None:
    """--confirm-first, a pause from the service (eda-ros campaign --pause) and one typed in the
    campaign's terminal (a pty): each takes effect before the next trial, none ends or spoils one. First,
    a campaign given another robot profile than the controller runs is refused."""
    profile = campaign_profile(tmp_path, "kuka_drivers")
    launch = _sim_launch(profile, launch_env, "sim_launch_operator")
    out = tmp_path / "operator"
    db = out / "campaign.sqlite"
    log = tmp_path / "campaign.log"
    env = dict(os.environ, **launch_env)
    terminal, tty = pty.openpty()
    proc = None

    def said(text: str) -> int:
        return log.read_text(errors="replace").count(text)

    def operator(flag: str) -> None:
        done = subprocess.run([sys.executable, "-m", "eda_ros.cli", "campaign", flag], cwd=REPO_ROOT, env=env,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr

    try:
        launch.wait_for_output(r"commanding: x0 set to the measured TCP pose", timeout=180.0)
        argv = [sys.executable, "-m", "eda_ros.cli", "campaign", "--shape", "square", "--backend", "ros",
                "--out", str(out), "--limit", "3"]
        other = subprocess.run(argv, cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=120)
        assert other.returncode == 2, other.stdout + other.stderr
        assert (f"--robot-profile: impedance_controller runs the robot profile {profile} ({profile}), the "
                "campaign was given") in other.stderr, other.stderr
        assert _count(db) == 0  # the store it made holds nothing: the next run takes it over
        argv += ["--robot-profile", str(profile), "--confirm-first"]
        proc = subprocess.Popen(argv, cwd=REPO_ROOT, env=env, stdin=tty, stdout=log.open("wb"),
                                stderr=subprocess.STDOUT, start_new_session=True)
        _wait(lambda: said("campaign paused: confirm the first trial") == 1, proc, "the confirmation")
        assert "type r and Enter here" in log.read_text(), log.read_text()
        time.sleep(2.0)
        assert _count(db) == 0 and "started" not in _goal_lines(launch), "a trial before the confirmation"
        os.write(terminal, b"\n")  # Enter confirms
        _wait(lambda: _goal_lines(launch).count("started") == 1, proc, "the first trial")
        operator("--pause")  # in trial 1: it runs to its end, then the campaign waits
        _wait(lambda: said("campaign paused") == 2, proc, "the pause from the service")
        _wait(lambda: _count(db) == 1, proc, "the end of the first trial")
        time.sleep(3.0)
        assert _count(db) == 1 and _goal_lines(launch).count("started") == 1, _goal_lines(launch)
        operator("--resume")
        _wait(lambda: _goal_lines(launch).count("started") == 2, proc, "the second trial")
        os.write(terminal, b"p\n")  # in trial 2, typed in the terminal
        _wait(lambda: said("campaign paused: requested in the terminal") == 1, proc, "the typed pause")
        _wait(lambda: _count(db) == 2, proc, "the end of the second trial")
        time.sleep(3.0)
        assert _count(db) == 2 and _goal_lines(launch).count("started") == 2, _goal_lines(launch)
        os.write(terminal, b"r\n")
        assert proc.wait(timeout=300) == 0, log.read_text()
    except BaseException:
        sys.stderr.write(f"\n----- the campaign -----\n{log.read_text(errors='replace')}\n")
        raise
    finally:
        if proc is not None and proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        os.close(terminal)
        os.close(tty)
        launch.stop()
        launch.close()
    assert _count(db) == 3 and _count(db, "faults") == 0
    assert said("campaign resumed") == 3


@pytest.mark.slow  # real nodes over DDS, started by ros2 launch, and a real browser
@pytest.mark.timeout(900)
def test_a_namespaced_campaign_on_lbr_fri_ros2_stack_shows_its_live_page(
    tmp_path: Path, launch_env: dict[str, str], lbr_fri_idl_env: dict[str, str]
) -> None:
    from browser import Browser
    from PIL import Image
    from test_viewer import free_port, robot_pixels

    env = dict(launch_env)  # the launch tools and the test's lbr_fri_idl
    for key, value in lbr_fri_idl_env.items():
        env[key] = os.pathsep.join([value.split(os.pathsep)[0], *filter(None, [env.get(key)])])
    profile = campaign_profile(tmp_path, "lbr_fri_ros2_stack")
    launch = _sim_launch(profile, env, "sim_launch_lbr", "namespace:=/robot1")
    out = tmp_path / "lbr"
    port = free_port()
    campaign = None
    browser = None
    try:
        launch.wait_for_output(r"commanding: x0 set to the measured TCP pose", timeout=180.0)
        # the nodes are in /robot1: a campaign in the root namespace finds no robot
        argv = _campaign(out, profile, "--view", "--view-port", str(port))
        argv[argv.index("--limit") + 1] = "2"
        root = subprocess.run(argv, cwd=REPO_ROOT, env=dict(os.environ, **env), capture_output=True,
                              text=True, timeout=120)
        assert root.returncode == 2 and "no robot answering within" in root.stderr, root.stderr
        campaign = RosProcess([*argv, "--namespace", "robot1"], env, REPO_ROOT, "campaign_lbr")
        url = campaign.wait_for_output(r"campaign page: (http://\S+)", timeout=120.0).group(1)
        assert url == f"http://127.0.0.1:{port}"
        browser = Browser()
        browser.open(url)

        def page_text() -> str:
            reply = browser.call("Runtime.evaluate", expression="document.body.innerText")  # type: ignore[union-attr]
            return str(reply["result"]["value"])

        # the trial in progress in 3-D, then the campaign panel with the first stored trial in its bars
        img = browser.screenshot_until(lambda im: robot_pixels(im) > 3000 and "cell" in page_text(),
                                       attempts=60)
        Image.fromarray(img).save(tmp_path / "live_page.png")
        assert robot_pixels(img) > 3000, f"robot not visible (screenshot {tmp_path / 'live_page.png'})"
        browser.screenshot_until(lambda _im: "1 stored" in page_text(), attempts=120)
        text = page_text()
        assert "k_x" in text and "damp_r" in text and "ref" in text, text  # the square's reference
        assert campaign.popen.wait(timeout=300) == 0, campaign.output()
    finally:
        if browser is not None:
            browser.close()
        if campaign is not None:
            campaign.close()
        launch.stop()
        launch.close()
    assert _count(out / "campaign.sqlite") == 2


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--backend", "ros", "--workers", "2"], "one trial at a time"),
        (["--backend", "ros", "--robot-profile", "no_such_robot"], "no_such_robot"),
        (["--backend", "ros", "--sequence", "algorithm1"], "runs the protocol"),
        (["--robot-profile", "kuka_drivers"], "only with --backend ros"),
        (["--backend", "ros", "--robot-profile", "kuka_drivers"],
         "its limits would stop the protocol sequence's motions or hold them back (a stopped trial is stored "
         "as a fault, not as an outcome): limits.max_path_deviation caps [0.2, 0.2, 0.2, 0.5, 0.5, 0.5] at "
         "[0.03, 0.03, 0.03, 0.3, 0.3, 0.3]; limits.max_cartesian_velocity caps 0.5 at 0.1"),
        (["--backend", "ros", "--bags", "BAGS"], "trial_recorder"),
        (["--backend", "ros", "--set", "insert_start=commanded"], "--set insert_start: 'commanded' cannot"),
        (["--backend", "ros", "--namespace", "9robot"], "--namespace: '9robot' is not a ROS namespace"),
        (["--namespace", "/robot1"], "--namespace: only with --backend ros"),
        (["--view"], "--view: only with --backend ros"),
    ],
)
def test_bad_robot_campaign_input_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    argv = ["campaign", "--shape", "square", "--out", str(tmp_path / "c"),
            *[str(tmp_path / "b") if a == "BAGS" else a for a in args]]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "c" / "campaign.sqlite").exists()


@pytest.mark.timeout(120)
def test_no_robot_answering_and_no_campaign_to_pause(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t0 = time.monotonic()
    assert main(["campaign", "--shape", "square", "--backend", "ros", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "no robot answering within 10 s" in err and "/eda/assemble" in err, err
    assert time.monotonic() - t0 < 60.0
    con = sqlite3.connect(tmp_path / "c" / "campaign.sqlite")
    try:
        assert con.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 0  # nothing stored
    finally:
        con.close()
    assert main(["campaign", "--pause"]) == 2
    assert "no campaign is running" in capsys.readouterr().err


def test_a_key_gives_the_same_z_on_the_robot_as_in_simulation() -> None:
    """The robot's goal carries the job every backend runs: the sequencer rebuilds its overrides exactly."""
    from eda_ros.campaign.job import make_job
    from eda_ros.campaign.ros_backend import goal_overrides
    from eda_ros.commands.campaign import ROBOT_LIFT_DISTANCE, effective_config
    from eda_ros.learn.pool import Pool
    from eda_ros.nodes.primitive_sequencer import overrides_from_goal

    # what eda-ros campaign --backend ros builds
    lift = {"lift_distance": ROBOT_LIFT_DISTANCE}
    cfg = effective_config(CampaignConfig.from_yaml(), lift, None, "protocol")
    pool = Pool.of_grid(cfg)
    base = dict(cfg.overrides)
    for key in cfg.keys(50):
        job = make_job(cfg, "square", base, *key, None, pool.z(key))
        z = cfg.sample(*key)[0]
        assert job.overrides["align_stiffness"] == [z[n] for n in ("k_x", "k_y", "k_z", "k_A", "k_B", "k_C")]
        rebuilt = overrides_from_goal(*goal_overrides(job.overrides, "protocol"), sequence="protocol")
        # the text values (insert_start) are the sequencer's configured ones, which the goal leaves out
        assert rebuilt == {k: v for k, v in job.overrides.items() if not isinstance(v, str)}, key
