# Walking generator node (humanoid_vs_ros.nodes.walking_generator, hvs-walking-generator).
# In:  /cmd_vel (geometry_msgs/Twist: linear.x = v_x, linear.y = v_y, angular.z = w_z, eq. (4)).
# Out: /joint_targets (sensor_msgs/JointState, leg joints, rad) every tick; /wpg/com, /wpg/zmp,
#      /wpg/support_foot (geometry_msgs/PointStamped, world); /wpg/footsteps (nav_msgs/Path);
#      /odom (nav_msgs/Odometry of the plan); /wpg/status (diagnostic_msgs/DiagnosticStatus).
# The WPG's own numbers (MPC, gait, step limits) stay in config/wpg.yaml (wpg_config).
walking_generator:
  ros__parameters:
    use_sim_time: true                # follow /clock [-]
    scene: eye_in_hand                # scene whose robot model the whole-body IK uses [-]
    start_pose: []                    # initial base pose [x, y, yaw]; empty = the scene's robot pose (same as the bridge!) [m, m, rad]
    wpg_config: ''                    # WPG parameter file; empty = config/wpg.yaml of the package [-]
    cmd_vel_topic: /cmd_vel           # velocity reference input [-]
    joint_targets_topic: /joint_targets  # joint target output [-]
    stale_timeout: 0.5                # /cmd_vel older than this (sim time) means a zero reference [s], (0, 10]
    min_linear: 0.002                 # dead band: |(v_x, v_y)| below this and |w_z| below min_angular = stop (NAO walks no slower) [m/s], [0, 0.1]
    min_angular: 0.005                # dead band on |w_z| (together with min_linear) [rad/s], [0, 0.5]
    tick_source: clock                # clock (sim, /clock ticks) | timer (wall clock) [-]
    upstream: []                      # nodes whose lockstep ack for the same tick is awaited first [-]
    ready_timeout: 0.05               # longest wait for upstream acks per tick (wall) [s], (0, 10]
