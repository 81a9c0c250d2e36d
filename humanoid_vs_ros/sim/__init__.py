"""
MuJoCo simulation of a NAO-dimensioned humanoid (ROS-free).

Modules: :mod:`.model` (MJCF from primitive shapes), :mod:`.scene` (YAML scenes), :mod:`.sensors`
(cameras, depth, CoP/FSR, ground truth), :mod:`.simulator` (the :class:`NaoSim` facade),
:mod:`.ik` (analytic leg IK + CoM correction), :mod:`.executor` (WalkingSample -> joint targets,
dynamic or kinematic), :mod:`.standing` (the standing robot at a pose), :mod:`.target_view`
(camera images and the reference view), :mod:`.texture` (procedural poster and dot pattern) and
:mod:`.render` (offscreen rendering, headless by default).
"""
