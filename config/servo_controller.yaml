# Homography-servo controller (humanoid_vs_ros.nodes.servo_controller, hvs-servo-controller).
# In:  /vs/homography (std_msgs/Float64MultiArray, 3x3 pixel homography G, target -> current,
#      layout label G_cur_from_ref_px; empty data = target lost), camera_info_topic (K).
# Out: /vs/task_error (6-vector e), /vs/interaction_matrix (L_hat 6x6), /vs/task (13x6: e; L_hat;
#      M with J_v = L_hat M), /vs/status (diagnostic_msgs/DiagnosticStatus).
servo_controller:
  ros__parameters:
    use_sim_time: true                # follow /clock [-]
    configuration: eye_in_hand        # eye_in_hand | eye_to_hand (Fig. 1) [-]
    scheme: pbvs                      # pbvs (8)/(16) | ibvs (11)/(20) [-]
    homography_topic: /vs/homography  # input homography topic [-]
    camera_info_topic: /camera/front/camera_info  # intrinsics of the camera that sees the target [-]
    d_target: 1.0                     # plane distance from the camera at the target view [m], (0, 100]
    normal_prior: [0.0, 0.0, 1.0]     # expected plane normal in the current view (decomposition rule) [-]
    target_normal: [0.0, 0.0, 1.0]    # plane normal in the target view (IBVS at_goal L_hat) [-]
    m_star: [0.0, 0.0]                # normalized target-image point (x, y) of eq. (11) [-], [-5, 5]
    ibvs_interaction: identity        # IBVS L_hat: identity (eq. (12)) | at_goal (exact at H = I) [-]
    walking_projection: false         # law gets e projected on the walking twist (v_x, v_y, w_z) of (4), weighted LS; false = the paper's e [-]
    walking_projection_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # row weights of e = (e_v, e_w) for walking_projection (>= 0, at least 3 > 0) [-]
    camera_position_base: [0.0587, 0.0, 0.502]  # head camera optical centre in the base frame, standing (MuJoCo NAO; test_configs_consistency) [m]
    camera_pitch: 0.0209              # head camera pitch, positive looking down [rad], [-1.6, 1.6]
    pattern_position_base: [0.0, 0.0, 0.55]   # eye-to-hand pattern origin in the base frame [m]
    pattern_rpy_base: [0.0, 0.0, 0.0]         # eye-to-hand pattern orientation in base, roll-pitch-yaw [rad]
    desired_pattern_position_camera: [0.0, 0.0, 2.0]  # t*: desired pattern origin in the fixed camera [m]
    desired_pattern_rpy_camera: [3.14159265, 0.0, 0.0]  # R*: desired pattern orientation in the fixed camera, rpy [rad]
    tick_source: clock                # clock (sim, /clock ticks) | timer (wall clock, real robot) [-]
    control_period: 0.0               # minimum time between two task computations; 0 = every tick [s], [0, 1]
    upstream: []                      # nodes whose lockstep ack for the same tick is awaited first, e.g. [tracker] [-]
    ready_timeout: 0.5                # longest wait for upstream acks per tick (wall) [s], (0, 10]
