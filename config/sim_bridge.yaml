# MuJoCo NAO sim bridge (humanoid_vs_ros.nodes.sim_bridge, hvs-sim-bridge): the clock master of
# the closed loop. In: /joint_targets (sensor_msgs/JointState, actuator names, rad). Out: /clock,
# /camera/front/{image_raw,camera_info}, /camera/depth/{image_raw (32FC1 m),camera_info},
# /fixed_camera/{image_raw,camera_info} (eye-to-hand scenes), /joint_states, /cop (world),
# /fsr (8 readings, N), /ground_truth/{odom,target,obstacles}, /vs/target_image (once,
# transient_local). The clock parameters are those of config/clock.yaml (hvs-experiment fills
# participants, wait_for, lockstep_mode, tick_period, ack_timeout and t_end).
sim_bridge:
  ros__parameters:
    use_sim_time: false          # the clock master keeps wall time itself [-]
    lockstep_mode: lockstep      # lockstep (wait for every participant's ack) | realtime (wall-paced) [-]
    tick_period: 0.01            # simulation time between ticks = control period [s], (0, 1]
    participants: []             # node names whose ack is awaited each tick (set by hvs-experiment) [-]
    wait_for: []                 # extra nodes that must subscribe to /clock before the first tick [-]
    ack_timeout: 1.0             # wall time after which a missing ack is logged and skipped [s], (0, 60]
    start_timeout: 60.0          # longest wall wait for the participants before starting anyway [s], (0, 600]
    t_end: 0.0                   # last tick time; 0 = run until stopped [s], [0, 1e6]
    scene: eye_in_hand           # scene name in config/scenes (or a YAML path) [-]
    start_pose: []               # initial base pose [x, y, yaw] in the world; empty = the scene's robot pose [m, m, rad]
    goal_pose: [1.0, 0.0, 0.0]   # desired base pose [x, y, yaw] in the world (ground truth, reference view) [m, m, rad]
    target_view: head            # reference image on /vs/target_image: head (eye-in-hand) | fixed (eye-to-hand) | none [-]
    camera_rate: 12.0            # head camera frame rate, the paper's 12 Hz; 0 = off [Hz], [0, 100]
    depth_rate: 12.0             # depth camera frame rate; 0 = off [Hz], [0, 100]
    fixed_camera_rate: 12.0      # fixed top camera frame rate (scenes with the dot pattern); 0 = off [Hz], [0, 100]
    fixed_camera_always: false   # publish the fixed camera also in scenes without the dot pattern [-]
    image_encoding: rgb8         # head / fixed camera image encoding: rgb8 | mono8 [-]
    ground_truth_period: 0.1     # period of /ground_truth/target and /ground_truth/obstacles (odom: every tick) [s], (0, 10]
    await_joint_targets: true    # lockstep: the next tick also waits for /joint_targets stamped with this tick [-]
    joint_targets_topic: /joint_targets  # joint target input topic [-]
    settle_time: 2.0             # wall time from all participants on /clock to the first tick: lets the recorder match every publisher (0.5 s missed the servo's under load) [s], [0, 60]
    head_pitch: 0.0              # head pitch target held by the servo, positive looking down [rad], [-0.6, 0.5]
