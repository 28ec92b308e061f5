# Algorithm 1 (peg-in-hole without vision) parameters, read by eda_ros.sequencer (trial runner and the
# primitive_sequencer node). SI units; 6-vectors are X Y Z A B C (A, B, C = rotations about the tool's Z, Y, X).
# "line N" cites the line of Algorithm 1 in the paper a value belongs to; values the paper leaves open
# are our choices, measured in simulation (docs/usage.md; results: README, Results).
# Any key can be overridden per trial: eda-ros trial --set key=value, or the /eda/assemble goal.
algorithm1:
  ros__parameters:
    # spatial force condition |F_TCP| < F (lines 2, 14) [N]
    force_threshold: 15.0
    # peg inclination at the approach (line 1) [rad]
    incline_angle: 0.2
    # leading peg edge below the surface after the approach, inside the hole (line 1) [m]
    approach_depth: 0.003
    # nominal peg half width toward the search direction (line 1) [m]
    peg_half_width: 0.015
    # duration of the approach submovement (line 1) [s]
    approach_duration: 1.5
    # TCP offset against the search direction (line 1) [m]
    approach_offset: 0.012
    # length of one linRel search submovement (lines 3-4) [m]
    search_step: 0.006
    # speed of the search submovements (lines 3-4) [m/s]
    search_speed: 0.01
    # search gives up after this distance (lines 2-5) [m]
    search_distance: 0.045
    # vertical/lateral ratio of the search motion (lines 3-4)
    search_depth_ratio: 0.3
    # X Y Z A B C during lines 1-5 [N/m, Nm/rad]
    approach_stiffness: [800.0, 800.0, 800.0, 150.0, 150.0, 150.0]
    # damping ratio during lines 1-5
    approach_damping: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]
    # X Y Z A B C, lines 6-20 (TRANSL 400, A 5, B/C 100) [N/m, Nm/rad]
    align_stiffness: [400.0, 400.0, 400.0, 5.0, 100.0, 100.0]
    # damping ratio 0.7 on all (lines 6-20)
    align_damping: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]
    # blend time of impedance changes [s]
    impedance_transition: 0.1
    # rotation to the final pose (lines 6-13) [s]
    align_duration: 1.0
    # x0 this far into the hole beyond the TCP while aligning (lines 6-13) [m]
    align_press: 0.002
    # wait after approach and alignment [s]
    settle_time: 0.2
    # linRel along -z (lines 14-20) [m]
    insert_distance: 0.045
    # speed of the insertion submovement [m/s]
    insert_speed: 0.01
    # force-type amplitude about A (line 17: 0.6 on the real robot; 0.15 here, see config) [Nm]
    # Sunrise's sine overlay semantics: 0.15 Nm / K_A (5 Nm/rad) = 0.03 rad of x0. With the paper's 0.6
    # (0.12 rad) the simulated square and hexagon jam at 10.6 and 16.4 mm (zero offset): the simulated
    # wrist has no drive friction and only link 7's inertia plus 0.03 kg m^2 standing for the rotor (see the URDF).
    oscillation_amplitude: 0.15
    # oscillation about A (line 17) [Hz]
    oscillation_frequency: 4.5
    # oscillation envelope rise [s]
    oscillation_rise_time: 0.2
    # tip depth below the surface for success [m]
    success_depth: 0.03
    # tip depth below the surface for partial success [m]
    partial_depth: 0.01
    # linRel +z after judging (0 = stay) [m]
    retract_distance: 0.0
    # retract speed [m/s]
    retract_speed: 0.02
    # state timeout [s]
    timeout_approach: 5.0
    # state timeout [s]
    timeout_search: 8.0
    # state timeout [s]
    timeout_align: 4.0
    # state timeout [s]
    timeout_insert: 10.0
    # state timeout [s]
    timeout_retract: 6.0
