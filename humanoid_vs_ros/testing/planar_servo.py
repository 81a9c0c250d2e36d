"""
A kinematic walking robot servoing on a wall poster: closed loops of the control core, no ROS.

The robot's planar pose q = (x, y, yaw) (world frame, m, rad) moves under the walking twist
(v_x, v_y, w_z) of eq. (4), given in its base frame and realised at once (no walking dynamics:
the model the arbiter's prediction assumes). Its head camera (``T_base_camera``) sees a poster on
the wall x = ``d_goal`` + the camera's x at the goal, the goal being the base at the origin with
yaw 0. The IBVS error (11) comes from the homography (10) of the current camera pose in the goal
camera frame F* (poses, no interaction-matrix formula), so a loop on it checks the laws against
the real, non-linear task. The PBVS task (8) of the same pose, with its exact interaction matrix,
makes the walking loop of (24) exactly e_dot = -lambda(t) e (25): the camera's motion is planar,
so the twist of (24) is a walking twist of (4) and the closed form (31) holds.
"""

from dataclasses import dataclass, field
import math

from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import task_functions
from humanoid_vs_ros.core.servo_task import head_camera_pose
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
import numpy as np


def base_pose(q) -> np.ndarray:
    """Return T_world_base (4, 4) of the planar pose q = (x, y, yaw)."""
    c, s = math.cos(q[2]), math.sin(q[2])
    return pose_matrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                       np.array([q[0], q[1], 0.0]))


def step_pose(q, cmd, dt: float) -> np.ndarray:
    """
    Return the pose (3,) after ``dt`` s of the constant base twist ``cmd`` = (v_x, v_y, w_z).

    Exact for a constant twist (the SE(2) exponential): the base moves on an arc.
    """
    vx, vy, wz = (float(c) for c in cmd)
    a = wz * dt
    if abs(a) < 1e-9:
        dx, dy = vx * dt, vy * dt
    else:
        s, c1 = math.sin(a) / wz, (1.0 - math.cos(a)) / wz
        dx, dy = s * vx - c1 * vy, c1 * vx + s * vy
    c, s = math.cos(q[2]), math.sin(q[2])
    return np.array([q[0] + c * dx - s * dy, q[1] + s * dx + c * dy, q[2] + a])


@dataclass(frozen=True)
class PosterScene:
    """The wall poster and the head camera (module doc); distances in m."""

    T_base_camera: np.ndarray = field(
        default_factory=lambda: head_camera_pose((0.059, 0.0, 0.48), 0.0))
    d_goal: float = 1.55
    m_star: tuple = (0.0, 0.0, 1.0)

    def camera_in_goal(self, q) -> np.ndarray:
        """Return the pose (4, 4) of the current camera F in the goal camera frame F*."""
        return np.linalg.solve(self.T_base_camera, base_pose(q) @ self.T_base_camera)

    def pbvs(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Return the PBVS task (8) e (6,) and its exact L (6, 6) with the robot at pose q."""
        T = self.camera_in_goal(q)
        return (task_functions.pbvs_error(T[:3, :3], T[:3, 3]),
                task_functions.pbvs_interaction_matrix(T[:3, :3]))

    def error(self, q) -> np.ndarray:
        """Return the IBVS error e (6,) of eq. (11) with the robot at planar pose q."""
        T_wc = base_pose(q) @ self.T_base_camera
        T_wcs = self.T_base_camera                  # the goal camera F* (base at the origin)
        T = self.camera_in_goal(q)
        wall = T_wcs[0, 3] + self.d_goal
        n_cur = T_wc[:3, :3].T @ np.array([1.0, 0.0, 0.0])
        H = hg.homography_from_pose(T[:3, :3], T[:3, 3], n_cur, wall - T_wc[0, 3])
        return task_functions.ibvs_error(hg.scale_euclidean(H), np.asarray(self.m_star))

    def L_goal(self) -> np.ndarray:
        """Return L_hat = L(H = I) (6, 6) (``servo_controller.ibvs_interaction: at_goal``)."""
        return task_functions.ibvs_interaction_at_goal(np.array([0.0, 0.0, 1.0]) / self.d_goal,
                                                       np.asarray(self.m_star))

    def M(self) -> np.ndarray:
        """Return M = Ad(T_camera_base) (6, 6): the robot twist nu_m to the camera twist."""
        return adjoint(np.linalg.inv(self.T_base_camera))
