"""
rclpy nodes of the closed loop (Fig. 2).

Thin wrappers that declare parameters, wire topics, convert messages and call the ROS-free core.
Each module exposes ``main(argv=None) -> int`` (its console script) and a Node class ``NODE``
built as ``NODE(context=..., name=..., cli_args=...)``.
"""
