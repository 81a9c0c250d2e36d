# Obstacle detector (humanoid_vs_ros.nodes.obstacle_detector, hvs-obstacle-detector).
# In:  eye-in-hand: depth_topic (sensor_msgs/Image 32FC1 m | 16UC1 mm), depth_info_topic
#      (CameraInfo), optional depth_camera_pose_topic (PoseStamped in base_frame), odom_topic
#      (nav_msgs/Odometry, memory only); eye-to-hand: fixed_image_topic (Image rgb8 | bgr8),
#      fixed_info_topic (CameraInfo), optional fixed_camera_pose_topic (PoseStamped in world).
# Out: /obstacle (geometry_msgs/PointStamped in base_frame, z = 0; only while an obstacle is
#      known), /obstacle/status (DiagnosticStatus: visible | remembered | not visible | bad input).
# Detection numbers (ranges, floor/wall removal, clustering, colour ranges, memory forgetting) are
# NOT repeated here: they are read from vision_config (config/vision.yaml, section
# obstacle_detector); only memory on/off is set here.
obstacle_detector:
  ros__parameters:
    use_sim_time: true                # follow /clock [-]
    configuration: eye_in_hand        # eye_in_hand (head depth camera) | eye_to_hand (fixed camera) [-]
    depth_topic: /camera/depth/image_raw         # depth image topic [-]
    depth_info_topic: /camera/depth/camera_info  # depth CameraInfo topic [-]
    depth_camera_position_base: [0.02, 0.0, 0.566]  # depth optical centre in the base frame (base origin on the floor), as the MuJoCo NAO standing [m]
    depth_camera_pitch: 0.25          # depth camera pitch, positive looking down (14.3 deg, as the MuJoCo NAO) [rad], [-1.6, 1.6]
    depth_camera_yaw: 0.0             # depth camera yaw, positive to the left [rad], [-3.2, 3.2]
    depth_camera_pose_topic: ''       # PoseStamped of the depth optical frame in base_frame overriding the three above; empty = off [-]
    memory: false                     # keep an obstacle that left the field of view, moved with odometry (beyond the paper) [-]
    odom_topic: /odom                 # robot odometry for the memory [-]
    odom_timeout: 0.5                 # odometry older than this cannot move the memory: remembered obstacle dropped [s], (0, 10]
    fixed_image_topic: /fixed_camera/image_raw         # eye-to-hand fixed camera image topic [-]
    fixed_info_topic: /fixed_camera/camera_info        # eye-to-hand fixed camera CameraInfo topic [-]
    fixed_camera_position_world: [-0.5, 0.0, 2.6]     # fixed camera optical centre in the world frame [m]
    fixed_camera_rpy_world: [3.14159265, 0.0, -1.5707963]  # fixed optical frame orientation in the world, roll-pitch-yaw (xyz) [rad]
    fixed_camera_pose_topic: ''       # PoseStamped of the fixed optical frame in the world overriding the two above; empty = off [-]
    pattern_position_base: [0.0, 0.0, 0.55]  # dot pattern centre in the base frame, z = its height above the floor [m]
    pattern_yaw_base: 0.0             # yaw of the pattern's column axis from the base x axis [rad], [-3.2, 3.2]
    robot_yaw_hint_world: 0.0         # robot yaw expected at the first detection (resolves the grid's 180 deg ambiguity) [rad]
    base_frame: base_link             # frame_id of /obstacle (robot base: x forward, y left, z up) [-]
    vision_config: ''                 # vision parameter file; empty = config/vision.yaml of the package [-]
    tick_source: clock                # clock (sim, /clock ticks) | timer (wall clock, real robot) [-]
    control_period: 0.0               # minimum time between two processed images; 0 = every tick with a new image [s], [0, 1]
    image_period: 0.0                 # camera period; > 0: each lockstep tick waits for its image (stamped in sim time) [s], [0, 10]
    upstream: []                      # nodes whose lockstep ack for the same tick is awaited first [-]
    ready_timeout: 0.05               # longest wait for upstream acks per tick (wall) [s], (0, 1]
