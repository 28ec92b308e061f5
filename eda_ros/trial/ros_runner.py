"""``eda-ros trial --ros``: the same trial with the real nodes as separate processes over DDS.

Starts ``sim_bridge`` and ``impedance_controller`` in lockstep and ``primitive_sequencer`` on a private
ROS_DOMAIN_ID, sends the ``/eda/assemble`` goal and waits for its result.
"""

from __future__ import annotations

import dataclasses
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from eda_ros.processes import die_with_parent
from eda_ros.robot_profile import load_profile
from eda_ros.trial.runner import TrialResult, TrialSpec

NODES = {
    "sim_bridge": "sim_bridge.node",
    "impedance_controller": "eda_ros.nodes.impedance_controller",
    "primitive_sequencer": "eda_ros.nodes.primitive_sequencer",
}


def _start(module: str, params: dict[str, Any], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    """A node in its own session (a terminal's Ctrl-C reaches only this driver, which stops it), ended by
    the kernel with SIGTERM if this driver dies without stopping it."""
    argv = [sys.executable, "-m", module, "--ros-args"]
    for key, value in params.items():
        argv += ["-p", f"{key}:={value}"]
    handle = open(log, "wb")  # noqa: SIM115 (closed with the process)
    return subprocess.Popen(
        argv,
        stdout=handle,
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,
        preexec_fn=lambda: die_with_parent(signal.SIGTERM),
    )


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    deadline = time.monotonic() + 10.0
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def free_domain_id(rng: random.Random, probe_seconds: float = 1.0, tries: int = 8) -> int:
    """A ROS_DOMAIN_ID in 1..229 on which no node is seen for ``probe_seconds`` (other trials, test runs)."""
    import rclpy
    from rclpy.context import Context

    for _ in range(tries):
        domain = rng.randrange(1, 230)
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            probe = rclpy.create_node("eda_ros_domain_probe", context=ctx)
            end = time.monotonic() + probe_seconds
            busy = False
            while time.monotonic() < end and not busy:
                time.sleep(0.1)
                busy = len(probe.get_node_names_and_namespaces()) > 1
            probe.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)
        if not busy:
            return domain
    raise RuntimeError(f"--ros: no free ROS_DOMAIN_ID found in {tries} tries")


def run_ros_trial(
    spec: TrialSpec, timeout: float = 600.0, domain_id: int | None = None, robot_profile: str = "sim"
) -> TrialResult:
    """Run ``spec`` over DDS; the same :class:`TrialResult` as the in-process trial, ``runner`` "ros".

    ``robot_profile``: the robot stack whose interfaces ``sim_bridge`` and ``impedance_controller`` speak
    (:mod:`eda_ros.robot_profile`; ValueError naming the field for a bad one)."""
    params = spec.validate().values
    profile = load_profile(robot_profile)
    domain = (
        domain_id if domain_id is not None else random.Random(os.getpid() ^ time.time_ns()).randrange(1, 230)
    )
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1"
    )
    logs = Path(tempfile.mkdtemp(prefix="eda_ros_trial_"))
    wall0 = time.perf_counter()
    procs: list[subprocess.Popen[bytes]] = []
    try:
        result = _run(spec, params, domain, env, logs, wall0, timeout, procs, robot_profile)
        return dataclasses.replace(result, robot_profile=profile.name)
    finally:
        _stop(procs)  # also after Ctrl-C, a timeout or a node that failed


def _run(
    spec: TrialSpec,
    params: dict[str, Any],
    domain: int,
    env: dict[str, str],
    logs: Path,
    wall0: float,
    timeout: float,
    procs: list[subprocess.Popen[bytes]],
    robot_profile: str,
) -> TrialResult:
    """Start the nodes into ``procs``, run the goal on a private rclpy context, return the result."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64

    from eda_ros_msgs.action import Assemble

    procs += [
        _start(
            NODES["sim_bridge"],
            {
                "mode": "lockstep",
                "workpiece": spec.shape,
                "hole_dx": spec.hole_dx,
                "hole_dy": spec.hole_dy,
                "hole_yaw": spec.hole_yaw,
                "seed": spec.seed,
                "robot_profile": robot_profile,
            },
            env,
            logs / "sim_bridge.log",
        ),
        _start(
            NODES["impedance_controller"],
            {"mode": "lockstep", "robot_profile": robot_profile},
            env,
            logs / "impedance_controller.log",
        ),
        _start(NODES["primitive_sequencer"], {"shape": spec.shape}, env, logs / "primitive_sequencer.log"),
    ]
    # our own context on the trial's domain, without rclpy's signal handlers: Ctrl-C is a
    # KeyboardInterrupt here, and the caller's finally stops the nodes
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("eda_ros_trial_client", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    depth = [float("nan")]

    def on_depth(msg: Float64) -> None:
        depth[0] = msg.data

    node.create_subscription(Float64, "/sim/insertion_depth", on_depth, 10)
    client = ActionClient(node, Assemble, "eda/assemble")
    try:
        deadline = time.monotonic() + timeout

        def spin_until(cond: Any, what: str) -> None:
            while not cond():
                if time.monotonic() > deadline:
                    raise TimeoutError(f"--ros: timed out waiting for {what} (logs in {logs})")
                for p, name in zip(procs, NODES, strict=True):
                    if p.poll() is not None:
                        raise RuntimeError(
                            f"--ros: {name} exited with {p.returncode} (log: {logs / (name + '.log')})"
                        )
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: client.server_is_ready(), "the /eda/assemble action server")
        keys, values = [], []
        for key, value in spec.overrides.items():
            if isinstance(value, list):
                keys += [f"{key}[{i}]" for i in range(len(value))]
                values += [float(v) for v in value]
            else:
                keys.append(key)
                values.append(float(value))
        goal_future = client.send_goal_async(Assemble.Goal(override_keys=keys, override_values=values))
        spin_until(goal_future.done, "the goal to be accepted")
        handle = goal_future.result()
        if handle is None or not handle.accepted:
            raise RuntimeError(
                f"--ros: /eda/assemble rejected the goal (log: {logs / 'primitive_sequencer.log'})"
            )
        result_future = handle.get_result_async()
        spin_until(result_future.done, "the trial result")
        res = result_future.result().result
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    return TrialResult(
        fault=res.reason if res.faulted else "",
        success=bool(res.success),
        partial_success=bool(res.partial_success),
        reason=res.reason,
        sim_time_s=round(res.duration, 4),
        wall_time_s=round(time.perf_counter() - wall0, 3),
        final_depth_mm=round(1e3 * res.final_depth, 3),
        true_depth_mm=round(1e3 * depth[0], 3),
        max_force_n=round(res.max_force, 3),
        max_penetration_mm=None,
        shape=spec.shape,
        hole_offset_mm=(1e3 * spec.hole_dx, 1e3 * spec.hole_dy),
        hole_yaw_deg=math.degrees(spec.hole_yaw),
        seed=spec.seed,
        parameters=params,
        timeline=[
            (round(t, 4), state) for t, state in zip(res.timeline_times, res.timeline_states, strict=True)
        ],
        sequence=spec.sequence,
        runner="ros",
        ros_domain_id=domain,
        logs=str(logs),
    )
