"""The ``impedance_controller`` watchdog over DDS: a realtime sim_bridge + controller pair in a ROS
domain of its own, whose bridge is killed.

A module of its own so that no other loop runs beside it: the lockstep pairs of
``test_controller_node.py`` step as fast as the two cores allow, and with them running the realtime
pair misses its deadlines.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import time

import pytest
import rclpy
from rclpy.context import Context
from sensor_msgs.msg import JointState
from test_controller_node import CTRL, JOINT_NAMES, SIM, Probe, start_node

from eda_ros.nodes.convert import seconds_to_stamp

pytestmark = pytest.mark.slow


def _other_domain() -> int:
    return (int(os.environ.get("ROS_DOMAIN_ID", "0")) + 117) % 233


def test_watchdog_stops_commanding_when_the_bridge_dies() -> None:
    domain = _other_domain()
    env = {"ROS_DOMAIN_ID": str(domain)}
    sim = start_node([*SIM, "mode:=realtime"], "sim_bridge_rt", env)
    # 30 ms instead of the 10 ms default: on a loaded 2-core machine the realtime bridge itself falls
    # 10-20 ms behind now and then, which would trip the default before the bridge is killed
    ctrl = start_node(
        [*CTRL, "mode:=realtime", "-p", "watchdog_timeout:=0.03"], "impedance_controller_rt", env
    )
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    probe = Probe(context, "controller_watchdog_probe")
    procs = [sim, ctrl]
    try:
        sim.wait_for_output("ready: mode realtime", timeout=90.0)
        ctrl.wait_for_output("commanding", timeout=90.0)
        assert probe.spin_until(lambda: probe.n_cmd > 2000, 60.0), "the realtime loop does not command"
        # both loop threads took rt_priority (default 80): SCHED_FIFO, or one warning saying why not
        for node in (ctrl, sim):
            took = r"loop thread: SCHED_FIFO priority 80|rt_priority: SCHED_FIFO priority 80 refused"
            assert re.search(took, node.output()), node.output()
        # a loaded machine may starve the executor for 10 ms and trip the watchdog: wait until it re-armed
        assert probe.spin_until(lambda: probe.states and not probe.states[-1].watchdog_tripped, 10.0), (
            "the watchdog stays tripped while the bridge runs"
        )
        n_before = len(probe.states)
        t_kill_ns = time.time_ns()
        os.killpg(sim.pid, signal.SIGKILL)
        sim.popen.wait(timeout=10.0)
        probe.spin_until(lambda: False, 1.5)
        assert ctrl.running(), "the controller died with the bridge"
        tripped = [s for s in probe.states[n_before:] if s.watchdog_tripped]
        assert tripped, "no controller_state reports watchdog_tripped"
        assert "watchdog" in tripped[-1].last_error
        js_last = max(probe.js_source_ns)
        cmd_last = max(probe.cmd_source_ns)
        after_kill = sum(1 for t in probe.cmd_source_ns if t > t_kill_ns)
        stop_latency = (cmd_last - js_last) * 1e-9
        sys.stderr.write(f"watchdog: last command {stop_latency * 1e3:.1f} ms after the last joint state; "
                         f"{after_kill} commands after SIGKILL\n")
        # publisher clocks: the controller stopped soon after the last joint state it got (30 ms watchdog;
        # a loaded machine delays the check by tens of ms, 95 ms seen); without the watchdog it would
        # command on at 1 kHz through the 1.5 s above
        assert stop_latency < 0.5, f"commanding went on {stop_latency * 1e3:.1f} ms"
        assert after_kill <= 500, f"{after_kill} torque commands after the bridge died"
        assert not probe.bad_cmds
        # realtime takes /joint_states serialized and parses it on the loop thread: a bad one is still
        # rejected, counted and reported, and commanding stays stopped
        before = probe.states[-1].rejected_inputs
        last_position, last_stamp = list(probe.js_position), probe.js_stamp  # the bridge's last state
        js = JointState(name=JOINT_NAMES, position=[0.0] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
        js.position[2] = float("nan")
        js.header.stamp = seconds_to_stamp(1e6)
        n_cmd = probe.n_cmd
        probe.pub_js.publish(js)
        assert probe.spin_until(lambda: probe.states[-1].rejected_inputs == before + 1, 10.0), (
            f"a NaN joint state in realtime: rejected_inputs {before} -> {probe.states[-1].rejected_inputs}"
        )
        assert "position" in probe.states[-1].last_error and probe.states[-1].watchdog_tripped
        assert probe.n_cmd == n_cmd, "a rejected joint state restarted commanding"
        # one good state is no steady stream (STEADY_TIMEOUTS watchdog timeouts without a gap): the
        # controller stays stopped instead of commanding until the watchdog trips again
        js.position = last_position
        js.header.stamp = seconds_to_stamp(last_stamp + 0.001)
        probe.pub_js.publish(js)
        probe.spin_until(lambda: False, 0.3)
        assert probe.n_cmd == n_cmd, f"{probe.n_cmd - n_cmd} commands on a single joint state"
        assert probe.states[-1].watchdog_tripped and probe.states[-1].rejected_inputs == before + 1
        # the bridge comes back: the controller re-arms from the measured pose
        n = probe.n_cmd
        sim = start_node([*SIM, "mode:=realtime"], "sim_bridge_rt2", env)
        procs.append(sim)
        sim.wait_for_output("ready: mode realtime", timeout=90.0)
        assert probe.spin_until(lambda: probe.n_cmd > n + 500, 60.0), "commanding did not resume"
        ctrl.wait_for_output("re-arming", timeout=10.0)
        assert probe.spin_until(lambda: not probe.states[-1].watchdog_tripped, 10.0)
        # on exit the loop reports its command periods; the time without the bridge is one of them
        assert ctrl.stop() == 0
        loop = re.search(r"control loop stopped: (\d+) cycles, last (\d+) periods over ([\d.]+) s: "
                         r"p50 / p99 / max ([\d.]+) / ([\d.]+) / ([\d.]+) ms", ctrl.output())
        assert loop, "no loop statistics in the controller's log"
        assert int(loop.group(1)) >= probe.n_cmd - 50, "the log counts fewer commands than were seen"
        assert 0.5 < float(loop.group(4)) < 2.0, "median period far from 1 ms"
        assert float(loop.group(6)) > 1000.0, "the watchdog gap (> 1.5 s) is missing from the periods"
    except BaseException:
        for p in procs:
            sys.stderr.write(f"\n----- output of {p.name} -----\n{p.output()}\n")
        raise
    finally:
        probe.close()
        rclpy.try_shutdown(context=context)
        for p in reversed(procs):
            p.close()
