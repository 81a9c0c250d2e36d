"""
MuJoCo simulation of a NAO-dimensioned humanoid (ROS-free).

Modules: :mod:`.model` (MJCF from primitive shapes), :mod:`.scene` (YAML scenes), :mod:`.sensors`
(cameras, depth, CoP/FSR, ground truth), :mod:`.simulator` (the :class:`NaoSim` facade),
:mod:`.ik` (analytic leg IK + CoM correction), :mod:`.executor` (WalkingSample -> joint targets,
dynamic or kinematic) and :mod:`.scripted_walk` (a small ZMP-preview reference for tests).
"""

import os

# Headless rendering through EGL (Mesa llvmpipe on a CPU-only machine). One llvmpipe thread: on
# the shared 2-core machine it renders 640 x 480 in ~8 ms against ~12 ms with two contending
# threads (hvs-bench sim). Both must be set before mujoco / Mesa are loaded; callers may override.
os.environ.setdefault('MUJOCO_GL', 'egl')
os.environ.setdefault('LP_NUM_THREADS', '1')
