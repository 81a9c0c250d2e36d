# §5.1 convergence basin: the IBVS eye-in-hand TBG run (tf = 39 s) from 50 random starts in
# x in [-0.4, 0.4] m (0.6-1.4 m behind the goal at x = 1 m), y in [-0.5, 0.5] m, yaw in
# [-0.35, 0.35] rad (the issue's region; start A is (0, -0.3, 0.17)). Success: final error
# <= 0.02 m, ground-truth position within 2 % by tf + 3 s, no fall. See example.yaml.
description: §5.1 basin, 50 random starts (x ±0.4 m, y ±0.5 m, yaw ±0.35 rad), tf = 39 s
experiment: s51_ibvs_eye_in_hand
runs: 50
seed: 1
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  start_pose: {uniform: [[-0.4, -0.5, -0.35], [0.4, 0.5, 0.35]]}
