# TBG-hierarchy arbiter (humanoid_vs_ros.nodes.arbiter, hvs-arbiter).
# In:  /vs/task (std_msgs/Float64MultiArray 13x6 [e; L_hat; M], from the servo controller; empty =
#      no task), /obstacle (geometry_msgs/PointStamped, robot base frame, only while known),
#      external_twist_topic (geometry_msgs/TwistStamped robot twist, used when law = external).
# Out: /cmd_vel (geometry_msgs/Twist: linear.x = v_x, linear.y = v_y, angular.z = w_z, eq. (4)),
#      /vs/camera_twist (geometry_msgs/TwistStamped nu_c in the task frame), /vs/arbiter_status.
arbiter:
  ros__parameters:
    use_sim_time: true               # follow /clock [-]
    configuration: eye_in_hand       # eye_in_hand | eye_to_hand: sign of (24) [-]
    law: tbg                         # tbg (22)-(24) | exponential (7)/(14) | external (twist in) [-]
    obstacle_mode: smooth            # none | switching (24)<->(38) | smooth (39)-(40) [-]
    tbg_duration: 39.0               # t_f - t_0 of the TBG, t_0 = activation of the task [s], (0, 3600]
    tbg_delta: 0.001                 # delta of eq. (22) [-], (0, 0.1)
    tbg_lambda0: 0.01                # lambda_0 of eq. (22) [1/s], (0, 10]
    lambda_exponential: 0.15         # constant gain of the exponential law (7) [1/s], (0, 10]
    security_distance: 0.5           # d_s of eq. (32) [m], (0, 10]
    lambda_o: 0.7                    # obstacle-task gain of (38)-(40) [1/s], (0, 10]
    transition_duration: 9.0         # duration of the smooth transition h_t [s], (0, 600]
    task_filter_time_constant: 0.0   # tau of the first-order low-pass of the task error e fed to (24)/(38)/(39)-(40), 0 = off [s], [0, 60]
    obstacle_filter_time_constant: 0.0  # tau of the first-order low-pass of the obstacle position x_o of (33) in the robot frame, 0 = off [s], [0, 60]
    activation_margin: 0.0           # smooth law only: the h_t ramp of (39)-(40) starts at x_o <= d_s + margin; 0 = the paper (beyond the paper) [m], [0, 10]
    slide_gain: 0.0                  # > 0: two-row obstacle task, radial (32)-(36) + tangent of the circle at (visual tangential speed + slide_gain * visual approach speed), in place of (38)/(39); 0 = the paper (beyond the paper) [-], [0, 10]
    clearance_margin: 0.0            # the obstacle task (32) uses d_s + margin: absorbs the base's gait sway about its mean path; d_s stays the security distance runs are judged by; 0 = the paper (beyond the paper) [m], [0, 10]
    approach_limit: false            # smooth law: outside the circle the approach is limited to e_o_dot >= -lambda_o e_o (hierarchy.barrier_error) instead of the paper's min(e_o, 0) (beyond the paper) [-]
    control_period: 0.01             # control tick of the arbiter [s], (0, 1]
    stale_timeout: 0.1               # task older than this stops the robot [s], (0, 10]
    obstacle_timeout: 0.3            # obstacle older than this is forgotten [s], (0, 10]
    max_linear: 0.1                  # saturation of |(v_x, v_y)| (scales the whole twist) [m/s], (0, 1]
    max_angular: 0.5                 # saturation of |w_z| (scales the whole twist) [rad/s], (0, 5]
    task_filter_window: 0.0          # moving average of e before the law (gait sway), 0 = off [s], [0, 10]
    task_topic: /vs/task             # input task topic [-]
    obstacle_topic: /obstacle        # input obstacle topic [-]
    external_twist_topic: /arbiter/twist_in  # robot twist input for law = external [-]
    base_frame: base_link            # robot frame of /obstacle and of the external twist [-]
    task_frame: camera_optical       # frame_id of /vs/camera_twist [-]
    tick_source: clock               # clock (sim, /clock ticks) | timer (wall clock, real robot) [-]
    upstream: []                     # nodes whose lockstep ack for the same tick is awaited first [-]
    ready_timeout: 0.5               # longest wait for upstream acks per tick (wall) [s], (0, 10]
