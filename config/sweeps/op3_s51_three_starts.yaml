# §5.1 analogue on the Robotis OP3 from three starts about 1 m behind the goal (x = 1 m): NAO's
# start A (0, -0.3, 0.17), one to the left turned right, one nearer and straight. Success as
# §5.1: final error <= 0.02 m, ground-truth position within 2 % by tf + 3 s, no fall. See
# example.yaml.
description: OP3 §5.1 analogue, three starts (tf = 39 s)
experiment: op3_s51_ibvs_eye_in_hand
runs: 1
seed: 1
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  start_pose: {values: [[0.0, -0.3, 0.17], [-0.1, 0.25, -0.15], [0.15, 0.1, 0.0]]}
