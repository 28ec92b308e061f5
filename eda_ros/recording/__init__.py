"""Trial recording: one rosbag2 (Jazzy, MCAP) per trial, a reader that also recovers killed bags.

ROS-free at import; serializing/deserializing rclpy messages imports rclpy when first needed.
"""

from eda_ros.recording.bag import (
    DEFAULT_TOPIC_QOS,
    MIN_FREE_BYTES,
    RecordingError,
    TrialBagWriter,
    bag_dir,
    git_revision,
    package_version,
)
from eda_ros.recording.qos import QosProfile
from eda_ros.recording.reader import TopicInfo, TrialBag, read_bag

__all__ = [
    "DEFAULT_TOPIC_QOS",
    "MIN_FREE_BYTES",
    "QosProfile",
    "RecordingError",
    "TopicInfo",
    "TrialBag",
    "TrialBagWriter",
    "bag_dir",
    "git_revision",
    "package_version",
    "read_bag",
]
