# Algorithm 1 over the grid of config/campaign.yaml with the hole pose fixed at (1, -1) mm and 1 deg,
# where Z alone decides a trial: the store bench/active_learning.py measures active learning on
# (docs/benchmarks.md, "Active learning").
# eda-ros campaign --shape square --config config/campaign_fixed_hole.yaml --out DIR
campaign:
  sequence: algorithm1
  seed: 0
  samples_per_cell: 1
  # grid: every key in a seeded order; active: the most uncertain keys under the current model
  strategy: grid
  # hole displacement [mm] and yaw [deg], fixed (see config/campaign.yaml for the alternatives)
  hole_offset_mm: [1.0, -1.0]
  hole_yaw_deg: 1.0
  # strategy active: the stratified first batch [trials], then batches of workers x batch_per_worker
  active:
    initial_trials: 64
    batch_per_worker: 4
  # fixed Algorithm 1 overrides of every trial (eda-ros campaign --set adds to them). A key whose every
  # entry the parameters set per trial (align_stiffness, align_damping here) is refused: Z would replace
  # it; of a key they set in part (e.g. only k_A), Z replaces those entries and the others stay
  overrides: {}
  parameters:
    k_x: {bins: [[50, 300], [301, 700], [701, 1000]]}      # N/m
    k_y: {bins: [[50, 300], [301, 700], [701, 1000]]}      # N/m
    k_z: {bins: [[50, 300], [301, 700], [701, 1000]]}      # N/m
    k_A: {bins: [[5, 10], [11, 80], [81, 200]]}            # Nm/rad
    k_B: {bins: [[5, 10], [11, 80], [81, 200]]}            # Nm/rad
    k_C: {bins: [[5, 10], [11, 80], [81, 200]]}            # Nm/rad
    damp_t: {bins: [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]}   # damping ratio, translation
    damp_r: {bins: [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]]}   # damping ratio, rotation
