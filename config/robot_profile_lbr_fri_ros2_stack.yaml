# Robot profile of lbr_fri_ros2_stack (robot_name lbr) in torque mode: LBRServer 1 ms, TORQUE,
# client_command_mode torque, open_loop false, update_rate 1000, lbr_torque_command_controller active.
# Guide: docs/robot_lbr_fri_ros2_stack.md. Facts from the stack's sources: lbr_ros2_control/src/controllers/
# lbr_torque_command_controller.cpp, lbr_fri_ros2/src/ft_estimator.cpp, lbr_description/ros2_control/.
name: lbr_fri_ros2_stack
description: KUKA LBR iiwa 14 through lbr_fri_ros2_stack (FRI torque mode, LBRTorqueCommandController)
namespace: lbr
joint_names: [lbr_A1, lbr_A2, lbr_A3, lbr_A4, lbr_A5, lbr_A6, lbr_A7]
state:
  topic: joint_states         # position, velocity (the stack's finite difference), effort (low-passed)
  velocity: measured
  velocity_cutoff_hz: 100.0   # [Hz] used only with velocity: derived
command:
  topic: command/torque       # joint_position = the measured position (else the stack zeroes the torque)
  type: lbr_fri_idl/LBRTorqueCommand
external:
  source: wrench              # the stack's damped J+^T tau_ext, 2 N / 0.5 Nm deadband, 100 Hz
  topic: force_torque_broadcaster/wrench
  frame: lbr_link_ee          # the stack's frame of the wrench (axes and reference point)
  model_frame: lbr_iiwa_link_ee  # the same frame in our URDF
fri_state:
  topic: state                # lbr_fri_idl/LBRState: commanding needs session_state 4 (COMMANDING_ACTIVE) and
                              # sample_time = control_period (+- the period tolerance)
robot_compensates_gravity: true
control_period: 0.001        # [s] LBRServer send period 1 ms
startup_checks:
  period_tolerance: 0.25
  period_samples: 50
  max_external_force: 15.0    # [N]
  max_external_torque: 3.0    # [Nm]
limits:
  max_cartesian_velocity: 0.1
  max_cartesian_angular_velocity: 1.0
  max_control_force: [60.0, 60.0, 60.0, 10.0, 10.0, 10.0]
  max_path_deviation: [0.03, 0.03, 0.03, 0.3, 0.3, 0.3]
  torque_rate_limit: [2000.0, 2000.0, 2000.0, 2000.0, 2000.0, 2000.0, 2000.0]
