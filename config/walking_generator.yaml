# humanoid_vs_ros.nodes.walking_generator: Walking generator node: ``/cmd_vel`` in; WPG + whole-body IK -> joint targets.
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
walking_generator:
  ros__parameters:
    use_sim_time: true                         # follow /clock [-]
    scene: eye_in_hand                         # scene whose robot pose is the start pose (config/scenes or a YAML path) [-]
    start_pose: []                             # initial base pose x, y, yaw in the world (empty: the scene's robot pose) [m, m, rad], [-100, 100]
    robot: nao                                 # robot profile name (config/robots/<name>.yaml) [-], one of ['nao', 'op3']
    wpg_config: ''                             # walking generator parameter file (empty: config/wpg.yaml) [-]
    cmd_vel_topic: /cmd_vel                    # velocity reference input [-]
    joint_targets_topic: /joint_targets        # joint target output [-]
    joint_trajectory_topic: /joint_trajectory  # joint target chunk output [-]
    trajectory_chunk: true                     # lockstep: run at the re-plan instants and publish the targets up to the next re-plan as one JointTrajectory (false: every tick) [-]
    command_source: arbiter                    # lockstep: the node that publishes /cmd_vel, whose acks date its commands (empty: the latest /cmd_vel) [-]
    stale_timeout: 0.5                         # /cmd_vel older than this (sim time) means a zero reference [s], (0, 10]
    min_linear: 0.002                          # dead band: |(v_x, v_y)| below this and |w_z| below min_angular means stop [m/s], [0, 0.1]
    min_angular: 0.005                         # dead band on |w_z| (together with min_linear) [rad/s], [0, 0.5]
    tick_source: clock                         # what drives the node: clock (sim, /clock ticks) | timer (wall clock, real robot) [-], one of ['clock', 'timer']
    tick_on: [auto]                            # when the node runs in lockstep: auto (the node's choice) | * (every tick) | rate[@phase] (Hz[@s]) | camera:front|depth|fixed | node:<name> (with that node) [-]
    upstream: []                               # nodes whose lockstep ack of their latest instant at or before the tick is awaited first [-]
    ready_timeout: 0.05                        # lockstep: wall time between two log lines (at least 1 s) while a tick waits for its upstream acks and inputs; realtime: the longest wait [s], (0, 10]
