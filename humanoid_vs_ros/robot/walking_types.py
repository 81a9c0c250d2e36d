"""
Data exchanged between the walking pattern generator and the whole-body execution (sim/IK).

Frames and conventions are those of :mod:`humanoid_vs_ros.robot.nao` (world z up; foot poses are
sole frames). This module only defines containers; it has no behaviour.
"""

from dataclasses import dataclass
from enum import Enum

import numpy as np


class Support(str, Enum):
    """Contact phase of the gait."""

    DOUBLE = 'double'
    LEFT = 'left'    # left foot on the ground, right foot swinging
    RIGHT = 'right'  # right foot on the ground, left foot swinging


@dataclass(frozen=True)
class Footstep:
    """
    A planned or committed footstep (sole frame on the ground, world frame).

    ``x, y`` in m, ``yaw`` in rad, ``t_land`` the planned landing time in s, ``side``
    'left'/'right'.
    """

    side: str
    x: float
    y: float
    yaw: float
    t_land: float


@dataclass(frozen=True)
class WalkingSample:
    """
    The walking generator's reference at one control instant (>= 100 Hz).

    Fields (world frame, SI units):
        t: time (s).
        com_pos, com_vel, com_acc: CoM position / velocity / acceleration, shape (3,)
            (z is the constant LIPM height, its derivatives zero).
        zmp: planned ZMP on the ground, shape (2,).
        left_foot, right_foot: sole-frame poses ``[x, y, z, yaw]``, shape (4,); z > 0 while
        swinging.
        trunk_yaw: trunk (base) yaw (rad).
        support: current contact phase.
        footsteps: the next planned footsteps (previewed, not yet landed), in landing order.
    """

    t: float
    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    trunk_yaw: float
    support: Support
    footsteps: tuple = ()
