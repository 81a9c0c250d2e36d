"""
ROS-free vision: feature tracker, homography, eye-in-hand and eye-to-hand obstacle detection.

Modules: ``tracker`` (paper §5.1 pipeline), ``features`` (corners, SIFT, matching, robust
homography), ``obstacle_depth`` (RGB-D obstacle, §5.2.2), ``obstacle_memory`` (obstacle kept
out of the field of view), ``eye_to_hand`` (fixed-camera dot pattern and obstacle), ``config``
(``config/vision.yaml`` loaders) and ``synthetic`` (ground-truth renderings for tests and the
benchmark).
"""
