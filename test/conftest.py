"""Shared pytest setup of eda_ros.

* Every pytest process (the single process, or each pytest-xdist worker) gets its own ROS_DOMAIN_ID,
  so that concurrent workers and concurrent pytest runs on one machine do not see each other's
  nodes. DDS discovery is restricted to localhost.
* ``ros_process`` starts a Python program (a real node) in a subprocess and tears it down cleanly
  (SIGINT, then SIGKILL) at the end of the test.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
TEST_DIR = Path(__file__).resolve().parent
IDL_SOURCE = REPO_ROOT / "test" / "interfaces" / "lbr_fri_idl"
IDL_BUILD = REPO_ROOT / "build" / "test_lbr_fri_idl"

# Fast DDS maps domain ids to UDP ports; 0..232 is the valid range.
_MAX_DOMAIN_ID = 232
_BASE_ENV = "EDA_ROS_TEST_DOMAIN_BASE"


def _worker_index() -> int:
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # "gw0", "gw1", ... or unset
    match = re.fullmatch(r"gw(\d+)", worker)
    return int(match.group(1)) if match else 0


def _assign_domain_id() -> int:
    # The controller process (or the only process) picks a base from its pid and hands it to the
    # xdist workers through the environment; the workers add their index. A different pytest run
    # has a different pid, hence (most likely) a different base.
    if _BASE_ENV not in os.environ:
        os.environ[_BASE_ENV] = str(os.getpid() % (_MAX_DOMAIN_ID + 1))
    base = int(os.environ[_BASE_ENV])
    return (base + 1 + _worker_index()) % (_MAX_DOMAIN_ID + 1)


def pytest_configure(config: pytest.Config) -> None:
    os.environ["ROS_DOMAIN_ID"] = str(_assign_domain_id())
    # keep DDS traffic on the loopback interface (Jazzy replacement of ROS_LOCALHOST_ONLY)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    # children import eda_ros / sim_bridge from this tree and helpers from test/
    extra = [str(REPO_ROOT), str(TEST_DIR)]
    old = os.environ.get("PYTHONPATH", "")
    os.environ["PYTHONPATH"] = os.pathsep.join(extra + ([old] if old else []))


def pytest_report_header(config: pytest.Config) -> str:
    return f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} (per worker)"


class RosProcess:
    """A Python subprocess (typically a ROS node) whose output goes to a log file."""

    def __init__(self, argv: Sequence[str], env: dict[str, str] | None, cwd: Path, name: str) -> None:
        self.name = name
        self.argv = list(argv)
        self._log = tempfile.NamedTemporaryFile(  # noqa: SIM115 (closed in close())
            prefix=f"eda_ros_{name}_", suffix=".log", delete=False
        )
        self.log_path = Path(self._log.name)
        full_env = dict(os.environ)
        full_env["PYTHONUNBUFFERED"] = "1"
        if env:
            full_env.update(env)
        self.popen = subprocess.Popen(
            self.argv,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=full_env,
            cwd=str(cwd),
            start_new_session=True,  # its own process group: Ctrl-C of pytest does not hit it twice
        )

    @property
    def pid(self) -> int:
        return self.popen.pid

    def output(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def running(self) -> bool:
        return self.popen.poll() is None

    def wait_for_output(self, pattern: str, timeout: float = 30.0) -> re.Match[str]:
        """Wait until ``pattern`` (a regex) appears in the output; fail with the output otherwise."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while True:
            match = regex.search(self.output())
            if match:
                return match
            if not self.running():
                raise AssertionError(
                    f"{self.name} exited with {self.popen.returncode} before printing {pattern!r}:\n"
                    + self.output()
                )
            if time.monotonic() > deadline:
                raise AssertionError(f"{self.name}: no {pattern!r} within {timeout} s:\n" + self.output())
            time.sleep(0.05)

    def stop(self, sigint_timeout: float = 10.0) -> int:
        """SIGINT, wait up to ``sigint_timeout``, then SIGKILL the process group. Returns the exit code."""
        if self.running():
            try:
                os.killpg(self.popen.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            try:
                self.popen.wait(timeout=sigint_timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(self.popen.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.popen.wait(timeout=10.0)
        else:
            # the leader is gone; clean up anything it left in its group
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        return self.popen.returncode

    def close(self) -> None:
        """Stop the process and delete its log file."""
        self.stop()
        self._log.close()
        try:
            self.log_path.unlink()
        except OSError:
            pass


@pytest.fixture
def ros_process(request: pytest.FixtureRequest) -> Iterator[Callable[..., RosProcess]]:
    """Factory: ``ros_process(["-m", "pkg.module", ...])`` or ``ros_process([script, ...])``.

    Runs ``sys.executable <args>`` with this test process' environment (ROS_DOMAIN_ID included) plus
    ``env``. Every started process is stopped (SIGINT, then SIGKILL) when the test ends; if the test
    failed, its output is printed.
    """
    started: list[RosProcess] = []

    def start(
        args: Sequence[str | os.PathLike[str]],
        *,
        env: dict[str, str] | None = None,
        name: str | None = None,
        cwd: Path = REPO_ROOT,
    ) -> RosProcess:
        argv = [sys.executable, *[os.fspath(a) for a in args]]
        proc = RosProcess(argv, env, cwd, name or Path(os.fspath(args[-1])).stem)
        started.append(proc)
        return proc

    yield start

    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    for proc in reversed(started):
        code = proc.stop()
        if failed:
            sys.stderr.write(f"\n----- output of {proc.name} (exit {code}) -----\n{proc.output()}\n")
        proc.close()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()
    setattr(item, "rep_" + report.when, report)


def _lbr_fri_idl_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(IDL_SOURCE.rglob("*")):
        if path.is_file():
            h.update(str(path.relative_to(IDL_SOURCE)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="session")
def lbr_fri_idl_env() -> dict[str, str]:
    """Build the test-only lbr_fri_idl into build/test_lbr_fri_idl (once per source version; ~30 s) and
    return the environment that makes it importable in a node process."""
    install = IDL_BUILD / "install"
    IDL_BUILD.mkdir(parents=True, exist_ok=True)
    stamp = IDL_BUILD / "source.sha256"
    with open(IDL_BUILD / ".lock", "w") as lock:  # xdist workers build it once
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not stamp.is_file() or stamp.read_text() != _lbr_fri_idl_hash():
            env = dict(os.environ, CMAKE_PREFIX_PATH=sys.prefix)
            bin_dir = Path(sys.executable).parent
            cmd = [str(bin_dir / "colcon"), "--log-base", str(IDL_BUILD / "log"), "build", "--base-paths",
                   str(IDL_SOURCE), "--merge-install", "--install-base", str(install), "--build-base",
                   str(IDL_BUILD / "build"), "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}",
                   "-DBUILD_TESTING=OFF"]
            done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
            assert done.returncode == 0, f"building the test lbr_fri_idl failed:\n{done.stdout[-5000:]}"
            stamp.write_text(_lbr_fri_idl_hash())

    def prepend(var: str, path: Path) -> str:
        return os.pathsep.join([str(path), *filter(None, [os.environ.get(var)])])

    return {
        "AMENT_PREFIX_PATH": prepend("AMENT_PREFIX_PATH", install),
        "PYTHONPATH": prepend("PYTHONPATH", install / "lib" / "python3.11" / "site-packages"),
        "LD_LIBRARY_PATH": prepend("LD_LIBRARY_PATH", install / "lib"),
    }



def campaign_profile(directory: Path, name: str) -> Path:
    """What ``eda-ros campaign --robot-profile NAME --write-profile PATH`` writes: the shipped robot
    profile ``name`` with the protocol's limits (docs/robot_campaign.md), in ``directory``."""
    import dataclasses

    from eda_ros.robot_profile import raised_profile_text
    from eda_ros.sequencer import controller_config

    path = directory / f"robot_profile_{name}_campaign.yaml"
    path.write_text(raised_profile_text(name, dataclasses.asdict(controller_config("protocol"))))
    return path
