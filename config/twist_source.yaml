# humanoid_vs_ros.nodes.twist_source: Scripted twist source (hvs-twist-source): open-loop commands and fault injection.
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
twist_source:
  ros__parameters:
    use_sim_time: true                      # follow /clock [-]
    topic: /arbiter/twist_in                # output topic (geometry_msgs/TwistStamped) [-]
    frame_id: base_link                     # frame of the twist [-]
    twist: [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]  # [v_x, v_y, v_z, w_x, w_y, w_z] in the base frame [m/s, rad/s], 6 values each in [-5, 5]
    nan_from: -1.0                          # publish NaN twists from this sim time on, < 0 never [s], [-1, 1e+06]
    silent_from: -1.0                       # publish nothing from this sim time on, < 0 never [s], [-1, 1e+06]
    period: 0.0                             # minimum time between messages, 0 = every tick [s], [0, 10]
