# The authors' real-robot campaign protocol (eda_ros.sequencer CampaignProtocol), read by the in-process
# trial and the campaign (eda-ros campaign runs it by default; eda-ros trial/sweep --sequence protocol).
# SI units; 6-vectors are X Y Z A B C (A, B, C = rotations about the tool's Z, Y, X).
# "step N" cites the step of the authors' published robot application (KUKA Sunrise, LBR iiwa 14) a
# value belongs to; "ours" marks what the application does not publish or what this controller does
# differently. Speeds are mean speeds of the move; the application gives them as a fraction of the
# joint speed limits (iiwa 14 datasheet: 85 85 100 75 130 135 135 deg/s, as in the URDF), converted
# here at the home pose with the pseudo-inverse of the TCP Jacobian: the TCP speed at which the most
# loaded joint reaches that fraction (test/test_protocol.py recomputes them).
position_stiffness: [3000.0, 3000.0, 3000.0, 200.0, 200.0, 200.0]  # ours: stiff impedance for position control (steps 1-2)
position_damping: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]
start_offset: [0.015, 0.020, 0.0212]   # ours [m]: start TCP from the taught hole entry; steps 1-2 end over the hole
                                        # centre 0.8 mm below the entry, the tilted peg's leading corner 5 mm below it
start_incline: 0.2                      # ours [rad]: peg tilt at the start (step 3 "turns the peg upright")
start_speed: 0.05                       # ours [m/s]: from the simulator's home pose to the start pose
descend_distance: 0.020                 # step 1 [m], down along world z
descend_speed: 0.027                    # step 1: 3 % of the joint speed limits, along world -z [m/s]
touch_displacement: [-0.015, -0.020, -0.002]  # step 2 [m], world
touch_speed: 0.019                      # step 2: 3 % of the joint speed limits, along the move [m/s]
touch_force: 10.0                       # step 2: spatial force condition at the TCP [N]
wait_time: 0.2                          # step 2: wait after the contact [s]
align_stiffness: [400.0, 400.0, 400.0, 5.0, 100.0, 100.0]  # steps 3-4: the trial's Z (a campaign sets it per trial)
align_damping: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]              # step 3: the trial's damping ratios
impedance_transition: 0.0               # step 3: Sunrise switches the control mode at once [s]
final_depth: 0.035                      # ours [m]: taught final pose, the peg on the hole floor (35 mm deep)
align_overshoot: 0.006                  # step 3 [m]: x0 6 mm deeper than the final pose
align_speed: 0.09                       # step 3: 10 % of the joint speed limits, along world -z [m/s]
align_angular_speed: 0.176              # step 3: 10 % of the joint speed limits, about tool y [rad/s]
insert_distance: 0.090                  # step 4 [m], down along world z
insert_speed: 0.027                     # step 4: 3 % of the joint speed limits [m/s]
insert_force: 55.0                      # step 4: force condition along the tool's Z [N]
insert_rotational_damping: 0.7          # step 4: Sunrise's default; Z's rotational damping reaches step 3 only
oscillation_amplitude: 0.6              # step 4: sine overlay on A [Nm] (force type: x0 amplitude = 0.6 / K_A)
oscillation_frequency: 4.5              # step 4 [Hz]
oscillation_rise_time: 0.2              # ours [s]: envelope rise of the overlay
hold_time: 0.3                          # step 5 [s] (the robot holds where it is; the application: joint impedance 400 Nm/rad)
success_depth: 0.030                    # step 5 [m]: full depth, 5 mm short of the floor
partial_depth: 0.010                    # step 5 [m]: 20 mm short of full depth, as on the robot
lift_distance: 0.0                      # step 6 [m], up along world z after judging (0 = stay): the application
                                        # lifts 0.175 m; it cannot change an outcome, so trials skip it (6.5 s)
lift_speed: 0.027                       # ours [m/s]
lift_stiffness: [350.0, 350.0, 500.0, 20.0, 35.0, 35.0]   # step 6
lift_damping: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]              # step 6
timeout_start: 5.0                      # ours [s]: state timeouts
timeout_descend: 5.0
timeout_touch: 5.0
timeout_align: 5.0
timeout_insert: 10.0
timeout_lift: 15.0
