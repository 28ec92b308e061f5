# What happened to one submovement or oscillation of impedance_controller, on /eda/motion_event
# (reliable, keep-last 1000, volatile): one message per event, in the order they happened.

uint8 SUBMOVEMENT=0
uint8 OSCILLATION=1

# STARTED: its start time came (x0 begins to move); FINISHED: it ran to its end; BROKEN: one of its
# break conditions fired; CANCELLED: stopped by /eda/cancel, a pose on /eda/virtual_trajectory, a safety
# stop or deactivation; REJECTED: the message was refused (reason names the field), nothing changed.
uint8 STARTED=0
uint8 FINISHED=1
uint8 BROKEN=2
uint8 CANCELLED=3
uint8 REJECTED=4

# header.stamp: the controller's time of the event [ROS time] (the joint-state stamp of that cycle);
# header.frame_id: "world".
std_msgs/Header header
# SUBMOVEMENT or OSCILLATION.
uint8 kind
# The motion's id [-].
uint32 id
# STARTED, FINISHED, BROKEN, CANCELLED or REJECTED.
uint8 event
# BROKEN: index of the condition that fired in the motion's break_conditions [-]; -1 otherwise.
int8 condition
# BROKEN: the value of that condition when it fired [N] or [Nm]; 0 otherwise.
float64 value
# The estimated external wrench at the TCP at the event, world axes [N, Nm] (zeros before the first).
geometry_msgs/Wrench wrench
# REJECTED and CANCELLED: why; empty otherwise.
string reason
