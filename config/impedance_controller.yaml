# Overrides of the impedance_controller's parameters, a ROS params file:
#   ros2 run eda_ros impedance_controller --ros-args --params-file this_file
# The defaults, units and ranges of every parameter: docs/parameters.md (ControllerConfig in
# eda_ros/core/controller_config.py). Put only the values that differ from them here, e.g.
# `stiffness: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]`; a bad value fails configuration naming it.
impedance_controller:
  ros__parameters: {}
