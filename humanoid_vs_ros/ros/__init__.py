"""
ROS 2 infrastructure (the only package besides ``nodes`` that imports rclpy).

``params`` (YAML + declared parameters), ``conversions`` (numpy <-> messages), ``runner``
(process entry points), ``graph_env`` (domain isolation).
"""
