# §5.2.2 tube positions, widened: the smooth law (39)-(40) with the RGB-D tube detector and the
# obstacle memory, 30 random tube positions x in [0.6, 1.05] m, y in [-0.4, 0.45] m, every
# centre at least 0.53 m from the goal's torso (1.578, 0.0) (the goal stays reachable outside
# d_s = 0.5 m and its 0.03 m margin). The start is (0, 0, 0), the goal (1.55, 0, 10 deg), tf =
# 46 s. A detour may delay the robot: the arbiter then re-times the TBG (tbg_tf on
# /vs/arbiter_status), so the runs last 64 s (tf + 18 s) and success is judged against the
# published tf. Success: position within 2 % by the published tf + 3 s (and to the end), final
# error <= 0.02 m, no fall, never inside d_s. See example.yaml.
description: §5.2.2 smooth + memory, 30 random tube positions (x 0.6-1.05 m, y -0.4-0.45 m)
experiment: s522_ibvs_eye_in_hand_smooth_memory
runs: 30
seed: 5
set:
  experiment.duration: 64.0
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  obstacles.tube.x: {uniform: [0.6, 1.05]}
  obstacles.tube.y: {uniform: [-0.4, 0.45]}
keep_out:
  - {keys: [obstacles.tube.x, obstacles.tube.y], centre: [1.578, 0.0], radius: 0.53}
