# Scripted robot-twist source (humanoid_vs_ros.nodes.twist_source, hvs-twist-source): a stand-in for
# teleoperation feeding the arbiter's external input, and a fault injector (NaN twist, silence).
twist_source:
  ros__parameters:
    use_sim_time: true                   # follow /clock [-]
    topic: /arbiter/twist_in             # output topic (geometry_msgs/TwistStamped) [-]
    frame_id: base_link                  # frame of the twist [-]
    twist: [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]  # [v_x, v_y, v_z, w_x, w_y, w_z] in the base frame [m/s, rad/s], [-5, 5]
    nan_from: -1.0                       # from this sim time on publish NaN twists; < 0 = never [s], [-1, 1e6]
    silent_from: -1.0                    # from this sim time on publish nothing; < 0 = never [s], [-1, 1e6]
    period: 0.0                          # minimum time between messages; 0 = every tick [s], [0, 10]
