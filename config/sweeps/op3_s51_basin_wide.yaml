# §5.1 analogue on the Robotis OP3 from 10 random starts in NAO's basin region (s51_basin.yaml):
# x in [-0.4, 0.4] m (0.6-1.4 m behind the goal), y in [-0.5, 0.5] m, yaw in [-0.35, 0.35] rad:
# how far the narrower OP3 region of op3_s51_basin.yaml can be widened. Success as §5.1. See
# example.yaml.
description: OP3 §5.1 analogue, 10 random starts in NAO's basin region, tf = 39 s
experiment: op3_s51_ibvs_eye_in_hand
runs: 10
seed: 1
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  start_pose: {uniform: [[-0.4, -0.5, -0.35], [0.4, 0.5, 0.35]]}
