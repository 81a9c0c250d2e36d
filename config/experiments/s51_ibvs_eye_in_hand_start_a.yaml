# Paper §5.1, start a: visual control with the TBG, eye-in-hand IBVS, no obstacle (Figs. 6, 7).
# One of the three starts of Fig. 7 (hvs-reproduce). TBG t0 = 0, tf = 39 s, delta = 0.001; camera
# velocities from (24) with the IBVS task (11). Scene "poster"; goal: base at x = 1.0 m facing
# the poster. Decisions (README, decisions):
# * start A: 1.0 m behind the goal, 0.3 m to its right, turned 10 deg left (the paper does not print its initial poses).
# * L_hat = L(H = I) (servo_controller ibvs_interaction: at_goal): with (12)'s L_hat = I the loop
#   keeps a slow sideways/yaw mode that the TBG does not bring to zero at tf.
# * the law gets the gait-cycle average of e (arbiter task_filter_window: 1.4 s = 2 x (0.5 + 0.2) s
#   of config/robots/nao.yaml): it removes the head camera's gait sway, which the TBG gain near tf would
#   turn into lateral commands.
# * identity (eq. (12)) and task_filter_window: 0 reproduce the paper's law
#   (s51_ibvs_eye_in_hand_paper_law.yaml).
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.1 IBVS eye-in-hand + TBG (tf = 39 s) from start A'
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
  scene: poster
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
      d_target: 1.512                    # camera-poster distance at the goal [m] (the scene at the goal: test/sim/test_configs_consistency.py)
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
      max_linear: 0.1                    # NAO's forward walking capability [m/s]
      max_angular: 0.5                   # [rad/s]
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/robots/nao.yaml: removes the sway [s]
      upstream: [servo_controller]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
