# sim_bridge (PyBullet) settings, read by sim_bridge/world.py SimConfig.from_yaml. SI units.
physics:
  timestep: 0.001            # [s] fixed physics step (1 kHz, as the iiwa FRI loop)
  solver_iterations: 50      # PGS iterations per step: box-box contact stable, peak penetration < 0.1 mm
  gravity: 9.81              # [m/s^2] along -z
  # [m] Bullet keeps persistent contact points until they drift this far (default 0.02). With 0.02 stale
  # points (e.g. with the 45 deg chamfer normal) survive while the peg slides down and jam mesh pegs at the
  # chamfer; 0.001 and 0.0001 let all four pegs insert (test/test_sim_world.py). 0.0001 also keeps the
  # walls 0.07-0.1 mm away out of the manifold: circle 62 -> 4 contacts, 394 -> 115 us/step (bench/sim_step.py).
  contact_breaking_threshold: 0.0001
robot:
  urdf: ""   # "" = the shipped iiwa 14 (eda_ros.core.robot_model.default_urdf_path); else absolute or relative
             # to this config directory. The peg geometry is inserted per workpiece.
  # [rad] home: peg vertical (tip z = world -z, tip x = world -x), tip 40 mm above the nominal hole entry,
  # arm in the x-z plane, elbow up, cond(J_tip) = 8.3, joint 4 at -90 deg (0.53 rad from its limit).
  # Obtained offline with `python -m sim_bridge.home_pose` (Pinocchio Gauss-Newton IK on joints 2, 4, 6, 7).
  q_home: [0.0, 0.765942938, 0.0, -1.568784421, 0.0, 0.806865295, 0.0]
scene:
  hole_position: [0.58, 0.0, 0.15]   # [m] nominal hole entry centre (top surface) in the world / robot base frame
  table_half_extents: [0.3, 0.4, 0.025]  # [m] table box; its top carries the fixture
workpieces:
  workpieces_file: workpieces.yaml   # absolute, or relative to this config directory (eda_ros.config_paths)
contact:
  lateral_friction: 0.3      # [-] Coulomb coefficient peg-fixture/table (PLA on PLA ~0.3); set on the peg, fixture = 1
                             #     (Bullet multiplies the pair's coefficients)
drives:
  # Friction in each joint's drive (joints 1-7), on the motor side of the joint torque sensors: the
  # sensors (tau_measured) read the torque after it. Coulomb: a stiction brake of this size [Nm];
  # viscous: [Nm s/rad]. 0 = ideal drives.
  joint_coulomb_friction: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  joint_viscous_friction: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
sensors:
  torque_noise_std: 0.0      # [Nm] std of Gaussian joint torque sensor noise (seeded by reset(seed)); 0 = none
  track_penetration: true    # record max penetration at every step (one getContactPoints call per step)
render:
  camera_distance: 0.45      # [m] TinyRenderer camera distance from the target (the hole entry)
  camera_yaw: 50.0           # [deg]
  camera_pitch: -25.0        # [deg]
  cache_dir: ""              # generated URDF/OBJ files; "" = <tmp>/eda_ros_sim_bridge
fixture:
  # "prisms": one convex hull per hole side (wall + chamfer + top), fastest for mesh pegs;
  # "boxes": wall, chamfer and top boxes per side (<= 15 per body). Costs: bench/sim_step.py.
  fixture_shapes: prisms
node:
  # Parameters of the sim_bridge ROS node (sim_bridge/node.py); ignored by SimConfig. Every key here and
  # above is a ROS parameter of the node (flat name), overridable with --ros-args -p name:=value.
  mode: realtime             # realtime: wall-clock paced 1 kHz thread; lockstep: one step per torque command
  command_timeout: 0.05      # [s] realtime: older command => gravity compensation only (drop-out, logged)
  rt_priority: 80            # realtime: SCHED_FIFO priority of the physics thread (1-99; 0 = normal scheduler;
                             #   needs root, CAP_SYS_NICE or an rtprio limit, else a warning and normal)
  wake_slice: 0.0001         # [s] realtime: longest sleep of the physics thread (0 = one sleep per step); a
                             #   virtual CPU idle for longer than its host's halt polling (~200 us) loses its
                             #   caches to the host and the next step costs ~3x
  idle_publish_rate: 10.0    # [Hz] lockstep: state rate before the first command (and after a reset)
  aux_publish_rate: 250.0    # [Hz] (<= 1/timestep) rate of /eda/external_wrench, /sim/contact_wrench, /sim/peg_pose, depth
  gui: false                 # PyBullet GUI window (needs a display)
  workpiece: square          # initial world (same fields as /sim/reset)
  hole_dx: 0.0               # [m]
  hole_dy: 0.0               # [m]
  hole_yaw: 0.0              # [rad]
  seed: 0                    # torque sensor noise seed
  observer_gain: 200.0       # [1/s] momentum observer of the external wrench estimate
  wrench_cutoff_hz: 20.0     # [Hz] low-pass of the external wrench estimate (0 = off)
