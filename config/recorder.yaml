# humanoid_vs_ros.nodes.recorder: Recorder node (``hvs-recorder``): the run's topics into a crash-safe rosbag2 (MCAP or sqlite3).
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
recorder:
  ros__parameters:
    use_sim_time: true  # follow /clock [-]
    # topics to record, each "/name:package/msg/Type" [-]
    topics:
      - /clock:rosgraph_msgs/msg/Clock
      - /camera/front/image_raw:sensor_msgs/msg/Image
      - /camera/front/camera_info:sensor_msgs/msg/CameraInfo
      - /camera/depth/image_raw:sensor_msgs/msg/Image
      - /fixed_camera/image_raw:sensor_msgs/msg/Image
      - /fixed_camera/camera_info:sensor_msgs/msg/CameraInfo
      - /vs/homography:std_msgs/msg/Float64MultiArray
      - /vs/task_error:std_msgs/msg/Float64MultiArray
      - /vs/interaction_matrix:std_msgs/msg/Float64MultiArray
      - /vs/twist_transform:std_msgs/msg/Float64MultiArray
      - /vs/camera_twist:geometry_msgs/msg/TwistStamped
      - /vs/status:diagnostic_msgs/msg/DiagnosticStatus
      - /vs/task:std_msgs/msg/Float64MultiArray
      - /vs/arbiter_status:diagnostic_msgs/msg/DiagnosticStatus
      - /vs/tbg:std_msgs/msg/Float64MultiArray
      - /arbiter/twist_in:geometry_msgs/msg/TwistStamped
      - /cmd_vel:geometry_msgs/msg/Twist
      - /obstacle:geometry_msgs/msg/PointStamped
      - /wpg/com:geometry_msgs/msg/PointStamped
      - /wpg/zmp:geometry_msgs/msg/PointStamped
      - /wpg/footsteps:nav_msgs/msg/Path
      - /cop:geometry_msgs/msg/PointStamped
      - /ground_truth/odom:nav_msgs/msg/Odometry
      - /ground_truth/target:geometry_msgs/msg/PoseStamped
      - /lockstep/ack:std_msgs/msg/Header
      - /experiment/config:std_msgs/msg/String
      - /wpg/support_foot:geometry_msgs/msg/PointStamped
      - /ground_truth/obstacles:geometry_msgs/msg/PoseArray
      - /lockstep/events:diagnostic_msgs/msg/DiagnosticStatus
      - /vs/scene:visualization_msgs/msg/MarkerArray
      - /vs/overlay:sensor_msgs/msg/Image
      - /cop/batch:nav_msgs/msg/Path
      - /ground_truth/odom/batch:trajectory_msgs/msg/MultiDOFJointTrajectory
      - /wpg/com/batch:nav_msgs/msg/Path
      - /wpg/zmp/batch:nav_msgs/msg/Path
      - /wpg/support_foot/batch:nav_msgs/msg/Path
    out: ''             # bag directory to create (must not exist; empty: ./bag_<time>) [path]
    storage: mcap       # rosbag2 storage: mcap (Jazzy's default, opened by Foxglove) | sqlite3 [-], one of ['mcap', 'sqlite3']
    compression: zstd   # MCAP chunk compression (zstd: level 1) [-], one of ['zstd', 'lz4', 'none']
    flush_period: 0.5   # wall-clock period of commits to disk [s], [0.01, 60]
    status_period: 1.0  # wall-clock period of /recorder/status (received, flushed) [s], [0.01, 60]
