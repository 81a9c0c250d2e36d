"""
The task between frames: its error predicted under the walking twists sent since its frame.

:class:`~humanoid_vs_ros.core.supervisor.ServoArbiter` holds a late task (frames missed) with
e + de, de the change of the e the servo would publish after the robot's motion since the task's
tick. One :class:`HoldPrediction` per task: :meth:`HoldPrediction.advance` at every control tick
with the walking twist held over it, :meth:`HoldPrediction.change` for de.

* IBVS (:class:`IbvsGeometry`, built by the servo from the homography of its frame): exact when
  the robot realises the twists sent (the kinematic model of
  :mod:`humanoid_vs_ros.testing.planar_servo`). The robot's displacement since the frame,
  D = prod_k exp(nu_k dt_k) (exact for a twist constant over each tick), moves the view by
  G = X D X^-1, X = T_camera_base eye-in-hand, T_C_base eye-to-hand (M = Ad(X)), accumulated as
  G <- G exp(M nu dt). Eye-in-hand the camera moves: the pose of the new view in the current one
  is T_A_A2 = G. Eye-to-hand the fixed camera sees the pattern's points move, X_A2 = G X_A:
  T_A_A2 = G^-1 (the sign of (13)).
  Then H2 (:func:`~humanoid_vs_ros.core.homography.displaced_homography`), e of (11) and, with
  the walking projection, e_law with M2 = M eye-in-hand, Ad(G) M eye-to-hand (the pattern's new
  pose in C): exactly what the servo computes from the homography of the new view.
* PBVS and a task without geometry (a 13-row /vs/task): linear, de = int e_dot dt with
  e_dot = -/+ J_v nu of (6)/(13) (:func:`predicted_error_rate`), J_v = L_hat M of the task;
  decision: the rate is exact for PBVS's exact L_hat, so PBVS keeps this model.
"""

from dataclasses import dataclass
from typing import Optional

from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core.control_laws import Configuration, walking_projection
from humanoid_vs_ros.core.hierarchy import visual_jacobian
from humanoid_vs_ros.core.spatial import adjoint, as_matrix, se3_exp
from humanoid_vs_ros.core.task_functions import ibvs_error
from humanoid_vs_ros.errors import InvalidInputError
import numpy as np

#: Tolerance on the middle singular value of a Euclidean homography (1 when scaled).
_EUCLIDEAN_TOL = 1e-6


def predicted_error_rate(J_v, nu_m, config: Configuration) -> np.ndarray:
    """
    Return e_dot (6,) of the task under the robot twist nu_m (6,): -/+ J_v nu_m of (6)/(13).

    With J_v = L_hat M (6, 6) and nu_task = M nu_m, eye-in-hand e_dot = +L nu (6) and eye-to-hand
    e_dot = -L nu_bar (13): e_dot = -sign J_v nu_m with the sign of
    :class:`~humanoid_vs_ros.core.control_laws.Configuration` (-1 / +1).
    """
    return -Configuration(config).sign * (as_matrix(J_v, (6, 6), 'J_v')
                                          @ as_matrix(nu_m, (6,), 'nu_m'))


@dataclass(frozen=True)
class IbvsGeometry:
    """
    The IBVS task of one frame as a function of the view: e of (11) for any displaced view.

    ``H`` (3, 3) the Euclidean current -> target homography (middle singular value 1, det > 0),
    ``n_over_d`` (3,) n / d of the plane in the current view (1/m; the servo takes
    :func:`~humanoid_vs_ros.core.homography.plane_in_source_view` of the target view's n* / d*),
    ``m_star`` (3,) the target point [x, y, 1] of (11), ``weights`` (6,) the walking-projection
    row weights (:func:`~humanoid_vs_ros.core.control_laws.walking_projection`) or None when the
    law gets e itself. Invalid values raise InvalidInputError naming the field.
    """

    H: np.ndarray
    n_over_d: np.ndarray
    m_star: np.ndarray
    weights: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        """Validate (module doc): finite, Euclidean H, m*_z = 1, usable weights."""
        H = as_matrix(self.H, (3, 3), 'H')
        s = np.linalg.svd(H, compute_uv=False)
        if abs(s[1] - 1.0) > _EUCLIDEAN_TOL or np.linalg.det(H) <= 0.0:
            raise InvalidInputError(f'H must be a Euclidean homography (middle singular value 1, '
                                    f'det > 0), got singular values {s.tolist()}, det '
                                    f'{np.linalg.det(H):.3g}')
        nd = as_matrix(self.n_over_d, (3,), 'n_over_d')
        if not np.linalg.norm(nd) > 0.0:
            raise InvalidInputError('n_over_d must be non-zero (1 / distance of the plane)')
        m_star = as_matrix(self.m_star, (3,), 'm_star')
        if m_star[2] != 1.0:
            raise InvalidInputError(f'm_star must be [x, y, 1], got {m_star.tolist()}')
        w = self.weights
        if w is not None:
            w = as_matrix(w, (6,), 'weights')
            if np.any(w < 0.0) or np.count_nonzero(w) < 3:
                raise InvalidInputError(f'weights must be >= 0 with at least 3 > 0, got '
                                        f'{w.tolist()}')
        for name, value in (('H', H), ('n_over_d', nd), ('m_star', m_star), ('weights', w)):
            object.__setattr__(self, name, value)

    def error(self, T_a_a2=None) -> np.ndarray:
        """Return e (6,) of (11) in the view A2 whose pose in the current view is T_a_a2 (4, 4)."""
        if T_a_a2 is None:
            return ibvs_error(self.H, self.m_star)
        H2, _ = hg.displaced_homography(self.H, self.n_over_d, T_a_a2)
        return ibvs_error(H2, self.m_star)


class HoldPrediction:
    """
    The change of a task's e since its frame under the robot twists sent after it (module doc).

    ``L_hat`` (6, 6), ``M`` (6, 6) the task's, ``config`` the camera configuration, ``geometry``
    the frame's :class:`IbvsGeometry` (IBVS) or None (the linear model).
    """

    def __init__(self, L_hat, M, config: Configuration,
                 geometry: Optional[IbvsGeometry] = None) -> None:
        """Start at the task's frame: no displacement, de = 0."""
        self.config = Configuration(config)
        self.geometry = geometry
        self._L_hat, self._M = L_hat, M
        self._de = np.zeros(6)    # linear model: int e_dot dt
        self._G = np.eye(4)       # geometric model: the view's displacement X D X^-1
        self._e0 = None           # geometric model: e_law of the frame itself

    def advance(self, nu_m, dt: float) -> None:
        """
        Add ``dt`` (s) of the robot twist ``nu_m`` (6,) held constant (the walking command sent).

        Raises InvalidInputError for a non-finite L_hat, M or twist.
        """
        if self.geometry is None:
            J_v = visual_jacobian(self._L_hat, self._M)
            self._de = self._de + predicted_error_rate(J_v, nu_m, self.config) * dt
        else:
            nu_task = as_matrix(self._M, (6, 6), 'M') @ as_matrix(nu_m, (6,), 'nu_m')
            self._G = self._G @ se3_exp(nu_task * dt)

    def change(self) -> np.ndarray:
        """
        Return de (6,): the predicted e of the law now less the task's own.

        Raises InvalidInputError (DegenerateGeometryError: the predicted view crossed the plane).
        """
        if self.geometry is None:
            return self._de
        if self._e0 is None:
            self._e0 = self._law_error(np.eye(4))
        return self._law_error(self._G) - self._e0

    def _law_error(self, G: np.ndarray) -> np.ndarray:
        geo = self.geometry
        eye_to_hand = self.config is Configuration.EYE_TO_HAND
        e = geo.error(np.linalg.inv(G) if eye_to_hand else G)
        if geo.weights is None:
            return e
        M2 = adjoint(G) @ self._M if eye_to_hand else self._M
        return walking_projection(e, visual_jacobian(self._L_hat, M2), geo.weights)
