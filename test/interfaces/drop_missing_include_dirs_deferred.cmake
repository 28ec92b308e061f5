# For interface packages built by the tests whose sources we do not own (composition_interfaces of
# ../shared/tools/ros2-python): passed as -DCMAKE_PROJECT_INCLUDE, it runs eda_ros_msgs' fix of the
# PyPI wheels' exported include directories at the end of the package's top-level CMakeLists.txt.
include(${CMAKE_CURRENT_LIST_DIR}/../../eda_ros_msgs/cmake/drop_missing_include_dirs.cmake)
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL eda_ros_drop_missing_include_dirs)
