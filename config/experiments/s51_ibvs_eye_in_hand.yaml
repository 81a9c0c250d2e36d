# Paper §5.1: visual control with the TBG, eye-in-hand IBVS, no obstacle, from start A (the same
# start, laws and settings as s51_ibvs_eye_in_hand_start_a.yaml, whose header gives the
# decisions), with the walking generator waiting for the arbiter's command of the same tick
# (walking_generator upstream: [arbiter]). The head camera (12 Hz, 640 x 480) servoes on the
# poster; the reference image is its view with the robot standing at the goal (/vs/target_image).
# * /cmd_vel saturation: arbiter max_linear 0.1 m/s, max_angular 0.5 rad/s (NAO walking); the
#   WPG saturates again to its step limits (the robot profile's, capability_factor of config/wpg.yaml).
# See open_loop_walk.yaml for the format.
experiment:
  description: §5.1 IBVS eye-in-hand + TBG (t0 = 0, tf = 39 s, delta = 0.001) from pose A to the goal view
  mode: lockstep
  tick_period: 0.01          # = WPG control period [s]
  duration: 45.0             # tf + 6 s to show the robot staying at the goal [s]
  wall_timeout: 3600.0       # [s]
  ack_timeout: 5.0           # wall time between two log lines of a lockstep wait (waits never give up) [s]
  convergence_ratio: 0.02    # [-]
  convergence_hold: 0.0      # run to the end (the 2 % time is computed from the bag) [s]
  record:
    - /joint_states:sensor_msgs/msg/JointState
    - /fsr:std_msgs/msg/Float64MultiArray
    - /odom:nav_msgs/msg/Odometry
    - /wpg/status:diagnostic_msgs/msg/DiagnosticStatus
    - /vs/tracker_status:diagnostic_msgs/msg/DiagnosticStatus
    - /camera/depth/camera_info:sensor_msgs/msg/CameraInfo
geometry:                  # stated once; hvs-experiment gives each to the nodes that take it
  scene: poster
  start_pose: [0.0, -0.3, 0.17]          # x, y, yaw in the world [m, m, rad]
  goal_pose: [1.0, 0.0, 0.0]          # x, y, yaw in the world [m, m, rad]
  obstacles: []
  depth_hfov: 1.0123       # depth camera horizontal FOV (58 deg) for the figures' cones [rad]
nodes:
  sim_bridge:
    params:
      target_view: head
      camera_rate: 12.0                  # the paper's frame rate [Hz]
      depth_rate: 2.0                    # no obstacle here: depth only recorded, at 2 Hz to save ~9 ms renders [Hz]
  walking_generator:
    params:
      upstream: [arbiter]                # same-tick /cmd_vel (deterministic lockstep)
      ready_timeout: 5.0                 # the tracker's first frame (target set-up) can take > 1 s on a loaded machine [s]
  tracker:
    params:
      configuration: eye_in_hand
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: ibvs
      ibvs_interaction: at_goal          # exact L at H = I (eq. (12) = identity: slow mode)
      d_target: 1.512                    # camera-poster distance at the goal [m] (the scene at the goal: test/sim/test_configs_consistency.py)
      upstream: [tracker]                # same-tick pipeline: the homography of the image of t_k at t_k
      ready_timeout: 5.0                 # wait for the tracker's ack: determinism. The tracker's first frame (target
                                         # set-up + first match) takes 0.4 s on the idle machine but 1.5 s under heavy
                                         # load; a timeout would make two runs differ [s]
  arbiter:
    params:
      configuration: eye_in_hand
      law: tbg
      obstacle_mode: none
      tbg_duration: 39.0                 # tf - t0 [s]
      tbg_delta: 0.001
      stale_timeout: 0.25                # a task arrives with each image (every 83 ms at 12 Hz): 3 frames may be missed [s]
      max_linear: 0.1                    # NAO's forward walking capability (WPG: 0.08 m per 0.7 s step, x 0.9) [m/s]
      max_angular: 0.5                   # [rad/s]
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/robots/nao.yaml: removes the sway [s]
      upstream: [servo_controller]
      ready_timeout: 5.0                 # wait for the servo's ack (behind the tracker's first frame): determinism [s]
