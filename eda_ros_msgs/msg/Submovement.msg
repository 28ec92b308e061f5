# One discrete submovement of the virtual trajectory x0(t) (Elementary Dynamic Actions).
# Submovements superimpose: each adds its displacement profile to x0.

string MIN_JERK="min_jerk"
string BUMP="bump"

string FRAME_WORLD="world"
string FRAME_TOOL="tool"

# RELATIVE: add `displacement` / `rotation` (the paper's linRel); ABSOLUTE: move x0 to `target`.
uint8 RELATIVE=0
uint8 ABSOLUTE=1

# Caller-chosen identifier [-], used by Cancel and reported in ControllerState.active_submovements.
uint32 id
# Start time [ROS time]; zero = start on receipt.
builtin_interfaces/Time start_time
# Duration of the submovement [s], > 0.
float64 duration
# Basis function name (finite support): MIN_JERK or BUMP.
string basis "min_jerk"
# Frame of displacement and rotation: FRAME_WORLD or FRAME_TOOL.
string frame "world"
# RELATIVE or ABSOLUTE.
uint8 mode
# RELATIVE mode: translation of x0 [m], in `frame`.
geometry_msgs/Vector3 displacement
# RELATIVE mode: rotation vector (axis * angle) [rad], in `frame`.
geometry_msgs/Vector3 rotation
# ABSOLUTE mode: target pose of x0, position [m] and orientation quaternion (x, y, z, w) [-], in world.
geometry_msgs/Pose target
# Conditions that stop this submovement where x0 is when one fires (Sunrise's breakWhen), at most 8;
# /eda/motion_event reports which fired.
BreakCondition[] break_conditions
