"""``trial_recorder`` node: every message of the trial topics into one rosbag2 (MCAP) per trial.

Topics are subscribed generically once a publisher appears (type taken from the graph, like
``ros2 bag record``), with a QoS that matches every publisher: reliable only if all publishers offer
reliable, transient-local only if all do; the offered profiles are recorded in the bag. Messages are
written as received (CDR bytes, no re-serialization) with the receive time of the node clock [ns].

Trials: with ``split_on_result`` (default) a message on ``/eda/trial_result`` (eda_ros_msgs/TrialResult)
is written, sets the result and closes the bag; the next message opens the next bag. Bags are named
``<trial_id>`` (parameter, default a UTC timestamp), then ``<trial_id>_1``, ``<trial_id>_2``, ... in
``output_dir``. SIGINT/SIGTERM close the open bag with its metadata. An error of the bag (disk full, ...)
is logged and ends the node with exit code 1.

Parameters: :class:`RecorderConfig`, read once at start and declared read-only; a bad value, an override of
an undeclared parameter or an unusable ``output_dir`` ends the node at start with exit code 1.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription

from eda_ros.nodes.ros_params import declare_schema, read_schema, refuse_undeclared_overrides
from eda_ros.params import Config, param
from eda_ros.recording.bag import RecordingError, TrialBagWriter, bag_dir, check_bag_target
from eda_ros.recording.qos import QosProfile
from eda_ros.recording.reader import message_class
from eda_ros.recording.types import TypeRegistry
from eda_ros.robot_profile import RobotProfile, load_profile

TRIAL_RESULT_TOPIC = "/eda/trial_result"
TRIAL_TOPICS = [
    "/joint_states",
    "/eda/joint_torque_command",
    "/eda/external_wrench",
    "/sim/contact_wrench",
    "/sim/peg_pose",
    "/sim/insertion_depth",
    "/eda/controller_state",
    "/eda/sequencer/state",
    "/eda/submovement",
    "/eda/oscillation",
    "/eda/impedance",
    "/eda/cancel",
    TRIAL_RESULT_TOPIC,
    "/clock",
    # trial_visualizer's (50 Hz): the bag shows the trial in 3-D in Foxglove, or RViz via ros2 bag play
    "/robot_description",
    "/tf",
    "/tf_static",
    "/eda/visual/markers",
    "/eda/visual/fixture",
]
SUBSCRIPTION_DEPTH = 1000  # [-] history of each subscription: > 1 s of a 1 kHz stream
MIN_PERIOD = 0.01  # [s] shortest flush and discovery period (timer resolution of this node)

@dataclass(frozen=True)
class RecorderConfig(Config):
    """The trial_recorder's parameters, validated on construction."""

    COMPONENT = "trial_recorder"

    output_dir: str = param("bags", "directory the trial bags are written into")
    trial_id: str = param("", "name of the first bag, then <trial_id>_1, ...; empty = UTC time")
    topics: tuple[str, ...] = param(TRIAL_TOPICS, "topics recorded (subscribed once a publisher appears)")
    robot_profile: str = param(
        "sim",
        "robot stack (config/robot_profile_<name>.yaml or a file): its state, command, external torque "
        "or wrench and FRI state topics are recorded too",
    )
    split_on_result: bool = param(True, f"a message on {TRIAL_RESULT_TOPIC} closes the bag")
    flush_period: float = param(
        0.5,
        "the open chunk reaches the disk within this time (what a SIGKILL can lose)",
        "s",
        MIN_PERIOD,
        3600.0,
    )
    min_free_mb: float = param(
        50.0, "a bag is not opened with less free space than this on its file system", "MiB", 0.0, 1e7
    )
    discovery_period: float = param(
        0.1,
        "how often the graph is searched for publishers of the topics not yet subscribed",
        "s",
        MIN_PERIOD,
        60.0,
    )

    def check(self) -> None:
        """At least one topic, none empty."""
        if not self.topics or not all(self.topics):
            raise ValueError(f"topics: expected a list of topic names, got {list(self.topics)}")


NODE_SCHEMA = RecorderConfig.schema()


def recorded_topics(topics: list[str], profile: RobotProfile) -> list[str]:
    """``topics`` and then the robot stack's own topics of ``profile`` (joint states, torque command,
    the robot's external torque or wrench, FRI state), each once, in that order."""
    own = [profile.topic(profile.state_topic), profile.topic(profile.command_topic)]
    if profile.external != "estimator":
        own.append(profile.topic(profile.external_topic))
    if profile.fri_state_topic:
        own.append(profile.topic(profile.fri_state_topic))
    return list(dict.fromkeys([*topics, *own]))


def result_from_msg(msg: Any) -> dict[str, Any]:
    """A TrialResult message as a JSON-able dict (``parameters_json`` parsed)."""
    try:
        parameters = json.loads(msg.parameters_json) if msg.parameters_json else {}
    except ValueError:
        parameters = {"unparsed": msg.parameters_json}
    return {
        "trial_id": msg.trial_id,
        "shape": msg.shape,
        "hole_offset": [float(v) for v in msg.hole_offset],
        "hole_yaw": float(msg.hole_yaw),
        "success": bool(msg.success),
        "partial_success": bool(msg.partial_success),
        "reason": msg.reason,
        "duration": float(msg.duration),
        "final_depth": float(msg.final_depth),
        "max_force": float(msg.max_force),
        "parameters": parameters,
        "stamp_ns": msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
    }


class TrialRecorderNode(Node):
    """Discovers the trial topics, subscribes to them and writes them into trial bags."""

    def __init__(self) -> None:
        super().__init__("trial_recorder")
        declare_schema(self, NODE_SCHEMA)
        refuse_undeclared_overrides(self)
        cfg = RecorderConfig.from_values(read_schema(self, NODE_SCHEMA))
        self.output_dir = Path(cfg.output_dir)
        self.base_id = cfg.trial_id or datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        self.topics: list[str] = recorded_topics(list(cfg.topics), load_profile(cfg.robot_profile))
        self.split_on_result = cfg.split_on_result
        self.flush_period = cfg.flush_period
        self.min_free_mb = cfg.min_free_mb
        self.registry = TypeRegistry()
        self.writer: TrialBagWriter | None = None
        self.bag_index = 0
        self.closed_bags: list[Path] = []
        self.failure: str | None = None
        self._subs: dict[str, Subscription] = {}
        self._unrecordable: set[str] = set()
        self._types: dict[str, str] = {}
        self._offered: dict[str, list[QosProfile]] = {}
        self._latched: dict[str, bytes | None] = {}  # transient-local topics: last message, in every new bag
        self._result_cls = message_class("eda_ros_msgs/msg/TrialResult")
        # the first bag's target is checked now: an unusable output_dir is an error at start, not when the
        # trial begins (RecordingError, main exits 1)
        check_bag_target(bag_dir(self.output_dir, self.base_id), int(self.min_free_mb * 2**20))
        self.create_timer(cfg.discovery_period, self._discover)
        # a chunk whose topics fell quiet reaches the disk within the flush period too
        self.create_timer(max(self.flush_period / 2.0, MIN_PERIOD), self._flush_if_due)
        self.get_logger().info(f"recording {len(self.topics)} topics into {self.output_dir}/{self.base_id}")

    # ----- discovery and subscriptions
    def _discover(self) -> None:
        for topic in self.topics:
            if topic in self._subs or topic in self._unrecordable:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = infos[0].topic_type
            try:
                cls = message_class(msgtype)
                self.registry.ensure(msgtype)
            except ValueError as exc:
                self.get_logger().error(f"{topic}: cannot record {msgtype}: {exc}")
                self._unrecordable.add(topic)
                continue
            offered = [QosProfile.from_rclpy(info.qos_profile) for info in infos]
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=SUBSCRIPTION_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE
                if all(p.reliability == "reliable" for p in offered)
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if all(p.durability == "transient_local" for p in offered)
                else DurabilityPolicy.VOLATILE,
            )
            self._types[topic] = msgtype
            self._offered[topic] = offered
            self._subs[topic] = self.create_subscription(cls, topic, self._callback_for(topic), qos, raw=True)
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                self._latched[topic] = None
            if self.writer is not None:
                self._register(self.writer, topic)
            print(f"SUBSCRIBED {topic} {msgtype} {qos.reliability.name.lower()}", flush=True)

    def _callback_for(self, topic: str) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            self._on_message(topic, data)

        return callback

    def _register(self, writer: TrialBagWriter, topic: str) -> None:
        writer.add_topic(topic, self._types[topic], self._offered[topic])

    # ----- bags
    def _open(self) -> TrialBagWriter:
        name = self.base_id if self.bag_index == 0 else f"{self.base_id}_{self.bag_index}"
        self.bag_index += 1
        writer = TrialBagWriter(
            bag_dir(self.output_dir, name),
            {"trial_id": name, "recorder": "trial_recorder", "topics": self.topics},
            flush_period=self.flush_period,
            min_free_bytes=int(self.min_free_mb * 2**20),
            registry=self.registry,
        )
        for topic in self._types:
            self._register(writer, topic)
        t_ns = self.get_clock().now().nanoseconds
        for topic, data in self._latched.items():
            if data is not None:
                writer.write(topic, self._types[topic], data, t_ns)
        print(f"OPENED {writer.path}", flush=True)
        return writer

    def close_bag(self) -> None:
        """Close the open bag (if any) with its metadata."""
        writer, self.writer = self.writer, None
        if writer is None:
            return
        writer.close()
        self.closed_bags.append(writer.path)
        print(f"CLOSED {writer.path} {json.dumps(writer.counts, sort_keys=True)}", flush=True)

    def _flush_if_due(self) -> None:
        if self.writer is None or self.failure is not None:
            return
        try:
            self.writer.flush_if_due()
        except RecordingError as exc:
            self.failure = str(exc)
            self.get_logger().error(f"recording stopped: {exc}")
            self.context.try_shutdown()

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.failure is not None:
            return
        t_ns = self.get_clock().now().nanoseconds
        try:
            if self.writer is None:
                self.writer = self._open()
            self.writer.write(topic, self._types[topic], data, t_ns)
            if topic in self._latched:
                self._latched[topic] = data
            if topic == TRIAL_RESULT_TOPIC and self.split_on_result:
                self.writer.set_result(result_from_msg(deserialize_message(data, self._result_cls)))
                self.close_bag()
        except RecordingError as exc:
            self.failure = str(exc)
            self.get_logger().error(f"recording stopped: {exc}")
            self.context.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; 0 on a clean stop, 1 on a bad parameter or if a bag could not be
    written."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    try:
        node = TrialRecorderNode()
    except (ValueError, RecordingError) as exc:
        print(f"trial_recorder: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 1
    executor = EventsExecutor()
    executor.add_node(node)
    print("READY", flush=True)
    try:
        # spin_once in a loop: a bare EventsExecutor.spin() stalled here (no timer fired, no SIGINT)
        while rclpy.ok(context=node.context):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        started = time.monotonic()
        try:
            node.close_bag()
        except RecordingError as exc:
            node.failure = node.failure or str(exc)
            print(f"ERROR {exc}", file=sys.stderr, flush=True)
        print(f"STOPPED in {time.monotonic() - started:.3f} s", flush=True)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if node.failure:
        print(f"ERROR {node.failure}", file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
