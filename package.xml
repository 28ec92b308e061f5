<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>eda_ros</name>
  <version>0.1.0</version>
  <description>
    Elementary Dynamic Actions (submovements, oscillations, mechanical impedance) Cartesian impedance
    control of a KUKA iiwa 14, simulated in PyBullet: controller, primitive sequencer, trial recorder
    and simulation bridge nodes.
  </description>
  <maintainer email="maintainers@eda-ros.example.com">eda_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- eda_ros_msgs lives in the subdirectory eda_ros_msgs/ (see README: nested package). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>eda_ros_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- launch/*.launch.py (ros2 launch eda_ros sim.launch.py) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
