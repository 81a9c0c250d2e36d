# §5.1 analogue on the Robotis OP3 (robot profile config/robots/op3.yaml): the same nodes, laws
# and settings as s51_ibvs_eye_in_hand_start_a.yaml (whose header gives the decisions), with the
# robot's data instead of NAO's:
# * scene op3_poster: the poster 5 cm above the OP3's head camera (0.461 m standing), as NAO's;
# * start 1.0 m behind the goal, 0.3 m to its right, turned 10 deg left (NAO's start A);
# * servo_controller camera_position_base / camera_pitch: the head camera in the base frame of the
#   standing OP3 (the scene at the goal: test/sim/test_op3.py), d_target likewise;
# * arbiter max_angular 0.25 rad/s: the OP3 turns 0.2 rad per 0.7 s step (x 0.9); max_linear as
#   NAO (its forward steps are NAO's); the WPG saturates the lateral speed to 0.029 m/s;
# * task_filter_window 1.4 s: the OP3's gait cycle is NAO's, 2 x (0.5 + 0.2) s.
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.1 analogue on the OP3: IBVS eye-in-hand + TBG (tf = 39 s), 1 m behind the goal'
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
  robot: op3
  scene: op3_poster
  start_pose: [0.0, -0.3, 0.17]          # x, y, yaw in the world [m, m, rad]
  goal_pose: [1.0, 0.0, 0.0]          # x, y, yaw in the world [m, m, rad]
  obstacles: []
  depth_hfov: 1.0123       # depth camera horizontal FOV (58 deg) for the figures' cones [rad]
nodes:
  sim_bridge:
    params:
      target_view: head                  # reference image: head camera with the robot at the goal
      camera_rate: 12.0                  # the paper's frame rate [Hz]
      depth_rate: 2.0                   # depth camera rate [Hz]
  walking_generator:
  tracker:
    params:
      configuration: eye_in_hand
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: ibvs
      ibvs_interaction: at_goal          # exact L at H = I (eq. (12) = identity: slow mode, see above)
      d_target: 1.568                    # camera-poster distance at the goal [m] (the scene at the goal)
      camera_position_base: [0.02325, 0.0, 0.4612]   # head camera in the base frame, OP3 standing [m]
      camera_pitch: 0.0                  # the OP3's camera is level (its trunk stays upright with the feed-forward) [rad]
      upstream: [tracker]                # same-tick pipeline: the homography of the image of t_k at t_k
      ready_timeout: 1.0                 # wait for the tracker's ack (determinism) [s]
  arbiter:
    params:
      configuration: eye_in_hand
      law: tbg                          # tbg (22)-(24) | exponential (7)
      obstacle_mode: none               # none | switching (24)<->(38) | smooth (39)-(40)
      tbg_duration: 39.0                 # tf - t0 [s]
      tbg_delta: 0.001                   # delta of (22) [-]
      lambda_exponential: 0.15           # gain of the exponential law (7) [1/s]
      security_distance: 0.5             # d_s of (32) [m]
      lambda_o: 0.7                      # obstacle-task gain of (38)-(40) [1/s]
      transition_duration: 9.0           # smooth transition interval h_t [s]
      stale_timeout: 0.25                # a task arrives with each image (every 83 ms at 12 Hz) [s]
      max_linear: 0.1                    # forward walking capability (0.08 m per 0.7 s step, x 0.9) [m/s]
      max_angular: 0.25                  # the OP3's turning capability (0.2 rad per step, x 0.9) [rad/s]
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/robots/op3.yaml: removes the sway [s]
      upstream: [servo_controller]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
