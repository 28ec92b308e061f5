"""Benchmark: the closed loop sim_bridge <-> impedance_controller over DDS, as separate processes.

Run: python bench/ros_loop.py [--seconds 20] [--lockstep-seconds 10]

1. the pair alone: both nodes in ``mode:=realtime`` (sim paced at 1 kHz by the wall clock, controller
   1 kHz thread) and nothing else for ``--seconds``; each node logs its own loop on exit
   (:class:`eda_ros.core.realtime.PeriodStats`): the controller the periods between its torque
   commands (p50 / p99 / max, share > 1.2 ms, commands / (span x 1 kHz)), the sim its step periods and
   the share of its commanded steps that had a fresh command. This is the deployment the goals are for.
2. with the probe: the same pair, and a probe node in this process that subscribes
   ``/eda/joint_torque_command`` and ``/joint_states`` and records each message's publisher timestamp
   (DDS source timestamp, system clock) for ``--seconds``:
   - commands delivered = torque commands seen / (seconds x 1 kHz);
   - sim steps with a fresh command = share of consecutive joint-state intervals (one physics step each)
     in which at least one torque command was published;
   - p50 / p99 / max period between consecutive torque commands (publisher clock, so the probe's own
     scheduling does not enter), and the delivery delay publisher -> probe;
   - gaps in the sim-time stamps of /joint_states (> 1 ms: physics skipped ahead);
   - CPU of each node: utime + stime from /proc/<pid>/stat over the window, in % of one core;
   - the sim's own counters from its exit log (steps, drop-outs, overruns).
   The probe is a third busy Python process on the machine (its CPU is printed).
3. lockstep: both in ``mode:=lockstep``; the ceiling is sim-time advance / wall time over
   ``--lockstep-seconds`` (one physics step per command round trip across the processes).

/joint_states is best-effort, so the probe's joint-state count is a lower bound. The machine may be
shared: the load average is printed with the figures. Goals (issue): >= 99 % of cycles, p99 period
<= 1.2 ms.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
RATE_HZ = 1000.0


def _setup_env() -> dict[str, str]:
    """A ROS domain of its own (unless ROS_DOMAIN_ID is set), discovery on localhost only."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


class Node:
    """A node subprocess in its own process group, output in a temporary log file."""

    def __init__(self, module: str, mode: str, env: dict[str, str]) -> None:
        self.name = module.rsplit(".", 1)[-1]
        self.log = tempfile.NamedTemporaryFile(prefix=f"ros_loop_{self.name}_", suffix=".log", delete=False)  # noqa: SIM115
        self.popen = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", "-p", f"mode:={mode}"],
            stdin=subprocess.DEVNULL, stdout=self.log, stderr=subprocess.STDOUT, env=env,
            cwd=str(REPO_ROOT), start_new_session=True,
        )

    def output(self) -> str:
        return Path(self.log.name).read_text(encoding="utf-8", errors="replace")

    def wait_for(self, pattern: str, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while not re.search(pattern, self.output()):
            if self.popen.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{self.name}: no {pattern!r}:\n{self.output()}")
            time.sleep(0.05)

    def cpu_seconds(self) -> float:
        """utime + stime of the process [s]."""
        fields = Path(f"/proc/{self.popen.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def stop(self) -> str:
        if self.popen.poll() is None:
            os.killpg(self.popen.pid, signal.SIGINT)
            try:
                self.popen.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(timeout=10.0)
        out = self.output()
        self.log.close()
        os.unlink(self.log.name)
        return out


class Probe:
    """Records publisher timestamps of torque commands and joint states, and joint-state sim stamps."""

    def __init__(self) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node as RosNode
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        self.node = RosNode("ros_loop_bench_probe")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.recording = False
        self.cmd_src: list[int] = []
        self.cmd_rcv: list[int] = []
        self.js_src: list[int] = []
        self.js_stamp: list[float] = []
        self.last_stamp = -1.0
        self.n_cmd_total = 0
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Float64MultiArray, "/eda/joint_torque_command", self._on_cmd,  # type: ignore[arg-type]
                                      reliable)
        self.node.create_subscription(JointState, "/joint_states", self._on_js,  # type: ignore[arg-type]
                                      qos_profile_sensor_data)

    def _on_cmd(self, msg: Any, info: Any) -> None:
        self.n_cmd_total += 1
        if self.recording:
            self.cmd_src.append(int(info["source_timestamp"]))
            self.cmd_rcv.append(int(info["received_timestamp"]))

    def _on_js(self, msg: Any, info: Any) -> None:
        self.last_stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if self.recording:
            self.js_src.append(int(info["source_timestamp"]))
            self.js_stamp.append(self.last_stamp)

    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not cond():
            self.executor.spin_once(timeout_sec=0.01)
        return cond()

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _cpu_self() -> float:
    t = os.times()
    return t.user + t.system


def start_pair(mode: str, env: dict[str, str], probe: bool = True) -> tuple[Node, Node, Probe | None]:
    """sim_bridge and impedance_controller in ``mode`` (and a probe); returns once the controller commands."""
    sim = Node("sim_bridge.node", mode, env)
    ctrl = Node("eda_ros.nodes.impedance_controller", mode, env)
    prb = Probe() if probe else None
    try:
        sim.wait_for(f"ready: mode {mode}")
        ctrl.wait_for("commanding")
    except BaseException:
        if prb is not None:
            prb.close()
        ctrl.stop()
        sim.stop()
        raise
    return sim, ctrl, prb


LOOP_RE = (r"(\d+) cycles, last (\d+) periods over ([\d.]+) s: p50 / p99 / max ([\d.]+) / ([\d.]+) / "
           r"([\d.]+) ms, ([\d.]+) % > 1.2 x")
SIM_RE = (r"stopped: (\d+) steps, (\d+) rejected commands, (\d+) clamped steps, (\d+) drop-outs, "
          r"(\d+) overruns, (\d+) of (\d+) commanded steps with a fresh command")


def pair_alone(seconds: float, env: dict[str, str]) -> dict[str, Any]:
    """The two nodes and nothing else: each reports its own loop on exit (no probe taking a core)."""
    sim, ctrl, _ = start_pair("realtime", env, probe=False)
    try:
        cpu0 = (sim.cpu_seconds(), ctrl.cpu_seconds())
        w0 = time.monotonic()
        time.sleep(seconds)
        wall = time.monotonic() - w0
        cpu1 = (sim.cpu_seconds(), ctrl.cpu_seconds())
    finally:
        ctrl_out = ctrl.stop()
        sim_out = sim.stop()
    loop = re.search("control loop stopped: " + LOOP_RE, ctrl_out)
    physics = re.search("physics loop: " + LOOP_RE, sim_out)
    stopped = re.search(SIM_RE, sim_out)
    if loop is None or physics is None or stopped is None:
        raise RuntimeError(f"no loop statistics in the logs:\n{ctrl_out}\n{sim_out}")
    n_cycles, span = int(loop.group(2)), float(loop.group(3))
    return {
        "wall": wall,
        "span": span,
        "n_cmd": int(loop.group(1)),
        "delivered": n_cycles / (span * RATE_HZ),
        "fresh": int(stopped.group(6)) / max(int(stopped.group(7)), 1),
        "p50": float(loop.group(4)),
        "p99": float(loop.group(5)),
        "max": float(loop.group(6)),
        "over_1_2": float(loop.group(7)) / 100.0,
        "sim_p99": float(physics.group(5)),
        "sim_max": float(physics.group(6)),
        "cpu_sim": (cpu1[0] - cpu0[0]) / wall,
        "cpu_ctrl": (cpu1[1] - cpu0[1]) / wall,
        "sim_log": stopped.group(0),
        "watchdog": "watchdog" in ctrl_out,
    }


def with_probe(seconds: float, env: dict[str, str]) -> dict[str, Any]:
    """The pair watched over DDS by the probe in this process (what a third subscriber sees and costs)."""
    sim, ctrl, probe = start_pair("realtime", env)
    assert probe is not None
    try:
        if not probe.spin_until(lambda: probe.n_cmd_total > 2000, 60.0):
            raise RuntimeError("no torque commands")
        probe.spin_for(1.0)  # warm-up
        cpu0 = (sim.cpu_seconds(), ctrl.cpu_seconds(), _cpu_self())
        w0 = time.monotonic()
        probe.recording = True
        probe.spin_for(seconds)
        probe.recording = False
        wall = time.monotonic() - w0
        cpu1 = (sim.cpu_seconds(), ctrl.cpu_seconds(), _cpu_self())
    finally:
        probe.close()
        ctrl_out = ctrl.stop()
        sim_out = sim.stop()
    cmd = np.sort(np.array(probe.cmd_src, dtype=np.int64))
    rcv = np.array(probe.cmd_rcv, dtype=np.int64) - np.array(probe.cmd_src, dtype=np.int64)
    js = np.sort(np.array(probe.js_src, dtype=np.int64))
    periods = np.diff(cmd) * 1e-6  # [ms]
    # one physics step between consecutive joint states: was a command published in that interval?
    counts = np.diff(np.searchsorted(cmd, js, side="right"))
    stamps = np.array(probe.js_stamp)
    gaps = np.diff(stamps)
    stopped = re.search(SIM_RE, sim_out)
    return {
        "wall": wall,
        "n_cmd": cmd.size,
        "delivered": cmd.size / (wall * RATE_HZ),
        "fresh": float(np.mean(counts >= 1)) if counts.size else float("nan"),
        "p50": float(np.percentile(periods, 50)),
        "p99": float(np.percentile(periods, 99)),
        "max": float(periods.max()),
        "over_1_2": float(np.mean(periods > 1.2)),
        "delay_p50": float(np.percentile(rcv, 50)) * 1e-6,
        "delay_p99": float(np.percentile(rcv, 99)) * 1e-6,
        "n_js": js.size,
        "sim_rate": (stamps[-1] - stamps[0]) / wall if stamps.size > 1 else float("nan"),
        "js_gaps": int(np.count_nonzero(gaps > 1.5e-3)),
        "js_gap_max": float(gaps.max()) * 1e3 if gaps.size else float("nan"),
        "cpu_sim": (cpu1[0] - cpu0[0]) / wall,
        "cpu_ctrl": (cpu1[1] - cpu0[1]) / wall,
        "cpu_probe": (cpu1[2] - cpu0[2]) / wall,
        "sim_log": stopped.group(0) if stopped else "(no stop line)",
        "watchdog": "watchdog" in ctrl_out,
    }


def lockstep(seconds: float, env: dict[str, str]) -> dict[str, Any]:
    sim, ctrl, probe = start_pair("lockstep", env)
    assert probe is not None
    try:
        if not probe.spin_until(lambda: probe.last_stamp > 0.5, 120.0):
            raise RuntimeError("the lockstep loop does not run")
        cpu0 = (sim.cpu_seconds(), ctrl.cpu_seconds())
        t0, w0 = probe.last_stamp, time.monotonic()
        probe.spin_for(seconds)
        t1, wall = probe.last_stamp, time.monotonic() - w0
        cpu1 = (sim.cpu_seconds(), ctrl.cpu_seconds())
    finally:
        probe.close()
        ctrl.stop()
        sim.stop()
    return {
        "wall": wall,
        "sim_seconds": t1 - t0,
        "steps_per_s": (t1 - t0) * RATE_HZ / wall,
        "rtf": (t1 - t0) / wall,
        "cpu_sim": (cpu1[0] - cpu0[0]) / wall,
        "cpu_ctrl": (cpu1[1] - cpu0[1]) / wall,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="realtime measurement window [s]")
    parser.add_argument("--lockstep-seconds", type=float, default=10.0, help="lockstep window [s]")
    args = parser.parse_args()
    env = _setup_env()
    import rclpy

    rclpy.init()
    try:
        load0 = os.getloadavg()
        alone = pair_alone(args.seconds, env)
        rt = with_probe(args.seconds, env)
        ls = lockstep(args.lockstep_seconds, env)
        load1 = os.getloadavg()
    finally:
        rclpy.try_shutdown()
    rows = [
        ("1. the pair alone (each node's own log)", f"{alone['wall']:.1f} s window", ""),
        ("commands published / expected (1 kHz)",
         f"{alone['delivered'] * 100:.2f} % ({alone['n_cmd']} commands, {alone['span']:.1f} s)",
         ">= 99 %"),
        ("sim steps with a fresh command", f"{alone['fresh'] * 100:.2f} %", ""),
        ("command period p50 / p99 / max",
         f"{alone['p50']:.3f} / {alone['p99']:.3f} / {alone['max']:.3f} ms", "p99 <= 1.2 ms"),
        ("command periods > 1.2 ms", f"{alone['over_1_2'] * 100:.2f} %", ""),
        ("physics step period p99 / max", f"{alone['sim_p99']:.3f} / {alone['sim_max']:.3f} ms", ""),
        ("CPU controller / sim (1 core = 100 %)",
         f"{alone['cpu_ctrl'] * 100:.0f} / {alone['cpu_sim'] * 100:.0f} %", ""),
        ("sim exit log", alone["sim_log"], ""),
        ("controller watchdog fired", "yes" if alone["watchdog"] else "no", "no"),
        ("2. with the probe (DDS timestamps)", f"{rt['wall']:.1f} s window, {rt['n_cmd']} torque commands",
         ""),
        ("commands delivered / expected (1 kHz)", f"{rt['delivered'] * 100:.2f} %", ">= 99 %"),
        ("sim steps with a fresh command", f"{rt['fresh'] * 100:.2f} %", ""),
        ("command period p50 / p99 / max", f"{rt['p50']:.3f} / {rt['p99']:.3f} / {rt['max']:.3f} ms",
         "p99 <= 1.2 ms"),
        ("command periods > 1.2 ms", f"{rt['over_1_2'] * 100:.2f} %", ""),
        ("delivery delay to probe p50 / p99", f"{rt['delay_p50']:.3f} / {rt['delay_p99']:.3f} ms", ""),
        ("sim clock rate (sim s / wall s)", f"{rt['sim_rate']:.4f}", "1.0"),
        ("joint-state stamp gaps > 1.5 ms / max gap",
         f"{rt['js_gaps']} / {rt['js_gap_max']:.1f} ms ({rt['n_js']} states seen)", ""),
        ("CPU controller / sim / probe (1 core = 100 %)",
         f"{rt['cpu_ctrl'] * 100:.0f} / {rt['cpu_sim'] * 100:.0f} / {rt['cpu_probe'] * 100:.0f} %", ""),
        ("sim exit log", rt["sim_log"], ""),
        ("controller watchdog fired", "yes" if rt["watchdog"] else "no", "no"),
        ("3. lockstep ceiling", f"{ls['steps_per_s']:.0f} steps/s = {ls['rtf']:.3f} x real time "
         f"({ls['sim_seconds']:.2f} sim s in {ls['wall']:.1f} s)", ""),
        ("lockstep CPU controller / sim",
         f"{ls['cpu_ctrl'] * 100:.0f} / {ls['cpu_sim'] * 100:.0f} %", ""),
        ("load average before / after", f"{load0[0]:.2f} / {load1[0]:.2f} (1 min), {os.cpu_count()} CPUs",
         ""),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'ros_loop':<{w0}}  {'measured':<{w1}}  goal")
    for name, value, goal in rows:
        print(f"{name:<{w0}}  {value:<{w1}}  {goal}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
