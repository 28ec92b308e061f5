"""Publisher process of the recorder tests: a trial's worth of topics at their real rates, then counts.

Waits until every publisher is matched by a subscriber (the recorder), publishes ``/joint_states`` at
1 kHz (sensor QoS) for ``--duration`` s, ``/eda/controller_state`` at 100 Hz and ``/eda/submovement``
at 2 Hz (reliable), optionally a ``/eda/trial_result`` at the end, prints ``COUNTS {json}`` and waits
for SIGINT.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

from eda_ros_msgs.msg import ControllerState, Submovement, TrialResult

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--trial-result", action="store_true")
    args = parser.parse_args()
    rclpy.init()
    node = Node("eda_ros_test_recording_publisher")
    pubs = {
        "/joint_states": node.create_publisher(JointState, "/joint_states", qos_profile_sensor_data),
        "/eda/controller_state": node.create_publisher(ControllerState, "/eda/controller_state", RELIABLE),
        "/eda/submovement": node.create_publisher(Submovement, "/eda/submovement", RELIABLE),
    }
    if args.trial_result:
        pubs["/eda/trial_result"] = node.create_publisher(TrialResult, "/eda/trial_result", RELIABLE)
    counts = dict.fromkeys(pubs, 0)
    try:
        print("WAITING", flush=True)
        while not all(p.get_subscription_count() > 0 for p in pubs.values()):
            time.sleep(0.02)
        time.sleep(0.3)  # let the reliable readers finish matching
        print("PUBLISHING", flush=True)
        start = time.monotonic()
        step = 0
        while step < int(args.duration * 1000):
            target = start + step * 1e-3
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            stamp = node.get_clock().now().to_msg()
            js = JointState(name=JOINTS, position=[step * 1e-3] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
            js.header.stamp = stamp
            pubs["/joint_states"].publish(js)
            counts["/joint_states"] += 1
            if step % 10 == 0:
                cs = ControllerState()
                cs.header.stamp = stamp
                cs.x.position.x = 0.5 + step * 1e-6
                cs.x0.position.x = 0.5 + step * 2e-6
                cs.wrench.force.z = -0.01 * (step % 2000)
                pubs["/eda/controller_state"].publish(cs)
                counts["/eda/controller_state"] += 1
            if step % 500 == 0:
                pubs["/eda/submovement"].publish(Submovement(id=step, duration=0.5))
                counts["/eda/submovement"] += 1
            if step % 1000 == 0:
                print(f"PROGRESS {json.dumps(counts)}", flush=True)
            step += 1
        if args.trial_result:
            result = TrialResult(trial_id="t-1", shape="square", success=True, reason="inserted",
                                 duration=args.duration, final_depth=0.02, max_force=12.0,
                                 parameters_json=json.dumps({"stiffness": 800.0}))
            result.hole_offset = [0.001, -0.002]
            pubs["/eda/trial_result"].publish(result)
            counts["/eda/trial_result"] += 1
        print(f"COUNTS {json.dumps(counts)}", flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
