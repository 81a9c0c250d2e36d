# Vision parameters (humanoid_vs_ros.vision). Loaded by humanoid_vs_ros.vision.config; the
# dataclass defaults mirror these values exactly (checked by test/test_vision_config.py).
feature_tracker:
  ros__parameters:
    tracker:
      image_width: 640                # expected image width (pixels); other sizes -> status lost
      image_height: 480               # expected image height (pixels)
      min_contrast: 4.0               # grey-level std below which an image is empty/black (grey levels)
      ref_max_corners: 800            # Shi-Tomasi corners kept on the target image (count)
      max_corners: 500                # Shi-Tomasi corners detected on a current image at re-init (count)
      corner_quality: 0.01            # goodFeaturesToTrack qualityLevel (fraction of the best corner score)
      corner_min_distance_px: 7.0     # minimum distance between corners (pixels)
      corner_block_size_px: 5         # corner detector block size (pixels)
      sift_ref_sizes_px: [3.0, 4.5, 6.75]  # SIFT keypoint sizes at which target corners are described (pixels)
      sift_size_px: 4.5               # SIFT keypoint size for current corners (pixels)
      ratio: 0.8                      # Lowe ratio test, best/second-best distance (dimensionless)
      cross_check: true               # keep mutual nearest neighbours only (bool)
      ransac_method: USAC_MAGSAC      # robust estimator: RANSAC, USAC_DEFAULT, USAC_MAGSAC, USAC_ACCURATE
      ransac_threshold_px: 2.5        # inlier threshold at re-initialisation (pixels)
      ransac_confidence: 0.999        # robust estimator confidence (probability)
      ransac_max_iters: 2000          # robust estimator iteration cap (count)
      refine_after_match: true        # refine matches by LK from the target warped by G (bool)
      lcn_window_px: 15               # local contrast normalization window before LK (pixels)
      lk_win_size_px: 15              # Lucas-Kanade window (pixels)
      lk_max_level: 3                 # LK pyramid levels above the base (count)
      lk_max_iters: 20                # LK iterations per level (count)
      lk_epsilon: 0.03                # LK convergence threshold (pixels)
      fb_max_level: 1                 # pyramid levels of the backward LK pass (count)
      fb_threshold_px: 1.0            # forward-backward error above which a track is dropped (pixels)
      track_ransac_threshold_px: 2.0  # inlier threshold of the per-frame homography (pixels)
      min_inliers: 50                 # fewer tracking inliers trigger re-initialisation (count)
      replenish_inliers: 150          # fewer inliers trigger an opportunistic re-detection (count)
      replenish_interval: 6           # minimum frames between opportunistic re-detections (frames)
      min_init_inliers: 30            # inliers needed to accept a re-initialisation (count)
      max_tracked: 250                # tracked points kept (count)
      max_scale_change: 4.0           # det(H) must lie in [1/x, x] (dimensionless)
      max_condition: 8.0              # maximum condition number of H (dimensionless)
      max_jump_px: 120.0              # max frame-to-frame displacement of the target frame's corners (pixels)
      lost_after_frames: 3            # consecutive failures after which the status is lost (frames)
    dot_pattern:
      rows: 3                         # dot rows of the eye-to-hand pattern (count)
      cols: 4                         # dot columns (count)
      min_area_px: 12.0               # smallest dot blob area (pixels^2)
      max_area_px: 20000.0            # largest dot blob area (pixels^2)
      min_circularity: 0.6            # blob circularity filter (dimensionless, 1 = circle)
      min_contrast: 4.0               # grey-level std below which the image is empty (grey levels)
      max_reference_error_px: 80.0    # max RMS distance of an ordering to the reference (pixels)
obstacle_detector:
  ros__parameters:
    depth:
      min_range_m: 0.5                # sensor minimum range along the ray (m)
      max_range_m: 3.5                # sensor maximum range along the ray (m)
      stride_px: 2                    # depth pixel subsampling (pixels)
      floor_method: ransac            # floor: 'pose' (z = 0 of the base) or 'ransac' (plane fit near it)
      floor_margin_m: 0.04            # points lower than this above the floor are floor (m)
      floor_search_m: 0.12            # height band searched for the floor plane (m)
      floor_max_tilt_rad: 0.15        # max floor-plane tilt from the base z axis (rad)
      max_height_m: 1.5               # points higher than this are ignored (m)
      wall_removal: true              # remove large vertical planes (the target wall) (bool)
      wall_margin_m: 0.05             # distance to a wall plane counted as wall (m)
      wall_min_width_m: 0.8           # a vertical plane this wide is a wall, not an obstacle (m)
      wall_min_fraction: 0.15         # fraction of the remaining points a wall must hold (fraction)
      max_walls: 2                    # walls removed at most (count)
      ransac_iters: 120               # RANSAC hypotheses for floor and wall (count)
      ransac_sample: 3000             # points scored per RANSAC hypothesis (count)
      cell_m: 0.04                    # ground grid cell for clustering (m)
      min_points: 25                  # points (after stride) for an obstacle cluster (count)
      min_valid_fraction: 0.01        # valid-return fraction below which the frame is invalid (fraction)
      max_radius_m: 0.5               # largest accepted fitted obstacle radius (m)
      top_exclusion_m: 0.03           # top band left out of the circle fit (m)
      border_px: 3                    # obstacle this close to the image border is truncated (pixels)
      seed: 0                         # RANSAC random seed (integer)
    memory:
      enabled: true                   # keep an obstacle that left the field of view (bool)
      forget_after_s: 15.0            # forget after this long without a sighting (s)
      max_distance_m: 5.0             # forget when farther than this from the robot (m)
      unseen_in_view_frames: 5        # forget after this many frames in view but not detected (frames)
    eye_to_hand:
      hsv_low: [0, 120, 70]           # obstacle colour range 1, lower HSV bound (OpenCV H 0-180, S, V 0-255)
      hsv_high: [10, 255, 255]        # obstacle colour range 1, upper HSV bound
      hsv_low2: [170, 120, 70]        # obstacle colour range 2 (red wraps around), lower HSV bound
      hsv_high2: [180, 255, 255]      # obstacle colour range 2, upper HSV bound
      min_area_px: 30.0               # smallest obstacle blob (pixels^2)
      centroid_height_m: 0.0          # height of the seen obstacle part whose centroid is located (m)
