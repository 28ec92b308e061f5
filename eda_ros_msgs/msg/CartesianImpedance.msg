# Cartesian impedance of the TCP, KUKA Sunrise style.
# DOF order for every 6-array: X, Y, Z (translations), A, B, C (rotations about Z, Y, X, as on KUKA).
# header.frame_id: frame in which the stiffness is expressed ("world" or "tool"); empty = the
# controller's stiffness_frame parameter (default "tool").
std_msgs/Header header

# Diagonal stiffness: X, Y, Z [N/m]; A, B, C [Nm/rad].
float64[6] stiffness
# Damping ratio per DOF [dimensionless] (Sunrise range 0.1 .. 1.0).
float64[6] damping_ratio

# Optional full 6x6 matrices, row-major, DOF order X, Y, Z, A, B, C; empty = use the diagonal above.
# stiffness_matrix: [N/m], [N/rad], [Nm/m], [Nm/rad] blocks. damping_matrix: [N s/m], [N s/rad], [Nm s/m], [Nm s/rad].
float64[] stiffness_matrix
float64[] damping_matrix

# Null-space joint stiffness [Nm/rad] and damping ratio [dimensionless]; stiffness 0 keeps the
# controller's configured null-space impedance, > 0 replaces it.
float64 nullspace_stiffness
float64 nullspace_damping_ratio

# Maximum Cartesian control force per DOF: X, Y, Z [N]; A, B, C [Nm]. 0 = no limit.
float64[6] max_control_force
# Maximum deviation of TCP from the virtual trajectory per DOF: X, Y, Z [m]; A, B, C [rad]. 0 = off.
# Exceeding it stops the motion (ControllerState.path_deviation_stop).
float64[6] max_path_deviation
# Maximum TCP speed: translational [m/s] and angular [rad/s]. 0 = off.
float64 max_cartesian_velocity
float64 max_cartesian_angular_velocity

# Time to blend from the currently active impedance to this one [s]; 0 = step change.
float64 transition_time
