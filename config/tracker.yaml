# humanoid_vs_ros.nodes.tracker: Camera / feature tracker node: image + CameraInfo in; homography, correspondences, status out.
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
tracker:
  ros__parameters:
    use_sim_time: true                    # follow /clock [-]
    configuration: eye_in_hand            # eye_in_hand (head camera, poster) | eye_to_hand (fixed camera, dots) (Fig. 1) [-], one of ['eye_in_hand', 'eye_to_hand']
    image_topic: ''                       # camera image topic (empty: the configuration's) [-]
    camera_info_topic: ''                 # CameraInfo topic (empty: the configuration's) [-]
    target_image_topic: /vs/target_image  # target (reference) image topic, transient_local [-]
    target_image_file: ''                 # target image file (png, jpg) used instead of the topic (empty: the topic) [-]
    desired_dots_px: []                   # eye-to-hand desired dot centres u0, v0, u1, ... row-major (empty: detected in the target image) [px], [-100000, 100000]
    vision_config: ''                     # vision parameter file (empty: config/vision.yaml) [-]
    overlay: true                         # publish /vs/overlay (the image with the points and status) [-]
    tick_source: clock                    # what drives the node: clock (sim, /clock ticks) | timer (wall clock, real robot) [-], one of ['clock', 'timer']
    control_period: 0.0                   # minimum time between two runs of the node (0: every tick; timer mode needs > 0) [s], [0, 1]
    image_period: 0.0                     # camera period: > 0 makes each lockstep tick wait for its image (stamped in sim time) [s], [0, 10]
    latency_frames: 0                     # lockstep: the result of a frame is published at the node's k-th next tick (0: in the same tick); the node computes it while the simulation goes on [-], [0, 10]
    tick_on: [auto]                       # when the node runs in lockstep: auto (the node's choice) | * (every tick) | rate[@phase] (Hz[@s]) | camera:front|depth|fixed | node:<name> (with that node) [-]
    upstream: []                          # nodes whose lockstep ack of their latest instant at or before the tick is awaited first [-]
    ready_timeout: 0.05                   # lockstep: wall time between two log lines (at least 1 s) while a tick waits for its upstream acks and inputs; realtime: the longest wait [s], (0, 10]
