# The real robot's fingerprint of the square peg (eda-ros fingerprint STORE --reference this file):
# success rate [%] per bin of every parameter of Z in the authors' real campaign, published with the paper
# (6,561 trials on a KUKA LBR iiwa 14, one per cell of the same 3^8 grid as config/campaign.yaml, so
# 3^7 = 2187 trials per bin of each parameter). Rates as published, rounded to 0.1 %; the success counts
# per bin are not derivable exactly from them and are left out. damp_t / damp_r are the damping ratios
# xi_t / xi_r. Bins as in config/campaign.yaml: k_x..k_z in N/m, k_A..k_C in Nm/rad, damping ratios
# without unit. partial_pct: the partial-only rate [%] (partialSuccess without success: the peg past the
# partial depth, short of full depth), counted from the trial-by-trial log the authors published with
# their code (data/set1/parameters_square.txt, 6,561 rows) and rounded to 0.1 %.
fingerprint:
  source: >-
    the authors' real campaign published with the paper: 6,561 trials of the square peg on a KUKA
    LBR iiwa 14, one per cell of the 3^8 grid of section III-B
  shape: square
  success_pct: 9.8
  trials: 6561
  partial_pct: 24.6
  parameters:
    k_x: {bins: [[50, 300], [301, 700], [701, 1000]], success_pct: [13.2, 8.3, 8.0], trials: [2187, 2187, 2187],
         partial_pct: [19.8, 25.7, 28.2]}
    k_y: {bins: [[50, 300], [301, 700], [701, 1000]], success_pct: [11.8, 9.9, 7.9], trials: [2187, 2187, 2187],
         partial_pct: [23.0, 24.6, 26.1]}
    k_z: {bins: [[50, 300], [301, 700], [701, 1000]], success_pct: [0.3, 9.1, 20.1], trials: [2187, 2187, 2187],
         partial_pct: [29.9, 27.8, 16.0]}
    k_A: {bins: [[5, 10], [11, 80], [81, 200]], success_pct: [9.8, 9.0, 10.7], trials: [2187, 2187, 2187],
         partial_pct: [23.4, 25.8, 24.5]}
    k_B: {bins: [[5, 10], [11, 80], [81, 200]], success_pct: [0.0, 11.6, 17.9], trials: [2187, 2187, 2187],
         partial_pct: [0.0, 30.4, 43.3]}
    k_C: {bins: [[5, 10], [11, 80], [81, 200]], success_pct: [0.0, 6.7, 22.8], trials: [2187, 2187, 2187],
         partial_pct: [0.0, 37.7, 35.9]}
    damp_t: {bins: [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]], success_pct: [9.5, 9.9, 10.2], trials: [2187, 2187, 2187],
            partial_pct: [24.4, 25.3, 24.0]}
    damp_r: {bins: [[0.1, 0.3], [0.4, 0.7], [0.8, 0.9]], success_pct: [12.5, 9.6, 7.5], trials: [2187, 2187, 2187],
            partial_pct: [24.0, 24.3, 25.4]}
