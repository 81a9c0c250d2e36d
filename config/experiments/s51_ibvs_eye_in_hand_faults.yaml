# Paper §5.1 start A (s51_ibvs_eye_in_hand_start_a.yaml: the same laws, settings and decisions)
# with the fault injector between the sim bridge and perception, as hvs-faults inserts it: the
# bridge publishes its head-camera image, CameraInfo and depth on *_clean, the injector applies
# its "faults" schedule (none here) and publishes them on the usual topics; the tracker waits
# for the injector's ack (same-tick image, deterministic). The base of config/sweeps/s51_faults.yaml
# (hvs-sweep s51_faults), which sets fault_injector.faults per run.
# See open_loop_walk.yaml for the format.
experiment:
  description: '§5.1 IBVS eye-in-hand + TBG (tf = 39 s) from start A through the fault injector'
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
      depth_rate: 2.0                    # depth camera rate [Hz]
    remap:                               # the injector reads the clean images (hvs-faults' BRIDGE_REMAP)
      /camera/front/image_raw: /camera/front/image_raw_clean
      /camera/front/camera_info: /camera/front/camera_info_clean
      /camera/depth/image_raw: /camera/depth/image_raw_clean
  fault_injector:
    params:
      faults: '[]'                       # fault schedule (humanoid_vs_ros.faults); set per run by the sweep
      seed: 0                            # seed of the random faults (noise, drops) [-]
  walking_generator:
  tracker:
    params:
      configuration: eye_in_hand
      upstream: [fault_injector]         # same-tick image through the injector
      ready_timeout: 1.0                 # [s]
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: ibvs
      ibvs_interaction: at_goal          # exact L at H = I (eq. (12) = identity: slow mode)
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
      stale_timeout: 0.25                # a task arrives with each image (every 83 ms at 12 Hz) [s]
      max_linear: 0.1                    # NAO's forward walking capability [m/s]
      max_angular: 0.5                   # [rad/s]
      task_filter_window: 1.4            # gait cycle 2 x (0.5 + 0.2) s of config/robots/nao.yaml: removes the sway [s]
      upstream: [servo_controller]
      ready_timeout: 1.0                 # wait for the upstream acks (determinism) [s]
