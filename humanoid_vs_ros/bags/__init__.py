"""
Bags (rosbag2, MCAP or sqlite3), ROS-free.

:mod:`.files` (metadata.yaml, the crash-safe MCAP file, recovery), :mod:`.reader` (the one bag
reader) and :mod:`.writer` (the crash-safe writer).
"""
