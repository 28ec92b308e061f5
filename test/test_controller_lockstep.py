"""Lockstep ``impedance_controller`` over DDS, fed by a test-side node that plays the simulator.

A lockstep simulator re-publishes its state while it waits for a command. Each distinct state must be
answered with exactly one command: answering every re-publication would put a second command in flight,
and the simulator would then step twice per cycle on stale torques.
"""

from __future__ import annotations

from typing import Any

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from eda_ros.nodes.convert import seconds_to_stamp

pytestmark = pytest.mark.slow

CTRL = ["-m", "eda_ros.nodes.impedance_controller", "--ros-args", "-p", "mode:=lockstep"]
Q_HOME = [0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0]


def test_each_lockstep_state_is_answered_once(ros_process: Any) -> None:
    ctrl = ros_process(CTRL, name="impedance_controller")
    rclpy.init()
    node = Node("lockstep_test_sim")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    commands: list[Float64MultiArray] = []
    node.create_subscription(
        Float64MultiArray,
        "/eda/joint_torque_command",
        commands.append,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
    )
    pub = node.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)

    def publish(t: float) -> None:
        js = JointState(name=[f"lbr_iiwa_joint_{i}" for i in range(1, 8)], position=Q_HOME,
                        velocity=[0.0] * 7, effort=[0.0] * 7)
        js.header.stamp = seconds_to_stamp(t)
        pub.publish(js)

    try:
        ctrl.wait_for_output("waiting for the first /joint_states", timeout=90.0)
        # re-publish the first state until the controller answers it (it activates on the first one)
        assert spin_until(executor, lambda: (publish(0.0), bool(commands))[1], 60.0, slice_s=0.05)
        for _ in range(10):  # the simulator keeps re-publishing the same state: no new command
            publish(0.0)
            spin_until(executor, lambda: False, 0.02)
        spin_until(executor, lambda: False, 0.3)
        assert len(commands) == 1, f"{len(commands)} commands for one state"
        for k in range(1, 6):  # a new state each: one command each
            publish(0.001 * k)
            assert spin_until(executor, lambda n=k: len(commands) > n, 10.0), f"state {k} not answered"
        spin_until(executor, lambda: False, 0.3)
        assert len(commands) == 6
        assert all(len(c.data) == 7 for c in commands)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
