"""
The walking pattern generator driving the dynamic simulation.

Skipped while ``humanoid_vs_ros.walking.WalkingPatternGenerator`` is not available or not
default-constructible; then it checks that the generator's own samples, executed under MuJoCo
physics, keep the robot up and move it roughly as commanded.
"""

import math

from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.simulator import RobotSim
import numpy as np
import pytest


def _generator():
    """Return a default WalkingPatternGenerator or skip."""
    walking = pytest.importorskip('humanoid_vs_ros.walking')
    cls = getattr(walking, 'WalkingPatternGenerator', None)
    if cls is None:
        pytest.skip('humanoid_vs_ros.walking has no WalkingPatternGenerator yet')
    try:
        return cls()
    except TypeError as exc:
        pytest.skip(f'WalkingPatternGenerator() needs arguments: {exc}')


def test_generator_samples_walk_the_dynamic_robot():
    """Stand 1 s, 8 s forward at 0.1 m/s, 2 s stop: no fall, forward progress 0.6-1.0 m."""
    wpg = _generator()
    first = wpg.step(np.zeros(3))
    sim = RobotSim('empty')
    sim.reset(first)
    ex = WalkingExecutor(sim)
    x0 = sim.base_pose2d()[0]
    n_rej = 0
    for k in range(1100):
        v = np.array([0.1, 0.0, 0.0]) if 100 <= k < 900 else np.zeros(3)
        st = ex.step(first if k == 0 else wpg.step(v))
        n_rej += st.rejected
        assert sim.torso_pose()[2, 3] > 0.25 and sim.torso_tilt() < 0.3, f'fell at k={k}'
    assert n_rej == 0
    dx = sim.base_pose2d()[0] - x0
    assert 0.6 <= dx <= 1.0, dx
    assert abs(math.remainder(sim.base_pose2d()[2], 2 * math.pi)) < 0.2
