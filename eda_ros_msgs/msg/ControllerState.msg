# State of the Cartesian impedance controller, published every control period (or decimated).
# header.stamp: time of the sample [ROS time]; header.frame_id: "world".
std_msgs/Header header
# Measured TCP pose: position [m], orientation quaternion (x, y, z, w) [-], in world.
geometry_msgs/Pose x
# Virtual trajectory (equilibrium) pose x0: position [m], orientation (x, y, z, w) [-], in world.
geometry_msgs/Pose x0
# Measured TCP twist: linear [m/s], angular [rad/s], in world axes (origin at the TCP).
geometry_msgs/Twist twist
# Commanded Cartesian wrench F: force [N], torque [Nm], in world axes at the TCP.
geometry_msgs/Wrench wrench
# Active (possibly blending) impedance.
CartesianImpedance impedance
# Potential energy stored in the Cartesian spring [J].
float64 stored_energy
# Ids of running submovements / oscillations [-].
uint32[] active_submovements
uint32[] active_oscillations
# Ids of the submovements / oscillations stopped by a break condition since activation, the last 16,
# oldest first [-].
uint32[] broken_submovements
uint32[] broken_oscillations
# Safety flags (true = active during this sample).
bool torque_limited
bool torque_rate_limited
bool force_limited
bool path_deviation_stop
bool velocity_limited
bool joint_limit_active
bool watchdog_tripped
# Steps in which a limit stopped the motion (path deviation stop, Cartesian velocity limit) since the
# controller started [-]: a new stop shows as an increase. safety_stop: the last one, with its numbers
# (empty = none yet).
uint64 safety_stops
string safety_stop
# Number of input messages rejected since start [-].
uint64 rejected_inputs
# Last rejection / error text; empty = none.
string last_error
# Commanded joint torques, joint order of the URDF [Nm].
float64[] joint_torque_command
