# Robot profile of kuka_drivers (kuka_sunrise_fri_driver, ROS 2 Jazzy) in torque mode: robot_manager
# control_mode 4, cycle_time 1 (ms), effort_controller active. Guide: docs/robot_kuka_drivers.md.
# Facts from the driver's sources: config/ros2_controller_config.yaml, src/hardware_interface.cpp,
# config/external_torque_broadcaster_config.yaml, launch/startup.launch.py.
name: kuka_drivers
description: KUKA LBR iiwa 14 through kuka_sunrise_fri_driver (FRI torque mode, JointGroupEffortController)
namespace: ""                 # startup.launch.py namespace:=NS puts every topic under /NS and prefixes the
                              # joint names with NS_ : copy this file and change both
joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6, joint_7]
state:
  topic: joint_states         # position, effort = measured torque; no velocity
  velocity: derived
  velocity_cutoff_hz: 100.0   # [Hz] first-order low-pass of the finite difference (lag 1.6 ms)
command:
  topic: effort_controller/commands   # effort_controllers/JointGroupEffortController, 7 values [Nm]
  type: std_msgs/Float64MultiArray
external:
  source: joint_torque        # FRI external joint torque as JointState.effort, unfiltered
  topic: external_torque_broadcaster/joint_states
  cutoff_hz: 20.0             # [Hz] low-pass before use, as the simulator's own estimate (sim_bridge.yaml)
robot_compensates_gravity: true    # FRI torque mode adds our torque to the robot's own gravity model
control_period: 0.001        # [s] = robot_manager cycle_time 1 ms (torque mode needs <= 5 ms)
startup_checks:
  period_tolerance: 0.25
  period_samples: 50
  max_external_force: 15.0    # [N] refuse to start while someone pushes the robot
  max_external_torque: 3.0    # [Nm]
# conservative caps for a first run: the controller never goes beyond them, whatever a parameter or an
# impedance message asks (raise them here, on purpose, once the robot behaves)
limits:
  max_cartesian_velocity: 0.1              # [m/s]
  max_cartesian_angular_velocity: 1.0      # [rad/s]
  max_control_force: [60.0, 60.0, 60.0, 10.0, 10.0, 10.0]   # [N, Nm] X Y Z A B C
  max_path_deviation: [0.03, 0.03, 0.03, 0.3, 0.3, 0.3]     # [m, rad]
  torque_rate_limit: [2000.0, 2000.0, 2000.0, 2000.0, 2000.0, 2000.0, 2000.0]  # [Nm/s]
