# §5.1 under sensor faults (start A, tf = 39 s, the fault injector between the sim bridge and
# perception, config/experiments/s51_ibvs_eye_in_hand_faults.yaml): Gaussian pixel noise,
# random frame drops and wrong intrinsics at three levels each, from t = 0.5 s to the end, and
# the fault-free run through the same injector. Success: final error <= 0.02 m, position
# within 2 % by tf + 3 s, no fall. See example.yaml.
description: §5.1 start A under pixel noise, frame drops, wrong intrinsics (3 levels each)
experiment: s51_ibvs_eye_in_hand_faults
runs: 1
seed: 0
success: {final_position_error_max: 0.02, converged_within_s_of_tf: 3.0}
axes:
  fault_injector.faults:
    values:
      - '[]'
      - '[{type: pixel_noise, sigma: 1.0, start: 0.5}]'
      - '[{type: pixel_noise, sigma: 2.5, start: 0.5}]'
      - '[{type: pixel_noise, sigma: 5.0, start: 0.5}]'
      - '[{type: frame_drop, probability: 0.1, start: 0.5}]'
      - '[{type: frame_drop, probability: 0.3, start: 0.5}]'
      - '[{type: frame_drop, probability: 0.5, start: 0.5}]'
      - '[{type: wrong_intrinsics, focal_scale: 1.03, dcx: 7.0, dcy: -7.0, start: 0.5}]'
      - '[{type: wrong_intrinsics, focal_scale: 1.06, dcx: 13.0, dcy: -13.0, start: 0.5}]'
      - '[{type: wrong_intrinsics, focal_scale: 1.1, dcx: 20.0, dcy: -20.0, start: 0.5}]'
