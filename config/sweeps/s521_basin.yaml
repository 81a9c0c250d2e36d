# §5.2.1 eye-to-hand basin: the PBVS eye-to-hand TBG run (tf = 39 s) with the box obstacle, from
# 20 random starts around the §5.2.1 start (0, 0, 0): x in [-0.05, 0.25] m (1.35-1.65 m behind
# the goal at x = 1.6 m; the fixed camera sees the pattern from x = -0.2 m on), y in [-0.3, 0.3]
# m (the straight path passes either side of the box at (0.8, 0.1)), yaw in [-0.3, 0.3] rad; both
# laws (switching and smooth) from every start: 40 runs. Success: final error <= 0.01 m, the
# ground-truth position within 2 % by tf + 3 s, no fall. Decision: entering the security circle
# does not fail a run here -- in §5.2.1 both laws enter it and are pushed out (the paper's
# Fig. 12), the avoidance is judged by the closest approach, reported per run. See example.yaml.
description: §5.2.1 eye-to-hand basin, 20 random starts (x -0.05..0.25 m, y ±0.3 m, yaw ±0.3 rad) x 2 laws, tf = 39 s
experiment: s521_pbvs_eye_to_hand_smooth
runs: 20
seed: 1
set: {experiment.duration: 60.0}   # room for a re-timed tf (the arbiter publishes the tf it kept)
success: {final_position_error_max: 0.01, converged_within_s_of_tf: 3.0,
          outside_security_distance: false}
axes:
  start_pose: {uniform: [[-0.05, -0.3, -0.3], [0.25, 0.3, 0.3]]}
  arbiter.obstacle_mode: {values: [switching, smooth]}
