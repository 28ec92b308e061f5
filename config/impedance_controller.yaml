# impedance_controller parameters (ros2 run eda_ros impedance_controller --ros-args --params-file this_file).
# SI units; 6-vectors are X Y Z A B C (A, B, C = rotations about the tool's Z, Y, X, as on KUKA).
# Every value is checked at configure time; a bad one fails configuration with a message naming it.
impedance_controller:
  ros__parameters:
    # robot stack: sim, kuka_drivers, lbr_fri_ros2_stack (config/robot_profile_<name>.yaml) or a YAML path; sets joint names, topics, gravity compensation, rate, start-up checks, limit caps
    robot_profile: "sim"
    # robot URDF; empty = the shipped iiwa 14
    urdf_path: ""
    # TCP frame of the URDF
    tcp_frame: "peg_tip"
    # joint order of the torque command (URDF names; sent under the robot profile's names)
    joint_names: ['lbr_iiwa_joint_1', 'lbr_iiwa_joint_2', 'lbr_iiwa_joint_3', 'lbr_iiwa_joint_4', 'lbr_iiwa_joint_5', 'lbr_iiwa_joint_6', 'lbr_iiwa_joint_7']
    # realtime: own 1 kHz thread; lockstep: one command per joint state (one of: realtime, lockstep)
    mode: "realtime"
    # control rate (realtime mode); the node takes 1 / the robot profile's control_period [Hz]
    rate_hz: 1000.0
    # SCHED_FIFO priority of the realtime loop thread, 0 = normal scheduler
    rt_priority: 80
    # longest sleep of the realtime loop thread, 0 = one sleep per period (keeps a virtual CPU from being descheduled by its host) [s]
    wake_slice: 0.0001
    # X Y Z [N/m], A B C [Nm/rad] [N/m, Nm/rad]
    stiffness: [800.0, 800.0, 800.0, 80.0, 80.0, 80.0]
    # per DOF
    damping_ratio: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]
    # axes of the stiffness (one of: tool, world)
    stiffness_frame: "tool"
    # posture spring in the null space [Nm/rad]
    nullspace_stiffness: 5.0
    # 
    nullspace_damping_ratio: 0.7
    # per DOF in x0 axes, 0 = off [N, Nm]
    max_control_force: [100.0, 100.0, 100.0, 20.0, 20.0, 20.0]
    # |x0 - x| per DOF beyond which the motion stops, 0 = off [m, rad]
    max_path_deviation: [0.05, 0.05, 0.05, 0.5, 0.5, 0.5]
    # TCP speed limit, 0 = off [m/s]
    max_cartesian_velocity: 0.5
    # TCP angular speed limit, 0 = off [rad/s]
    max_cartesian_angular_velocity: 5.0
    # per joint [Nm]
    torque_limit: [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]
    # per joint [Nm/s]
    torque_rate_limit: [10000.0, 10000.0, 10000.0, 10000.0, 10000.0, 10000.0, 10000.0]
    # add C(q, dq) dq
    compensate_coriolis: true
    # add g(q); the node takes it from the robot profile (not robot_compensates_gravity)
    compensate_gravity: true
    # joint-limit avoidance starts this far from a limit [rad]
    joint_limit_margin: 0.1
    # joint-limit avoidance spring [Nm/rad]
    joint_limit_stiffness: 200.0
    # no joint state for this long stops commanding [s]
    watchdog_timeout: 0.01
    # controller_state rate [Hz]
    state_publish_rate: 100.0
    # primitives starting this far in the past are rejected [s]
    stale_stamp_tolerance: 1.0
    # configure and activate on start (no lifecycle CLI needed)
    autostart: true
