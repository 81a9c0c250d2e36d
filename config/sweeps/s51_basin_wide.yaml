# §5.1 basin, wider region: where does convergence at tf end? The IBVS eye-in-hand TBG run
# (tf = 39 s) from random starts in x in [-0.6, 0.4] m (0.6-1.6 m behind the goal at x = 1 m),
# y in [-1.0, 1.0] m, yaw in [-0.7, 0.7] rad (the poster, 1.2 m wide at x = 2.6 m, leaves the
# head camera's 61 deg field of view over part of this region). Success as s51_basin.yaml:
# final error <= 0.02 m, ground-truth position within 2 % by tf + 3 s, no fall. See example.yaml.
description: §5.1 wide basin, 30 random starts (x -0.6..0.4 m, y ±1.0 m, yaw ±0.7 rad), tf = 39 s
experiment: s51_ibvs_eye_in_hand
runs: 30
seed: 3
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  start_pose: {uniform: [[-0.6, -1.0, -0.7], [0.4, 1.0, 0.7]]}
