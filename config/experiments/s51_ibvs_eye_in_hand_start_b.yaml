# Paper §5.1, start b: visual control with the TBG, eye-in-hand IBVS, no obstacle (Figs. 6, 7).
# Same structure as s51_ibvs_eye_in_hand.yaml (start A, by the loop helper); this file is one of
# the three starts of Fig. 7 run by hvs-reproduce (start a = that file's pose A). TBG t0 = 0,
# tf = 39 s, delta = 0.001; camera velocities from (24) with the IBVS task (11) and L_hat the
# exact interaction matrix at the goal (servo_controller ibvs_interaction: at_goal), the TBG law
# fed with the gait-cycle average of e (arbiter task_filter_window: 1.4 s). Scene "poster";
# goal: base at x = 1.0 m facing the poster (head camera 1.55 m from it).
# Start B (decision: the paper does not print its initial poses): the mirror image of A: 0.3 m left, turned 10 deg right.
# Decisions (measured, full lockstep runs; the acc helper):
# * L_hat = I of eq. (12) leaves L L_hat^-1 with a slow eigenvalue (~0.27 near the goal: the
#   sideways offset and the yaw error nearly cancel in e_v,x, and the TBG's 1/(1-h) only
#   compensates an eigenvalue of 1), so ||e(tf)|| / ||e0|| ~ (delta/(1+delta))^0.27 ~ 0.16-0.2
#   and the robot ended 0.10-0.11 m off. With L_hat = L(H = I) every mode converges at tf.
# * The head camera sways +-6-8 cm with the 1.4 s gait cycle; near tf the TBG gain (~1.3 1/s)
#   turned that into +-0.09 m/s lateral commands in phase with the sway. A causal 1.4 s boxcar
#   of e (humanoid_vs_ros.task_filter) removes it; the law (24) itself is unchanged.
# * identity (eq. (12)) and task_filter_window: 0 remain available to reproduce the paper's law.
# * Measured (this file, lockstep): final position error 0.4 cm, yaw 0.004 rad,
#   ||e(end)||/||e0|| = 1.2 %, 2 % time 40.9 s (the robot stops ~1.5 s after tf;
#   the raw e carries the sway until then); with (12) and no filter: 0.10-0.11 m.
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.1 IBVS eye-in-hand + TBG (tf = 39 s) from start B'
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
  scene:                     # run configuration recorded on /experiment/config (figures, metrics)
    scene: poster
    start_pose: [0.0, 0.3, -0.17]
    goal_pose: [1.0, 0.0, 0.0]
    obstacles: []
    depth_hfov: 1.0123       # depth camera horizontal FOV (58 deg) for the figures' cones [rad]
nodes:
  sim_bridge:
    params:
      scene: poster
      start_pose: [0.0, 0.3, -0.17]      # [m, m, rad]
      goal_pose: [1.0, 0.0, 0.0]         # [m, m, rad]
      target_view: head                  # reference image: head camera with the robot at the goal
      camera_rate: 12.0                  # the paper's frame rate [Hz]
      depth_rate: 2.0                   # depth camera rate [Hz]
  walking_generator:
    params:
      scene: poster
      start_pose: [0.0, 0.3, -0.17]      # must equal the bridge's
  tracker:
    params:
      configuration: eye_in_hand
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: ibvs
      ibvs_interaction: at_goal          # exact L at H = I (eq. (12) = identity: slow mode, see above)
      d_target: 1.512                    # camera-poster distance at the goal [m] (scene geometry: test_configs_consistency)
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
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/wpg.yaml: removes the sway [s]
      upstream: [servo_controller]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
