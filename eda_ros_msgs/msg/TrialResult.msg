# Outcome of one peg-in-hole insertion trial.
# header.stamp: end of the trial [ROS time].
std_msgs/Header header
# Unique trial identifier [-].
string trial_id
# Peg / hole shape: "square", "hexagon", "circle" or "triangle".
string shape
# Hole position offset from nominal, x and y [m].
float64[2] hole_offset
# Hole yaw offset from nominal [rad].
float64 hole_yaw
# Full insertion reached.
bool success
# Final depth reached the partial-success depth (partial_depth, shallower than full depth; so also true on success).
bool partial_success
# Human-readable reason of the outcome (e.g. "timeout", "inserted").
string reason
# Trial duration [s].
float64 duration
# Insertion depth at the end, positive into the hole [m].
float64 final_depth
# Maximum contact force magnitude during the trial [N].
float64 max_force
# Parameters used for the trial, as a JSON object (SI units).
string parameters_json
