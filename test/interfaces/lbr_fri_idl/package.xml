<?xml version="1.0"?>
<package format="3">
  <name>lbr_fri_idl</name>
  <version>0.0.0</version>
  <description>Test-only copy of lbr_fri_idl's LBRState and LBRTorqueCommand (built by test/conftest.py into
    a test prefix, never installed for users).</description>
  <maintainer email="maintainers@eda-ros.example.com">eda_ros maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
