"""Arbiter node with task_filter_window: the law sees the moving average of e (real rclpy)."""

import math

from humanoid_vs_ros.ros import conversions as msgs
import numpy as np
import pytest
from test_ros_arbiter import Rig

PERIOD = 0.01
W = 0.2          # filter window = sway period [s]
LAM = 0.5        # exponential gain (7) [1/s]
E0 = np.array([0.2, -0.1, 0.3, 0.0, 0.05, 0.0])
SWAY = np.array([0.06, 0.0, 0.0, 0.0, 0.04, 0.0])


def _run(domain, window):  # noqa: F811
    def script(rig, t):
        e = E0 + SWAY * math.sin(2 * math.pi * t / W)
        rig.pub_task.publish(msgs.task_to_msg(e, np.eye(6), np.eye(6)))

    rig = Rig(domain, ['law:=exponential', f'lambda_exponential:={LAM}', 'obstacle_mode:=none',
                       'max_linear:=1.0', 'max_angular:=5.0', 'stale_timeout:=0.5',
                       'walking_limits:=isotropic', f'task_filter_window:={window}'], script,
              t_end=0.5)
    try:
        rig.run()
        return {t: nu for t, nu in rig.cam.items() if t >= 2 * W and not np.all(nu == 0)}
    finally:
        rig.close()


@pytest.mark.parametrize('window', [0.0, W])
def test_gait_sway_reaches_the_law_only_without_the_filter(domain, window):  # noqa: F811
    """Eq. (7) on e = e0 + sway: nu = -lam e; the one-period boxcar leaves -lam e0."""
    cam = _run(domain, window)
    assert len(cam) >= 5
    dev = np.array([np.linalg.norm(nu + LAM * E0) for nu in cam.values()])
    amp = LAM * np.linalg.norm(SWAY)
    if window == 0.0:
        assert dev.max() > 0.8 * amp        # the sway goes straight to the command
    else:
        assert dev.max() < 0.2 * amp        # removed, up to the arrival-time jitter
