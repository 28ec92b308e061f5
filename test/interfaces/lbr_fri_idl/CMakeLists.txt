# Test-only interface package with lbr_fri_idl's two messages (see package.xml); C and Python only.
cmake_minimum_required(VERSION 3.16)
project(lbr_fri_idl)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/LBRState.msg"
  "msg/LBRTorqueCommand.msg"
)

# as in eda_ros_msgs/CMakeLists.txt: the PyPI wheels' CMake targets list include directories of their
# build machine; drop the ones that do not exist here
get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _targets)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _kept "${_dir}")
      endif()
    endforeach()
    set_property(TARGET ${_target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
