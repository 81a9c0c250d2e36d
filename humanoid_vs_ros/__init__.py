"""humanoid_vs_ros: visual servo control of a NAO humanoid (ROS-free core + thin rclpy nodes)."""

__version__ = '0.1.0'
