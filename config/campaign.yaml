# Parameter campaign of section III-B (eda-ros campaign): Z = (K_x, K_y, K_z, K_A, K_B, K_C, xi_t, xi_r),
# the impedance of the sequence's alignment and insertion (align_stiffness = [k_x, k_y, k_z, k_A, k_B, k_C],
# align_damping = [damp_t]*3 + [damp_r]*3). One cell per combination of bins (3^8 = 6,561), each value
# uniform inside its bin, seeded per trial key (cell, sample). Parameters left out keep the sequence's
# config file. Changing what decides a trial (sequence, parameters, bins, samples_per_cell, seed, hole,
# overrides, simulator) changes the configuration hash: a store of another configuration is refused.
# strategy and active only choose which keys run, not what a key runs, so a grid and an active run may
# share a store.
campaign:
  seed: 0
  samples_per_cell: 1
  # grid: every key in a seeded order; active: the most uncertain keys under the current model
  strategy: grid
  # the sequence of every trial: protocol (the authors' real-robot campaign protocol,
  # config/campaign_protocol.yaml) or algorithm1 (config/algorithm1.yaml)
  sequence: protocol
  # hole displacement from the taught pose [mm]: fixed [dx, dy], or {uniform: [low, high]} drawn per
  # trial for dx and dy (seeded by the trial key); within +-5 mm. Yaw of the hole about its axis [deg]:
  # a number or {uniform: [low, high]}; within +-0.2 rad (11.459 deg). The real campaign ran on one
  # workpiece at its taught pose: fixed [0, 0], yaw 0.
  hole_offset_mm: [0.0, 0.0]
  hole_yaw_deg: 0.0
  # strategy active: the stratified first batch [trials], then batches of workers x batch_per_worker
  active:
    initial_trials: 64
    batch_per_worker: 4
  # fixed overrides of the sequence's parameters in every trial (eda-ros campaign --set adds to them).
  # A key whose every entry the parameters set per trial (align_stiffness, align_damping here) is
  # refused: Z would replace it; of a key they set in part (e.g. only k_A), Z replaces those entries and
  # the others stay
  overrides: {}
  # simulator settings over config/sim_bridge.yaml for every trial (flat keys of SimConfig). Fitted to
  # the real square campaign's fingerprint (docs/campaign_protocol.md, Calibration): the drive friction,
  # 2.9 Nm at joint 1, the other joints scaled by their rated torque, joints 5-7 x 1.0, and the peg's
  # Coulomb coefficient against fixture and table, 0.15; the best of the candidates of
  # `python bench/calibrate_sim.py --trials 300` with the protocol's insert_start=measured, confirmed on
  # the full grid (2026-12-22; docs/benchmarks.md, Calibration)
  simulator:
    joint_coulomb_friction: [2.9, 2.9, 1.595, 1.595, 0.9969, 0.3625, 0.3625]
    lateral_friction: 0.15
  parameters:
    k_x: {bins: [[50, 300], [301, 700], [701, 1000]]}      # N/m
    k_y: {bins: [[50, 300], [301, 700], [701, 1000]]}      # N/m
    k_z: {bins: [[50, 300], [301, 700], [701, 1000]]}      # N/m
    k_A: {bins: [[5, 10], [11, 80], [81, 200]]}            # Nm/rad
    k_B: {bins: [[5, 10], [11, 80], [81, 200]]}            # Nm/rad
    k_C: {bins: [[5, 10], [11, 80], [81, 200]]}            # Nm/rad
    damp_t: {bins: [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]}   # damping ratio, translation
    damp_r: {bins: [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]}   # damping ratio, rotation
