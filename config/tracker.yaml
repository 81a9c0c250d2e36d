# Camera / feature tracker (humanoid_vs_ros.nodes.tracker, hvs-tracker).
# In:  image_topic (sensor_msgs/Image rgb8 | bgr8 | mono8), camera_info_topic (CameraInfo),
#      target_image_topic (Image, transient_local, published once by the sim bridge) or
#      target_image_file; eye-to-hand optionally desired_dots_px instead of a target image.
# Out: /vs/homography (std_msgs/Float64MultiArray 3x3 G target -> current, label
#      G_cur_from_ref_px; empty data = lost), /vs/correspondences (Float64MultiArray [N, 4] rows
#      u_target, v_target, u_current, v_current), /vs/tracker_status (DiagnosticStatus).
# Tracking and dot-detection numbers are NOT repeated here: they are read from vision_config
# (config/vision.yaml, sections feature_tracker.tracker and feature_tracker.dot_pattern); the
# tracker's image size is taken from CameraInfo.
tracker:
  ros__parameters:
    use_sim_time: true                # follow /clock [-]
    configuration: eye_in_hand        # eye_in_hand (head camera, poster) | eye_to_hand (fixed camera, dots) [-]
    image_topic: ''                   # image topic; empty = /camera/front/image_raw | /fixed_camera/image_raw [-]
    camera_info_topic: ''             # CameraInfo topic; empty = /camera/front/camera_info | /fixed_camera/camera_info [-]
    target_image_topic: /vs/target_image  # target (reference) image, transient_local QoS [-]
    target_image_file: ''             # target image file (png, jpg) used instead of the topic; empty = topic [-]
    desired_dots_px: []               # eye-to-hand desired dot centres u0, v0, u1, v1, ... row-major; empty = detect in the target image [px]
    vision_config: ''                 # vision parameter file; empty = config/vision.yaml of the package [-]
    tick_source: clock                # clock (sim, /clock ticks) | timer (wall clock, real robot) [-]
    control_period: 0.0               # minimum time between two processed images; 0 = every tick with a new image [s], [0, 1]
    image_period: 0.0                 # camera period; > 0: each lockstep tick waits for its image (stamped in sim time) [s], [0, 10]
    upstream: []                      # nodes whose lockstep ack for the same tick is awaited first [-]
    ready_timeout: 0.05               # longest wait for upstream acks per tick (wall) [s], (0, 1]
