# A rhythmic component of the virtual trajectory x0(t) (Elementary Dynamic Actions), with an envelope
# rise -> hold -> fall. DOF order for every 6-array: X, Y, Z, A, B, C (A/B/C = rotations about Z/Y/X).

uint8 DISPLACEMENT=0
uint8 FORCE=1

string SINE="sine"
string LISSAJOUS="lissajous"
string SPIRAL="spiral"

string FRAME_WORLD="world"
string FRAME_TOOL="tool"

# Caller-chosen identifier [-], used by Cancel and reported in ControllerState.active_oscillations.
uint32 id
# Start time [ROS time]; zero = start on receipt.
builtin_interfaces/Time start_time
# Amplitude per DOF: DISPLACEMENT -> X, Y, Z [m], A, B, C [rad];
# FORCE -> X, Y, Z [N], A, B, C [Nm], converted to displacement through the active stiffness
# (as the Sunrise sine overlay does).
float64[6] amplitude
# DISPLACEMENT or FORCE.
uint8 amplitude_type
# Base frequency [Hz].
float64 frequency
# Phase per DOF [rad].
float64[6] phase
# SINE, LISSAJOUS or SPIRAL.
string pattern "sine"
# LISSAJOUS / SPIRAL: indices (0..5, DOF order above) of the first and second axis [-].
uint8[2] lissajous_axes
# LISSAJOUS: frequency of the second axis divided by `frequency` [-].
float64 lissajous_ratio
# SPIRAL: relative amplitude growth per second [1/s] (0.1 = +10 % of amplitude per second).
float64 spiral_growth
# Envelope: ramp-up time, hold time and ramp-down time [s].
float64 rise_time
float64 hold_time
float64 fall_time
# Total duration [s]; 0 = until cancelled.
float64 duration
# Frame of the amplitude: FRAME_WORLD or FRAME_TOOL.
string frame "world"
# Conditions that stop this oscillation (it fades out over fall_time, or the rise time or one period if
# that is 0) when one fires (Sunrise's breakWhen), at most 8; /eda/motion_event reports which fired.
BreakCondition[] break_conditions
