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
  urdf: eda_ros/resources/urdf/iiwa14.urdf   # relative to the source tree root; peg geometry inserted per workpiece
  # [rad] home: peg vertical (tip z = world -z, tip x = world -x), tip 40 mm above the nominal hole entry,
  # arm in the x-z plane, elbow up, cond(J_tip) = 8.3, joint 4 at -90 deg (0.53 rad from its limit).
  # Obtained offline with `python -m sim_bridge.home_pose` (Pinocchio Gauss-Newton IK on joints 2, 4, 6, 7).
  q_home: [0.0, 0.765942938, 0.0, -1.568784421, 0.0, 0.806865295, 0.0]
scene:
  hole_position: [0.58, 0.0, 0.15]   # [m] nominal hole entry centre (top surface) in the world / robot base frame
  table_half_extents: [0.3, 0.4, 0.025]  # [m] table box; its top carries the fixture
workpieces:
  workpieces_file: config/workpieces.yaml
contact:
  lateral_friction: 0.3      # [-] Coulomb coefficient peg-fixture/table (PLA on PLA ~0.3); set on the peg, fixture = 1
                             #     (Bullet multiplies the pair's coefficients)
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
