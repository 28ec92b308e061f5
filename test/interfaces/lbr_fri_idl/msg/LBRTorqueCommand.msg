# lbr_fri_idl (fri-1) msg/LBRTorqueCommand.msg, as the note real-kuka-stacks.md lists it: test copy
float64[7] joint_position
float64[7] torque
