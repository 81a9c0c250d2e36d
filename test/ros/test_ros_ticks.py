"""The sensor schedule on the tick grid and the /cmd_vel codec of eq. (4)."""

import math

from geometry_msgs.msg import Twist
from humanoid_vs_ros.lockstep.schedule import RateSchedule as _Rate
from humanoid_vs_ros.ros.conversions import walking_reference as twist_reference
import numpy as np


def test_sensor_schedule_averages_the_rate_on_the_tick_grid():
    """12 Hz on 10 ms ticks: frame n at the first tick >= n / 12 s, i.e. tick ceil(100 n / 12)."""
    rate = _Rate(12.0)
    ticks = [k for k in range(301) if rate.due(k * 10_000_000)]
    assert ticks == [math.ceil(100 * n / 12 - 1e-9) for n in range(37)]
    assert set(np.diff(ticks)) <= {8, 9}
    assert not any(_Rate(0.0).due(k * 10_000_000) for k in range(50))


def test_twist_reference_is_eq4_and_rejects_non_finite():
    """(v_x, v_y, w_z) = (linear.x, linear.y, angular.z); any NaN -> None with a reason."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z = 0.05, -0.02, 9.0, 0.3
    v, why = twist_reference(msg)
    assert v.tolist() == [0.05, -0.02, 0.3] and why == ''
    msg.angular.z = float('inf')
    assert twist_reference(msg)[0] is None
