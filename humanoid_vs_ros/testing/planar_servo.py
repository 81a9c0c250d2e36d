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
:class:`OverheadScene` is the eye-to-hand counterpart: a fixed camera looking down at a pattern on
the robot, its servo task from the pattern's posed homography.
"""

from dataclasses import dataclass, field
import math

from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core import task_functions
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
import numpy as np
from scipy.spatial.transform import Rotation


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
        default_factory=lambda: sc.head_camera_pose((0.059, 0.0, 0.48), 0.0))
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


@dataclass(frozen=True)
class OverheadScene:
    """
    Eye-to-hand: a fixed camera C looking down from 2.6 m at a pattern 0.55 m up on the base.

    The pattern faces up (its z axis); the desired pattern pose is the robot at ``goal``
    (x, y, yaw). Planes follow (10): n points from the camera to the plane, n^T X = d > 0.
    """

    T_C_world: np.ndarray = field(default_factory=lambda: pose_matrix(
        Rotation.from_euler('x', math.pi).as_matrix(), np.array([0.0, 0.0, 2.6])))
    T_base_pattern: np.ndarray = field(
        default_factory=lambda: pose_matrix(np.eye(3), np.array([0.0, 0.0, 0.55])))
    goal: tuple = (0.2, 0.0, 0.1)

    def pattern_in_camera(self, q) -> np.ndarray:
        """Return T_C_pattern (4, 4) with the robot at planar pose q."""
        return self.T_C_world @ base_pose(q) @ self.T_base_pattern

    @staticmethod
    def plane(T_C_pattern) -> tuple[np.ndarray, float]:
        """Return (n (3,), d) of the pattern plane in C."""
        n = -T_C_pattern[:3, 2]
        return n, float(n @ T_C_pattern[:3, 3])

    def servo_task(self, q, K, **cfg) -> sc.ServoOutput:
        """
        Return the servo's task (eye-to-hand) of the pattern's posed homography at pose q.

        ``K`` (3, 3) the fixed camera's intrinsics; ``cfg`` overrides the ServoConfig (default:
        PBVS, the plane's true normal as prior, target_normal and d_target of the desired pose,
        m* the desired pattern origin's image).
        """
        T_des = self.pattern_in_camera(self.goal)
        T_cur = self.pattern_in_camera(q)
        T_bar = T_des @ np.linalg.inv(T_cur)   # X_des = T_bar X_cur in C
        n_cur, d_cur = self.plane(T_cur)
        H = hg.homography_from_pose(T_bar[:3, :3], T_bar[:3, 3], n_cur, d_cur)
        G = K @ np.linalg.inv(H) @ np.linalg.inv(K)
        n_des, d_des = self.plane(T_des)
        m_des = T_des[:3, 3] / T_des[2, 3]
        base = {'configuration': 'eye_to_hand', 'd_target': d_des, 'normal_prior': tuple(n_cur),
                'target_normal': tuple(n_des), 'm_star': tuple(m_des[:2]),
                'T_base_pattern': self.T_base_pattern, 'T_camera_pattern_desired': T_des}
        base.update(cfg)
        return sc.servo_task(G, K, sc.ServoConfig(**base))
