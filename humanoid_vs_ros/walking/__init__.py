"""
Walking pattern generator: Herdt-style linear MPC with automatic footsteps (paper §2.1).

ROS-free. The public entry point is :class:`WalkingPatternGenerator` (``generator``), configured by
:class:`WPGParams` (``params``, loadable from ``config/wpg.yaml``).
"""

from humanoid_vs_ros.walking.generator import WalkingPatternGenerator, WalkingPlan, WPGStatus
from humanoid_vs_ros.walking.params import load_wpg_params, WPGParams

__all__ = ['WalkingPatternGenerator', 'WalkingPlan', 'WPGStatus', 'WPGParams', 'load_wpg_params']
