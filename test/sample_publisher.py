"""Publisher process of the round-trip test: publishes every sample of msg_samples at 20 Hz until SIGINT."""

from __future__ import annotations

import sys

import rclpy
from msg_samples import SAMPLES
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def main() -> int:
    rclpy.init()
    node = Node("eda_ros_test_sample_publisher")
    publishers = [
        (node.create_publisher(kind, topic, 10), factory) for topic, (kind, factory) in SAMPLES.items()
    ]

    def publish() -> None:
        for publisher, factory in publishers:
            publisher.publish(factory())

    node.create_timer(0.05, publish)
    print("READY", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print("STOPPED", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
