"""
MuJoCo simulation of a NAO-dimensioned humanoid (ROS-free).

Modules: :mod:`.scene` (YAML scenes and the MJCF they build around the robot model of
:mod:`humanoid_vs_ros.robot.model`), :mod:`.sensors` (cameras, depth, CoP/FSR, ground truth),
:mod:`.simulator` (the :class:`RobotSim` facade, with the whole-body IK of
:mod:`humanoid_vs_ros.robot.ik`), :mod:`.executor` (WalkingSample -> joint targets, dynamic or
kinematic), :mod:`.standing` (the standing robot at a pose), :mod:`.target_view` (camera images
and the reference view), :mod:`.texture` (procedural poster and dot pattern) and :mod:`.render`
(offscreen rendering, headless by default).
"""
