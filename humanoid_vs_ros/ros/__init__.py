"""
ROS 2 infrastructure (the only package besides ``nodes`` that imports rclpy).

``params`` (YAML + declared parameters), ``conversions`` (numpy <-> messages), ``lockstep``
(simulation-time barrier), ``runner`` (process entry points), ``graph_env`` (domain isolation).
"""
