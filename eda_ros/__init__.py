"""eda_ros: Elementary Dynamic Actions impedance control for a KUKA iiwa 14 (ROS 2 Jazzy)."""

__version__ = "0.1.0"
