"""
MuJoCo simulation of a NAO-dimensioned humanoid (ROS-free).

Modules: :mod:`.model` (MJCF from primitive shapes), :mod:`.scene` (YAML scenes), :mod:`.sensors`
(cameras, depth, CoP/FSR, ground truth), :mod:`.simulator` (the :class:`NaoSim` facade),
:mod:`.ik` (analytic leg IK + CoM correction), :mod:`.executor` (WalkingSample -> joint targets,
dynamic or kinematic) and :mod:`.scripted_walk` (a small ZMP-preview reference for tests).
"""

import os

os.environ.setdefault('MUJOCO_GL', 'egl')
