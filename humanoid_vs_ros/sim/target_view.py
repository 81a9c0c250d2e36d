"""
Camera images of the simulation, and the reference view: the camera image at the goal.

The reference image of a run (``/vs/target_image``) is the head camera's view with the robot
standing at ``goal_pose`` (eye-in-hand, ``view: head``) or the fixed camera's (eye-to-hand,
``view: fixed``). The sim bridge publishes it and the replay renders it again with the same
function, so both give the same pixels.
"""

import cv2
from humanoid_vs_ros.sim.scene import FIXED_CAMERA
from humanoid_vs_ros.sim.standing import stand_sample
import numpy as np

ENCODINGS = ('rgb8', 'mono8')


def camera_image(sim, camera: str, encoding: str = 'rgb8') -> np.ndarray:
    """Return the current image of ``camera``: (h, w, 3) RGB for rgb8, (h, w) for mono8, uint8."""
    rgb = sim.render_rgb(camera)
    if encoding == 'mono8':
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    return rgb


def render_target_view(sim, goal, view: str, encoding: str = 'rgb8') -> np.ndarray:
    """
    Return the reference image of ``view`` (head or fixed) with the robot standing at ``goal``.

    ``goal`` = (x, y, yaw) in the world. Leaves ``sim`` in the goal posture with its servos
    holding it.
    """
    sim.reset(stand_sample(*goal, sim.profile))
    sim.set_joint_targets(sim.joint_positions())
    camera = {'head': sim.profile.camera('head').name, 'fixed': FIXED_CAMERA}[view]
    return camera_image(sim, camera, encoding)
