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
  "msg/Submovement.msg"
  "msg/Oscillation.msg"
  "msg/Cancel.msg"
  "msg/ControllerState.msg"
  "msg/TrialResult.msg"
  "msg/SequencerState.msg"
  "srv/ResetSim.srv"
  "srv/Snapshot.srv"
  "action/Assemble.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs action_msgs
)

# The ROS 2 PyPI wheels were built under /opt/python/cp311-cp311/...; their exported CMake targets
# still list include directories from that build tree, which do not exist here and make CMake
# fail at generate time. Drop every non-existing plain path (generator expressions are kept).
function(_eda_ros_msgs_drop_missing_include_dirs)
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_kept "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _kept "${_dir}")
      else()
        set(_changed TRUE)
      endif()
    endforeach()
    if(_changed)
      set_property(TARGET ${_target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
endfunction()
_eda_ros_msgs_drop_missing_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
