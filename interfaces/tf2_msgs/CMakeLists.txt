# tf2_msgs/TFMessage for a pip-only ROS 2 (the PyPI common interfaces lack tf2_msgs): the message of
# /tf and /tf_static, built from its interface definition as in ros2/geometry2. scripts/setup.sh builds
# this package only when no tf2_msgs is installed (a full ROS install brings its own).
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

include(${CMAKE_CURRENT_LIST_DIR}/../../eda_ros_msgs/cmake/drop_missing_include_dirs.cmake)
eda_ros_drop_missing_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
