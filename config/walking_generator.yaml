# humanoid_vs_ros.nodes.walking_generator: Walking generator node: ``/cmd_vel`` in; WPG + whole-body IK -> ``/joint_targets`` every tick.
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
walking_generator:
  ros__parameters:
    use_sim_time: true                   # follow /clock [-]
    scene: eye_in_hand                   # scene whose robot model the whole-body IK uses (config/scenes or a YAML path) [-]
    start_pose: []                       # initial base pose x, y, yaw in the world (empty: the scene's robot pose) [m, m, rad], [-100, 100]
    wpg_config: ''                       # walking generator parameter file (empty: config/wpg.yaml) [-]
    cmd_vel_topic: /cmd_vel              # velocity reference input [-]
    joint_targets_topic: /joint_targets  # joint target output [-]
    command_source: arbiter              # lockstep: the node that publishes /cmd_vel, whose acks date its commands (empty: the latest /cmd_vel) [-]
    stale_timeout: 0.5                   # /cmd_vel older than this (sim time) means a zero reference [s], (0, 10]
    min_linear: 0.002                    # dead band: |(v_x, v_y)| below this and |w_z| below min_angular means stop [m/s], [0, 0.1]
    min_angular: 0.005                   # dead band on |w_z| (together with min_linear) [rad/s], [0, 0.5]
    tick_source: clock                   # what drives the node: clock (sim, /clock ticks) | timer (wall clock, real robot) [-], one of ['clock', 'timer']
    upstream: []                         # nodes whose lockstep ack for the same tick is awaited first [-]
    ready_timeout: 0.05                  # longest wall wait per tick for the upstream acks and inputs [s], (0, 10]
