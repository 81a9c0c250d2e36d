# Paper §5.2.2: eye-in-hand IBVS with the RGB-D sensor (smooth, obstacle memory on (beyond the paper: the obstacle leaving the view is kept)), Figs. 13-17. Scene
# "eye_in_hand_s522": reference image taken 1.55 m ahead and 10 deg rotated from the initial pose
# (goal (1.55, 0, 0.1745)), a 0.44 m tube 0.9 m ahead (0.12 m to the left), d_s = 0.50 m,
# lambda_o = 0.7, TBG t0 = 0, tf = 46 s, delta = 0.001, transition interval 9 s; visual-task
# velocities with L_hat = L(H = I) and the gait-cycle average of e as in §5.1 (eq. (12), L_hat = I,
# and task_filter_window 0 reproduce the paper's law; with them the runs ended 5-11 cm off).
# The depth camera runs at the image rate (12 Hz) and
# the obstacle detector is an upstream of the arbiter (same-tick obstacle).
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.2.2 IBVS eye-in-hand + TBG (tf = 46 s), tube, smooth_memory'
  mode: lockstep
  tick_period: 0.01          # = WPG control period [s]
  duration: 52.0             # tf + 6 s [s]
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
    - /vs/base_pose:geometry_msgs/msg/PoseStamped          # the servo's drift-free base pose (the memory's anchor)
geometry:                  # stated once; hvs-experiment gives each to the nodes that take it
  scene: eye_in_hand_s522
  start_pose: [0.0, 0.0, 0.0]          # x, y, yaw in the world [m, m, rad]
  goal_pose: [1.55, 0.0, 0.17453]          # x, y, yaw in the world [m, m, rad]
  obstacles:               # ground truth for metrics/figures (position [m], radius [m])
    - {name: tube, position: [0.9, 0.12], radius: 0.05}
  depth_hfov: 1.0123       # depth camera horizontal FOV (58 deg) for the figures' cones [rad]
nodes:
  sim_bridge:
    params:
      target_view: head                  # reference image: head camera with the robot at the goal
      camera_rate: 12.0                  # the paper's frame rate [Hz]
      depth_rate: 12.0                   # depth camera rate [Hz]
  walking_generator:
  tracker:
    params:
      configuration: eye_in_hand
  obstacle_detector:
    params:
      configuration: eye_in_hand         # head RGB-D sensor (depth image)
      memory: true                      # obstacle memory (beyond the paper) [-]
      upstream: [servo_controller]       # with memory: the drift-free base pose of the frame (/vs/base_pose) is there at its tick
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: ibvs
      ibvs_interaction: at_goal          # exact L at H = I, as §5.1 (eq. (12) leaves a slow mode)
      d_target: 1.512                    # camera-poster distance at the goal [m] (the scene at the goal: test/sim/test_configs_consistency.py)
      upstream: [tracker]                # same-tick pipeline: the homography of the image of t_k at t_k
      ready_timeout: 1.0                 # wait for the tracker's ack (determinism) [s]
  arbiter:
    params:
      configuration: eye_in_hand
      law: tbg                          # tbg (22)-(24) | exponential (7)
      obstacle_mode: smooth               # none | switching (24)<->(38) | smooth (39)-(40)
      tbg_duration: 46.0                 # tf - t0 [s]
      tbg_delta: 0.001                   # delta of (22) [-]
      lambda_exponential: 0.15           # gain of the exponential law (7) [1/s]
      security_distance: 0.5             # d_s of (32) [m]
      lambda_o: 0.7                      # obstacle-task gain of (38)-(40) [1/s]
      transition_duration: 9.0           # smooth transition interval h_t [s]
      slide_gain: 1.5                    # two-row obstacle task: the circle's tangent takes 1.5 x the approach speed the obstacle task removes (hierarchy.slide_law; beyond the paper) [-]
      clearance_margin: 0.08             # task regulated to d_s + 0.08 m: the base sways up to 5 cm about its mean path when stepping sideways, plus lag (beyond the paper) [m]
      approach_limit: true               # outside the circle approach no faster than e_o_dot = -lambda_o e_o (with activation_margin)
      activation_margin: 0.25            # ramp starts at d_s + clearance + 0.25 m: > approach_during_ramp(0.045 m/s, 9 s) = 0.2 m, h_t = 1 before the circle (beyond the paper) [m]
      stale_timeout: 0.25                # a task arrives with each image (every 83 ms at 12 Hz) [s]
      max_linear: 0.1                    # NAO's forward walking capability [m/s]
      max_angular: 0.5                   # [rad/s]
      task_filter_window: 1.4            # gait-cycle average of e (head-camera sway), as §5.1 [s]
      upstream: [servo_controller, obstacle_detector]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
