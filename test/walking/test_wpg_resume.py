"""
A reference that hovers at a dead band (toggling between zero and a few mm/s) must not topple.

The closed-loop failure this guards against: a stop step lands beside the stance foot, the CoM
is still above the old stance foot, the reference comes back during that final double support
and the gait went straight into single support on the *landed* foot: the ZMP had to jump
0.08 m away from the CoM in one sampling period, the CoM diverged (LIPM unstable mode) and
ProxSuite failed. The check is independent of the generator's geometry: the CoM ground point
must stay inside the convex hull of the two foot outlines (NAO table, scipy hull) and the
solver must never fail.
"""

from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGStatus
import numpy as np
import pytest
import wpg_checks as chk


def _toggling(on: float, off: float, v):
    """Return a schedule: 1 s at rest, then ``v`` for ``on`` s and zero for ``off`` s, repeated."""
    def schedule(t):
        if t < 1.0:
            return (0.0, 0.0, 0.0)
        return v if (t - 1.0) % (on + off) < on else (0.0, 0.0, 0.0)
    return schedule


@pytest.mark.parametrize('on, off, v', [
    (0.5, 0.4, (0.0002, 0.002, -0.0002)),
    (0.3, 0.6, (0.0002, 0.002, -0.0002)),
    (0.6, 0.5, (0.0, -0.002, 0.0)),
    (0.8, 0.3, (0.002, 0.0, 0.0)),
])
def test_toggling_reference_keeps_com_over_the_feet(on, off, v):
    """12 s of a reference switching walk/stop at gait-like periods: no solver failure, no fall."""
    gen = WalkingPatternGenerator()
    schedule = _toggling(on, off, v)
    dt = gen.params.control_period
    for k in range(int(round(12.0 / dt))):
        s = gen.step(schedule(k * dt))
        assert gen.status != WPGStatus.SOLVER_FAILED_STOPPING, f'solver failed at t={s.t:.2f} s'
        depth = chk.depth_in_polygon(s.com_pos[:2], np.vstack([
            chk.corners(s.left_foot, 'left'), chk.corners(s.right_foot, 'right')]))
        assert depth > 0.0, f'CoM left the hull of the feet by {-depth:.3f} m at t={s.t:.2f} s'
    assert len(gen.landed_footsteps) >= 4   # it did step (the reference was above threshold)
