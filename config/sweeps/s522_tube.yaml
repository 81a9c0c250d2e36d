# §5.2.2 tube positions: the smooth law (39)-(40) with the RGB-D tube detector, 20 random tube
# positions (x in [0.7, 1.0] m, y in [-0.15, 0.3] m; the paper's run has (0.9, 0.12), the start
# is (0, 0, 0), the goal (1.55, 0, 10 deg), so d_s = 0.5 m never holds the goal) without and with
# the obstacle memory (the same 20 positions for both). Success: converged (position within 2 %
# by tf + 3 s, tf = 46 s), final error <= 0.05 m, no fall, never inside d_s. See example.yaml.
description: §5.2.2 smooth law, 20 random tube positions x obstacle memory off/on, tf = 46 s
experiment: s522_ibvs_eye_in_hand_smooth
runs: 20
seed: 2
success: {final_position_error_max: 0.05, converged_within_s_of_tf: 3.0}
axes:
  obstacles.tube.y: {uniform: [-0.15, 0.3]}
  obstacles.tube.x: {uniform: [0.7, 1.0]}
  obstacle_detector.memory: {values: [false, true]}
