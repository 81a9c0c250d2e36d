# §5.2.2 analogue on the Robotis OP3: smooth law (39)-(40) with the obstacle memory, the 0.40 m
# tube at 10 random positions (x in [0.7, 1.0] m, y in [-0.15, 0.3] m, the region of NAO's
# s522_tube.yaml; the experiment's tube is at (0.9, 0.12)), start (0, 0, 0), goal (1.55, 0,
# 10 deg). Success: position within 2 % by tf + 3 s (tf = 46 s), final error <= 0.02 m, no fall,
# never inside d_s = 0.5 m. See example.yaml.
description: OP3 §5.2.2 analogue, smooth + memory, 10 random tube positions, tf = 46 s
experiment: op3_s522_smooth_memory
runs: 10
seed: 2
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  obstacles.tube.y: {uniform: [-0.15, 0.3]}
  obstacles.tube.x: {uniform: [0.7, 1.0]}
