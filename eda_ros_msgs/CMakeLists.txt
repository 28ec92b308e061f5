cmake_minimum_required(VERSION 3.16)
project(eda_ros_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/CartesianImpedance.msg"
  "msg/BreakCondition.msg"
  "msg/Submovement.msg"
  "msg/Oscillation.msg"
  "msg/Cancel.msg"
  "msg/ControllerState.msg"
  "msg/MotionEvent.msg"
  "msg/TrialResult.msg"
  "msg/SequencerState.msg"
  "srv/ResetSim.srv"
  "srv/Snapshot.srv"
  "action/Assemble.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs action_msgs
)

# the PyPI wheels' exported include directories that do not exist here (see the included file)
include(${CMAKE_CURRENT_LIST_DIR}/cmake/drop_missing_include_dirs.cmake)
eda_ros_drop_missing_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
