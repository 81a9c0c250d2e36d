# Beyond the paper: eye-to-hand IBVS (20) with the TBG (tf = 39 s) and the smooth law (39)
# in the §5.2.1 setting (see s521_pbvs_eye_to_hand_smooth.yaml for the frames and the filters).
# Beyond the paper's printed law (test/core/test_e2h_loop_gain.py checks each by finite differences):
# * normal_prior / target_normal [0, 0, 1]: the pattern plane's normal in the convention of
#   humanoid_vs_ros.core.homography (n^T X = d > 0, from the camera looking down to the plane). With
#   [0, 0, -1] the decomposition took the other solution (robot pose in C, hence the twist
#   transform M of (18)-(19), off by the whole distance at the start), and L(H = I) built with it
#   would flip the translation rows (loop eigenvalue -1).
# * ibvs_interaction: at_goal. With eq. (12)'s L_hat = I the loop (24) through (19) and (4) has
#   the gain (1 + Z) / d = 1.90 (Z = 2.4 m depth of the base, d = 1.786 m) for translation and 2
#   for yaw instead of 1: near tf the doubled TBG gain (~2.6 1/s) against the walking lag made
#   the robot overshoot and step back (0.07 m off). With L(H = I) it is 1 +- 0.01 on the path.
# * m_star: the pattern centre at the goal (x = 0, y = -0.7789 m / 1.7861 m): (H - I) m* then is
#   the transfer of the point the ~30 px pattern measures best, not of the image centre 0.44 away.
# * walking_projection with weights (e_v,x, e_v,y, e_w,z) = 1, the other rows 0: e_w,x/y (and
#   e_v,z) come from the homography's perspective terms, which a 30 px pattern hardly measures
#   (+-0.06 at rest, a 0.1 bias of pattern tilt), and only roll/pitch could change them; in the
#   square 6-D solve of (24) they reached v_x, v_y through the 2.4 m lever arm (x 30-50 noise).
# * task_filter_window: 1.4 s (one gait cycle, as §5.1): the torso carrying the pattern sways
#   +-4 cm at the gait frequency, which the fixed camera sees as robot motion.
# * task_filter_time_constant: 0 (as s521 since the planar dot homography): once the projection
#   keeps the image noise out of /cmd_vel the low-pass only adds its lag to the 0.7 s of the
#   average; with it the robot overshot the goal by 0.015 m at t = 37 s and stepped back (final
#   0.015 m; 0.006 m without).
# * task_filter_walk: off. Measured multi-rate with the planar dot homography: 0.0031 m, position
#   and e within 2 % at 39.6 / 39.7 s without; 0.0036 m, 39.4 / 39.5 s with (both within the
#   targets), so the plain average stays.
# See open_loop_walk.yaml for the format.
experiment:
  description: 'beyond: IBVS eye-to-hand + TBG (tf = 39 s), obstacle, smooth'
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
      scheme: ibvs
      camera_info_topic: /fixed_camera/camera_info
      d_target: 1.7861                     # fixed camera to pattern plane at the goal [m]
      normal_prior: [0.0, 0.0, 1.0]      # n^T X = d > 0: camera -> pattern plane (see header) [-]
      target_normal: [0.0, 0.0, 1.0]     # same convention, for L(H = I) [-]
      ibvs_interaction: at_goal          # exact L at H = I (eq. (12) = identity: loop gain 1.9-2) [-]
      m_star: [0.0, -0.436]              # pattern centre at the goal, normalized (0, -0.7789 / 1.7861) [-]
      walking_projection: true           # law gets e fitted by (v_x, v_y, w_z) of (4) (see header) [-]
      walking_projection_weights: [1.0, 1.0, 0.0, 0.0, 0.0, 1.0]  # rows e_v,x e_v,y e_v,z e_w,x e_w,y e_w,z [-]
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
      lambda_o: 0.7                      # obstacle-task gain of (38)-(40) [1/s]
      transition_duration: 9.0           # smooth transition interval h_t [s]
      stale_timeout: 0.25                # a task arrives with each image (every 83 ms at 12 Hz) [s]
      max_linear: 0.1                    # NAO's forward walking capability [m/s]
      max_angular: 0.5                   # [rad/s]
      task_filter_time_constant: 0.0     # off: with the projection the image noise no longer reaches /cmd_vel, and its lag made the robot overshoot (see header) [s]
      obstacle_filter_time_constant: 0.3  # as s521_pbvs_eye_to_hand_smooth: low-pass of x_o [s]
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/robots/nao.yaml: removes the sway [s]
      upstream: [servo_controller, obstacle_detector]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
