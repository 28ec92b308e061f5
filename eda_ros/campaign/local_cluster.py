"""A Ray cluster of several nodes on this machine: ``ray start --head`` and ``ray start --address``, each
node in its own process group with ``--num-cpus`` CPUs, free ports, a private temporary directory and
its own authentication token. For trying and testing the Ray backend beyond one node (a node can be
killed like a lost machine) without a second machine.

The driver joins with :attr:`LocalCluster.env` (it holds the token path) and ``--ray-address
ADDRESS``. Every process the cluster starts is ended by its pid on :meth:`LocalCluster.close` (also
when a ``with`` block raises); never ``ray stop``, which ends every Ray process of the machine,
other users' included. Each node runs below a reaper process (:func:`reap`, this module run as a
script) that ends the node when the cluster's process dies, even by SIGKILL. Linux only.
"""

from __future__ import annotations

import ctypes
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from eda_ros.processes import alive, descendants, die_with_parent

PR_SET_CHILD_SUBREAPER = 36  # prctl option (linux/prctl.h): orphans below this process become its children
_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])  # the eda_ros this module was imported from

# the ray command of this interpreter's environment (a venv need not be activated)
RAY = str(Path(sys.executable).with_name("ray")) if Path(sys.executable).with_name("ray").exists() else "ray"
STARTED = "Ray runtime started"  # what ``ray start`` prints once its node is up
START_ATTEMPTS = 3  # Ray gives a node 30 s to register, too short when the machine is very busy
# the ports a node opens besides Ray's worker port range (each node needs its own on one machine)
NODE_PORTS = (
    "node-manager-port",
    "object-manager-port",
    "dashboard-agent-listen-port",
    "dashboard-agent-grpc-port",
    "runtime-env-agent-port",
    "metrics-export-port",
)


def free_port() -> int:
    """A TCP port nobody listens on now (the OS's choice)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LocalCluster:
    """Start with :meth:`start_head`, add nodes with :meth:`add_node`, kill one with :meth:`kill_node`."""

    def __init__(self, cpus_per_node: int = 1, timeout_s: float = 180.0) -> None:
        if cpus_per_node < 1:
            raise ValueError(f"cpus_per_node: must be >= 1, got {cpus_per_node}")
        self.cpus_per_node = cpus_per_node
        self.timeout_s = timeout_s
        # short: Ray's unix socket paths under it must stay below 108 characters
        self.tmp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))
        token = self.tmp / "auth_token"
        token.write_text(secrets.token_hex(32))
        token.chmod(0o600)
        self.env = {
            **os.environ,
            "RAY_AUTH_TOKEN_PATH": str(token),
            "RAY_USAGE_STATS_ENABLED": "0",
        }
        self.address: str | None = None
        self.nodes: list[subprocess.Popen[bytes]] = []
        self._pids: set[int] = set()  # every process seen below a node

    def _start(self, name: str, args: Callable[[], list[str]]) -> subprocess.Popen[bytes]:
        """Start a node (``args()``: its own options, drawn again for a second attempt); a node that
        does not come up (Ray's start-up times out on a heavily loaded machine) is killed and started
        again on fresh ports, START_ATTEMPTS times in all."""
        for attempt in range(1, START_ATTEMPTS + 1):
            try:
                return self._start_once(f"{name}-{attempt}", args())
            except RuntimeError as exc:
                if attempt == START_ATTEMPTS:
                    raise
                sys.stderr.write(f"LocalCluster: {exc}; starting it again\n")
        raise AssertionError("unreachable")

    def _start_once(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        log = self.tmp / f"{name}.log"
        ports = [f"--{p}={free_port()}" for p in NODE_PORTS]
        cmd = [RAY, "start", *args, *ports, f"--num-cpus={self.cpus_per_node}", "--disable-usage-stats"]
        # under a reaper that ends the node when this process dies, even by SIGKILL
        reaper = [sys.executable, "-m", "eda_ros.campaign.local_cluster", str(os.getpid())]
        path = os.pathsep.join(filter(None, [_PACKAGE_ROOT, os.environ.get("PYTHONPATH")]))
        with open(log, "wb") as f:
            proc = subprocess.Popen(
                [*reaper, *cmd, "--block"],
                env={**self.env, "PYTHONPATH": path},
                stdout=f,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.nodes.append(proc)
        t0 = time.monotonic()
        while STARTED not in log.read_text(errors="replace"):
            if proc.poll() is not None or time.monotonic() - t0 > self.timeout_s:
                tail = log.read_text(errors="replace")[-2000:]
                self.kill_node(proc)
                raise RuntimeError(f"ray start ({name}) did not come up: {tail}")
            time.sleep(0.2)
        return proc

    def start_head(self) -> str:
        """Start the head node; its address (host:port)."""
        ports: list[int] = []

        def args() -> list[str]:
            ports.append(free_port())
            return ["--head", f"--port={ports[-1]}", f"--temp-dir={self.tmp}", "--include-dashboard=false"]

        self._start("head", args)
        self.address = f"127.0.0.1:{ports[-1]}"
        return self.address

    def add_node(self) -> subprocess.Popen[bytes]:
        """Join one more node; its process (the reaper of its ``ray start --block``)."""
        if self.address is None:
            raise RuntimeError("start_head first")
        address = self.address
        return self._start(f"node{len(self.nodes)}", lambda: [f"--address={address}"])

    def kill_node(self, proc: subprocess.Popen[bytes]) -> int:
        """SIGKILL the node's processes at once (its group and every process below it), as if its
        machine died; how many processes were killed (0 if it was killed before)."""
        if proc.returncode is not None:  # reaped: its pid may belong to someone else by now
            return 0
        pids = descendants(proc.pid)  # Ray's workers start their own sessions: not in the group
        self._pids.update(pids)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        killed = 0
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
                killed += 1
            except ProcessLookupError:
                pass
        proc.wait()
        return killed

    def close(self) -> None:
        """Kill every node (the head last), wait for them, remove the temporary directory."""
        for proc in reversed(self.nodes):
            self.kill_node(proc)
        t0 = time.monotonic()
        while any(alive(p) for p in self._pids) and time.monotonic() - t0 < 10:
            time.sleep(0.1)
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> LocalCluster:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def _end_below(code: int) -> None:
    """SIGKILL every process below this one, then exit with ``code``."""
    for pid in descendants(os.getpid())[1:]:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    os._exit(code)


def reap(owner: int, cmd: list[str]) -> None:
    """Run ``cmd`` (a node's ``ray start --block``) below this process, a child subreaper, and end
    everything below it when ``cmd`` exits, or when ``owner`` (the cluster's process, this one's parent)
    dies: the kernel then sends SIGTERM. Without it a killed owner leaves the nodes running (``ray
    start`` of a joined node ignores SIGTERM)."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1)
    signal.signal(signal.SIGTERM, lambda *_: _end_below(128 + signal.SIGTERM))
    die_with_parent(signal.SIGTERM)
    if os.getppid() != owner:  # the owner died before prctl took effect
        _end_below(1)
    child = subprocess.Popen(cmd)
    _end_below(child.wait())


if __name__ == "__main__":
    reap(int(sys.argv[1]), sys.argv[2:])
