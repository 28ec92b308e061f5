# Robot profile of the PyBullet sim_bridge as it runs by default (eda_ros/robot_profile.py reads it).
# Topic names without a leading '/' are relative to the namespace.
name: sim
description: PyBullet iiwa 14 (sim_bridge), URDF joint names, torque command incl. gravity
namespace: ""
# the stack's names of the URDF joints 1..7, in URDF order; the torque command goes out in this order
joint_names: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
              lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
state:
  topic: /joint_states        # sensor_msgs/JointState: position, velocity, effort = measured torque
  velocity: measured          # measured | derived (filtered finite difference of the positions)
  velocity_cutoff_hz: 100.0   # [Hz] low-pass of the derived velocity (used only when derived)
command:
  topic: /eda/joint_torque_command
  type: std_msgs/Float64MultiArray
external:
  source: estimator           # our momentum observer on the measured torques, /eda/external_wrench
  topic: /eda/external_wrench
robot_compensates_gravity: false   # the simulated robot does not: the controller adds g(q)
control_period: 0.001        # [s] physics step = joint-state period
startup_checks:
  period_tolerance: 0.25      # |median state period / control_period - 1| allowed (realtime mode)
  period_samples: 50          # joint states whose stamps give the median
  max_external_force: 0.0     # [N] |F| of the external wrench at activation (someone touching the robot);
  max_external_torque: 0.0    # [Nm] |M| of the same; 0 = not checked (nobody touches the simulated robot,
                              # and the controller starts without waiting for /eda/external_wrench)
limits: {}                    # no caps on the controller's limits
