# §5.1 analogue on the Robotis OP3 from 10 random starts in x in [-0.2, 0.2] m (0.8-1.2 m behind
# the goal at x = 1 m), y in [-0.3, 0.3] m, yaw in [-0.2, 0.2] rad. Chosen narrower than NAO's
# basin (s51_basin.yaml) before any run: the OP3 walks sideways at 0.029 m/s (NAO 0.046) and its
# camera sees 55.8 deg across (NAO 60.9 deg); NAO's region turned out 10/10 too
# (op3_s51_basin_wide.yaml). Success as §5.1: final error <= 0.02 m, ground-truth position within 2 %
# by tf + 3 s, no fall. See example.yaml.
description: OP3 §5.1 analogue, 10 random starts (x ±0.2 m, y ±0.3 m, yaw ±0.2 rad), tf = 39 s
experiment: op3_s51_ibvs_eye_in_hand
runs: 10
seed: 1
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  start_pose: {uniform: [[-0.2, -0.3, -0.2], [0.2, 0.3, 0.2]]}
