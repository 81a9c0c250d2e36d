# ---------------------------------------------------------------------------------------------
# Sweep files for hvs-sweep (this one doubles as the README of the format).
#
#   hvs-sweep example --out DIR [--workers N] [--backend local|ray] [--address ADDR]
#   hvs-sweep example --check            # validate every sample and list its overrides
#   hvs-sweep --list                     # list config/sweeps/*.yaml
#
# Every sample is an ordinary hvs-experiment run of the base experiment with overrides (the
# --set KEY=VALUE grammar of config/experiments/open_loop_walk.yaml: experiment.<setting>,
# geometry.<key> or start_pose/goal_pose/scene, <node>.<param>, and the scene-file values
# poster.<field> (poster.image: a PNG/JPEG of your own), obstacles.<name>.<field>, ...), into
# DIR/runs/<id>. A second call with the same file and DIR reuses the finished runs and redoes
# the rest (--runs N runs the first N random samples only; sample i does not depend on N).
# Bags keep everything but the camera images unless --keep-images.
# Results: DIR/sweep.json (every run's overrides, metrics.json values, success and why not;
# summary: success rate with its Wilson 95 % interval, percentiles of final error and 2 % time,
# the same per value of each "values" axis), DIR/sweep.md (the tables), DIR/figures/ (basin.png
# for a start_pose axis, histograms.png, obstacle_distance.png for an obstacles.* axis).
# ---------------------------------------------------------------------------------------------
description: example -- §5.1 from 10 random starts x 3 procedural posters (30 runs of 45 s)
experiment: s51_ibvs_eye_in_hand           # base experiment (config/experiments name or path)
runs: 10                                   # random samples of the uniform axes (the values axes
                                           # multiply: 10 x 3 = 30 runs); 1 without a uniform axis
seed: 1                                    # draw i uses numpy default_rng([seed, i])
set:                                       # overrides of every run (optional)
  arbiter.tbg_duration: 39.0
success:                                   # (defaults shown) plus: the run ended normally
  final_position_error_max: 0.02           # final ground-truth distance to the goal <= [m]
  converged_within_s_of_tf: 3.0            # 2 % time <= tf + this [s]
  convergence: position                    # position (ground truth) | task (task error e)
  no_fall: true                            # a fall fails the run
  outside_security_distance: true          # closer than d_s to an obstacle centre fails it
axes:                                      # each: {uniform: [low, high]} or {values: [...]}
  start_pose: {uniform: [[-0.4, -0.5, -0.35], [0.4, 0.5, 0.35]]}   # per-component bounds
  poster.seed: {values: [7, 11, 31]}
  # e.g. start_pose: {values: [[0, -0.3, 0.17], [0.1, 0.2, -0.1]]}
  #      obstacles.tube.y: {uniform: [-0.2, 0.3]}
  #      fault_injector.faults: {values: ['[]', '[{type: pixel_noise, sigma: 2.0}]']}
