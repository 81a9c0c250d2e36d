# humanoid_vs_ros.nodes.fault_injector: Fault injector node (hvs-fault-injector): corrupts the sim bridge's sensor streams.
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
fault_injector:
  ros__parameters:
    use_sim_time: true                        # follow /clock [-]
    faults: '[]'                              # fault schedule: YAML list of {type: ..., start: s, duration: s, ...} (humanoid_vs_ros.faults) [-]
    seed: 0                                   # seed of the random faults (noise, drops, holes, jitter) [-], [0, 2.14748e+09]
    image_in: /camera/front/image_raw_clean   # clean head-camera image from the bridge [-]
    image_out: /camera/front/image_raw        # faulty head-camera image for perception [-]
    info_in: /camera/front/camera_info_clean  # clean head-camera CameraInfo [-]
    info_out: /camera/front/camera_info       # CameraInfo with the intrinsics faults [-]
    depth_in: /camera/depth/image_raw_clean   # clean depth image (32FC1, m) [-]
    depth_out: /camera/depth/image_raw        # depth image with holes and NaNs [-]
