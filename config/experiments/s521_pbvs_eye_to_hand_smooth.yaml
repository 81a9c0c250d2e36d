# Paper §5.2.1: eye-to-hand PBVS with an obstacle in the path and its security circle
# (smooth: the smooth transition law (39)-(40)), lambda_o = 0.7 (Figs. 8-12). Scene
# "eye_to_hand": a fixed camera 2.4 m
# above the floor at x = 0.8 m looks down on the dot pattern carried by the robot; a box
# obstacle (0.1 m) at (0.8, 0.1) lies between the start (0, 0, 0) and the goal (1.6, 0, 0).
# Decisions (lost in the extraction of §5.2.1): tf = 39 s (as §5.1), d_s = 0.5 m, transition
# interval 9 s (as §5.2.2). The servo's "pattern frame" is chosen equal to the robot base frame
# (origin on the floor under the torso): M of eq. (18) only needs T_base_pattern and the
# desired T_C_pattern in the SAME frame, so T_C_pattern* is the base at the goal seen from the
# fixed camera (base = torso on the floor, 0.029 m ahead of the goal_pose point when standing),
# computed from the scene (camera at (0.8, 0, 2.4), optical z down, image x =
# world -y, image y = world -x).
# The pattern's homography is the planar-motion one (config/vision.yaml, dot_pattern
# homography_model: planar): from 2.4 m the 8-parameter G of the ~30 px pattern measured its tilt
# to +-0.05-0.1 rad, and the decomposition turned that into centimetres of e (the runs ended
# 0.02-0.034 m off, e never within 2 %). The trunk carrying the pattern sways +-6 cm sideways at
# the gait frequency: the law gets the gait-cycle average of e (task_filter_window 1.4 s) with its
# 0.7 s lag replaced by the commanded walk (task_filter_walk), no low-pass of e.
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.2.1 PBVS eye-to-hand + TBG (tf = 39 s), obstacle, smooth'
  mode: lockstep
  tick_period: 0.01          # = WPG control period [s]
  duration: 45.0             # tf + 6 s [s]
  wall_timeout: 3600.0       # [s]
  ack_timeout: 2.0           # a 640 x 480 render + tracker re-init can take > 0.1 s on 2 busy cores [s]
  convergence_ratio: 0.02    # [-]
  convergence_hold: 0.0      # run to the end (the 2 % time is computed from the bag) [s]
  record:
    - /joint_states:sensor_msgs/msg/JointState
    - /fsr:std_msgs/msg/Float64MultiArray
    - /odom:nav_msgs/msg/Odometry
    - /wpg/status:diagnostic_msgs/msg/DiagnosticStatus
    - /vs/tracker_status:diagnostic_msgs/msg/DiagnosticStatus
    - /vs/correspondences:std_msgs/msg/Float64MultiArray   # Figs. 8 / 13 (image points)
    - /camera/depth/camera_info:sensor_msgs/msg/CameraInfo
    - /obstacle/status:diagnostic_msgs/msg/DiagnosticStatus
geometry:                  # stated once; hvs-experiment gives each to the nodes that take it
  scene: eye_to_hand
  start_pose: [0.0, 0.0, 0.0]          # x, y, yaw in the world [m, m, rad]
  goal_pose: [1.6, 0.0, 0.0]          # x, y, yaw in the world [m, m, rad]
  obstacles:               # ground truth for metrics/figures (position [m], radius [m])
    - {name: block, position: [0.8, 0.1], radius: 0.07}
nodes:
  sim_bridge:
    params:
      target_view: fixed                 # reference image: fixed camera with the robot at the goal
      camera_rate: 2.0                   # head camera unused here: recorded at 2 Hz only [Hz]
      depth_rate: 0.0                    # no depth sensor in eye-to-hand [Hz]
      fixed_camera_rate: 12.0            # fixed top camera [Hz]
  walking_generator:
  tracker:
    params:
      configuration: eye_to_hand         # dots of the pattern on the robot, fixed camera
  obstacle_detector:
    params:
      configuration: eye_to_hand         # obstacle colour blob + robot pose from the fixed camera
      fixed_camera_position_world: [0.8, 0.0, 2.4]   # scene eye_to_hand fixed camera [m]
      fixed_camera_rpy_world: [3.141593, 0.0, -1.570796]  # looking down, image top = world +x [rad]
      pattern_position_base: [-0.05, 0.0, 0.6119]    # dot pattern centre above the base [m]
      robot_yaw_hint_world: 0.0          # the start yaw [rad]
  servo_controller:
    params:
      configuration: eye_to_hand
      scheme: pbvs
      camera_info_topic: /fixed_camera/camera_info
      d_target: 1.7861                     # fixed camera to pattern plane at the goal [m]
      normal_prior: [0.0, 0.0, 1.0]      # n^T X = d > 0 from the camera looking down to the pattern plane ([0, 0, -1] picks the other decomposition: robot pose in C off by the whole distance) [-]
      target_normal: [0.0, 0.0, 1.0]     # same convention [-]
      pattern_position_base: [0.0, 0.0, 0.0]      # pattern frame := base frame (see header)
      pattern_rpy_base: [0.0, 0.0, 0.0]           # [rad]
      desired_pattern_position_camera: [0.0, -0.8289, 2.4]  # base at the goal in the fixed camera [m]
      desired_pattern_rpy_camera: [3.141593, 0.0, -1.570796]  # [rad]
      upstream: [tracker]
      ready_timeout: 1.0                 # [s]
  arbiter:
    params:
      configuration: eye_to_hand
      law: tbg                          # tbg (22)-(24) | exponential (7)
      obstacle_mode: smooth               # none | switching (24)<->(38) | smooth (39)-(40)
      tbg_duration: 39.0                 # tf - t0 [s]
      tbg_delta: 0.001                   # delta of (22) [-]
      lambda_exponential: 0.15           # gain of the exponential law (7) [1/s]
      security_distance: 0.5             # d_s of (32) [m]
      slide_gain: 1.5                    # two-row obstacle task: the circle's tangent takes 1.5 x the approach speed the obstacle task removes; without it a start 0.2 m left parks on the circle for 30 s (hierarchy.slide_law; beyond the paper) [-]
      clearance_margin: 0.08             # task regulated to d_s + 0.08 m: the trunk sways +-6 cm about its mean path (beyond the paper) [m]
      lambda_o: 0.7                      # obstacle-task gain of (38)-(40) [1/s]
      transition_duration: 9.0           # smooth transition interval h_t [s]
      task_filter_time_constant: 0.0     # off: with the planar homography the pose noise is ~1 mm; the sway is the average's [s]
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/robots/nao.yaml: removes the +-6 cm trunk sway [s]
      task_filter_walk: true             # the average's W/2 lag replaced by the change the commanded walk predicts (core/filters.py) [-]
      obstacle_filter_time_constant: 0.3  # low-pass of the obstacle position (arbiter.py): torso sway +/-0.04 m and a new position each image [s]
      stale_timeout: 0.25                # a task arrives with each image (every 83 ms at 12 Hz) [s]
      max_linear: 0.1                    # NAO's forward walking capability [m/s]
      max_angular: 0.5                   # [rad/s]
      upstream: [servo_controller, obstacle_detector]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
