# ---------------------------------------------------------------------------------------------
# Experiment files for hvs-experiment (this one doubles as the README of the format).
#
#   hvs-experiment open_loop_walk [--out DIR] [--in-process]     # run it
#   hvs-experiment NAME --set KEY=VALUE [KEY=VALUE ...]          # run it with overrides
#   hvs-experiment --list                                        # list config/experiments/*.yaml
#
# --set overrides (VALUE is YAML; 1e-3 is a number), validated exactly like the same value in
# this file (the same error naming key and range); KEY is, in this order of precedence:
#   experiment.<setting>          a run setting, e.g. experiment.duration=10
#   geometry.<key> or <key>       robot, scene, start_pose, goal_pose, depth_hfov, obstacles,
#                                 e.g. start_pose=[0.1,-0.2,0.1]
#   <node>.<param>                a parameter of a node of this file, e.g. arbiter.tbg_duration=30
#   scene-file values             poster.<field> (x, y, z, yaw, width, height, seed, wall, image),
#                                 pattern.<field>, fixed_camera.<field>, obstacles.<name>.<field>
#                                 (shape, x, y, yaw, size), floor_texture; e.g. obstacles.tube.x=0.8,
#                                 poster.seed=11, poster.image=my_poster.jpg (PNG or JPEG, any size:
#                                 poster.width is its physical width, the height follows its aspect).
#                                 They apply to the geometry.scene file and go to DIR/scene.yaml,
#                                 which the nodes then load; obstacles.<name>.x/y/size also move the
#                                 geometry.obstacles footprint of that name.
# The effective configuration (with "overrides") is recorded on /experiment/config in the bag.
#
# "experiment": run settings (all optional, defaults shown in comments).
# "geometry" (optional): the robot, the scene and the poses, stated once; hvs-experiment gives
#   each to every node that takes it (sim_bridge: robot, scene, start_pose, goal_pose;
#   walking_generator: robot, scene, start_pose; arbiter: robot), and a node that states one
#   again is an error:
#     robot:      robot profile name in config/robots (default nao) [-]
#     scene:      scene name in config/scenes (or a YAML path) [-]
#     start_pose: [x, y, yaw] initial base pose in the world [m, m, rad]
#     goal_pose:  [x, y, yaw] desired base pose in the world (reference view, ground truth) [m, m, rad]
#     obstacles:  [{name, position: [x, y], radius}] ground-truth footprints for metrics/figures
#     depth_hfov: depth camera horizontal field of view for the figures [rad]
# "nodes": one entry per node; the key is the ROS node name (and the name in logs/params files).
#   entry:    name in humanoid_vs_ros.tools.experiment.spec.REGISTRY (default: the key). Known:
#             clock, sim_bridge, walking_generator, tracker, obstacle_detector, servo_controller,
#             arbiter, twist_source, fault_injector. Anything else: give "module:" (a Python
#             module with NODE, SPECS and main) and "role:" (clock_master | participant | passive).
#   params:   overrides of the node's defaults (config/<entry>.yaml; validated before anything
#             starts: an invalid value stops here naming the node, parameter and valid range).
#   required: if true (default) the run stops when this node dies; the robot is stopped anyway.
#   restart:  how many times hvs-experiment restarts the node if it dies (default 0).
#   restart_delay: wall time between the death and the restart [s] (default 0; like launch's
#             respawn_delay: the rest of the graph sees the node absent for at least this long).
#   remap:    topic remappings {from: to}, passed as --ros-args -r from:=to (e.g. the fault
#             injector between the bridge and perception, see hvs-faults).
# Exactly one clock master (clock or sim_bridge). hvs-experiment adds the recorder itself (its
# default topics + "record"), fills the clock master's "participants" with every participant
# node, and writes DIR/bag, DIR/metrics.json, DIR/params/<node>.yaml, DIR/logs/<node>.log and
# DIR/graph.json (domain id, pids).
# ---------------------------------------------------------------------------------------------
experiment:
  description: open-loop walk command through the arbiter (no simulator; graph smoke test)
  mode: lockstep            # lockstep | realtime [-]
  tick_period: 0.01         # simulation time per tick [s]
  duration: 3.0             # simulation-time limit [s]
  wall_timeout: 120.0       # wall-time limit [s]
  ack_timeout: 1.0          # lockstep: wall time between two log lines of a wait (never skipped) [s]
  stall_timeout: 300.0      # lockstep: no new tick for this long fails the run (stalled) [s]
  timing: multirate         # multirate (each node at its instants, chunks) | every_tick [-]
  perception_latency: 0     # camera frames from an image to the tick that uses its result [-]
  processes: per_node       # per_node | shared: the light nodes (servo, arbiter, walking generator, recorder, ...) in one process (hvs-sweep sets shared) [-]
  convergence_ratio: 0.02   # converged when ||e|| <= ratio * ||e(t0)|| [-]
  convergence_hold: 0.0     # ... for this long (sim time) stops the run early; 0 = never [s]
  record: []                # extra topics to record, "/name:package/msg/Type" [-]
  storage: mcap             # rosbag2 storage of DIR/bag: mcap (Foxglove opens it) | sqlite3 [-]
  record_images: true       # record the camera images (~95 % of a bag; hvs-sweep sets false) [-]
  record_scene: true        # record /vs/scene, the 3-D markers (drawn only while someone subscribes; hvs-sweep sets false) [-]
nodes:
  clock:
    entry: clock
  twist_source:
    params:
      twist: [0.05, 0.0, 0.0, 0.0, 0.0, 0.1]   # [m/s, rad/s]
  arbiter:
    params:
      law: external         # take the robot twist from /arbiter/twist_in
      stale_timeout: 0.05   # [s]
