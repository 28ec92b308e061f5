# A condition that stops the motion carrying it (Sunrise's breakWhen), evaluated by impedance_controller
# in every control cycle on the estimated external wrench F_ext at the TCP (/eda/external_wrench, the
# wrench the environment applies to the robot). While the motion runs, the condition holds when the
# value below is >= threshold; once it has held for min_duration the motion stops where its x0 is in
# that cycle (a submovement keeps the displacement reached, an oscillation fades out over its fall time)
# and /eda/motion_event reports BROKEN with the index of the condition.

# FORCE: |F| or |F . axis| [N]; TORQUE: |T| or |T . axis| [Nm], F and T the force and torque of F_ext;
# JOINT_TORQUE: |tau_ext[joint]| [Nm], tau_ext = J^T F_ext, the external joint torque of that wrench.
uint8 FORCE=0
uint8 TORQUE=1
uint8 JOINT_TORQUE=2

string FRAME_WORLD="world"
string FRAME_TOOL="tool"

# FORCE, TORQUE or JOINT_TORQUE.
uint8 type
# FORCE / TORQUE with use_axis: frame of axis, FRAME_WORLD or FRAME_TOOL (the measured TCP frame).
string frame "world"
# FORCE / TORQUE: false = on the magnitude (axis must stay zero); true = on the component along axis.
bool use_axis
# FORCE / TORQUE with use_axis: the direction in frame [-], finite and non-zero (normalised).
geometry_msgs/Vector3 axis
# Threshold [N] (FORCE) or [Nm] (TORQUE, JOINT_TORQUE), finite and > 0.
float64 threshold
# How long the condition must hold without a break before it fires [s], finite and >= 0 (0 = at once).
float64 min_duration
# JOINT_TORQUE: joint index, 0 .. 6 in the URDF's joint order [-].
uint8 joint
