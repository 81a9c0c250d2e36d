"""
The multi-rate lockstep of simulation time: barrier, schedules, ticks and the clock master.

:mod:`.schedule` (when each participant is due, and the experiment's schedule; no ROS import),
:mod:`.barrier` (the rclpy barrier and the real-time pacer), :mod:`.ticker` (the one tick builder
of the nodes) and :mod:`.clock_master` (the clock master's parameters and start-up).
"""
