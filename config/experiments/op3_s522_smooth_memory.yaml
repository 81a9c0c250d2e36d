# §5.2.2 analogue on the Robotis OP3 (robot profile config/robots/op3.yaml): smooth transitions
# with the obstacle memory, as s522_ibvs_eye_in_hand_smooth_memory.yaml (whose header gives the
# decisions), with the robot's data instead of NAO's: scene op3_eye_in_hand_s522 (poster at the
# OP3 camera's height, the tube scaled to 0.40 m), the head and depth cameras in the base frame of
# the standing OP3 and d_target (the scene at the goal: test/sim/test_configs_consistency.py),
# arbiter max_angular 0.25 rad/s (0.2 rad per step, x 0.9). d_s = 0.5 m, tf = 46 s as NAO's.
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.2.2 analogue on the OP3: IBVS eye-in-hand + TBG (tf = 46 s), tube, smooth + memory'
  mode: lockstep
  tick_period: 0.01          # = WPG control period [s]
  duration: 80.0             # tf + 34 s: the detour delays the OP3 (it steps sideways at 0.029 m/s, NAO 0.046) and the arbiter re-times tf, to 61.6 s for this tube and up to 71.4 s in the tube sweep; the run ends after it [s]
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
  robot: op3
  scene: op3_eye_in_hand_s522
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
      depth_camera_position_base: [0.029, 0.0, 0.4864]   # depth camera in the base frame, OP3 standing [m]
      depth_camera_pitch: 0.25           # the profile's depth camera pitch [rad]
      upstream: [servo_controller]       # with memory: the drift-free base pose of the frame (/vs/base_pose) is there at its tick
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: ibvs
      ibvs_interaction: at_goal          # exact L at H = I, as §5.1 (eq. (12) leaves a slow mode)
      d_target: 1.568                    # camera-poster distance at the goal [m]
      camera_position_base: [0.02325, 0.0, 0.4612]   # head camera in the base frame, OP3 standing [m]
      camera_pitch: 0.0                  # level [rad]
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
      max_linear: 0.1                    # forward walking capability (0.08 m per 0.7 s step, x 0.9) [m/s]
      max_angular: 0.25                  # the OP3's turning capability (0.2 rad per step, x 0.9) [rad/s]
      task_filter_window: 1.4            # gait-cycle average of e (head-camera sway), as §5.1 [s]
      upstream: [servo_controller, obstacle_detector]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
