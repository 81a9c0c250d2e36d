"""
ROS 2 infrastructure (the only package besides ``nodes`` that imports rclpy).

``params`` (YAML + declared parameters), ``conversions`` (numpy <-> messages), ``lockstep``
(simulation-time barrier), ``bag`` (crash-safe rosbag2 recorder), ``runner`` (process entry
points), ``graph_env`` (domain isolation).
"""
