"""
Simulated sensors: camera intrinsics and poses, RGB/depth rendering, foot CoP and FSR readings.

Camera conventions: MuJoCo cameras look along their -z with y up; the optical frame used by the
package (x right, y down, z forward) is ``R_world_optical = R_world_cam @ diag(1, -1, -1)``. MuJoCo
renders a pinhole image with square pixels whose vertical field of view is ``fovy`` and whose
principal point is the image centre, so (OpenCV pixel convention, pixel (0, 0) centred at (0, 0))
``fx = fy = (H / 2) / tan(fovy / 2)``, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``
(:func:`intrinsics_from_fovy`; checked against rendered markers in the tests).

Depth: metres along the optical axis (z in the optical frame). Decision: pixels with no return
(depth outside ``[min_range, max_range]``, e.g. the sky or closer than the sensor's minimum) are
NaN, as REP 118 prescribes for floating-point depth images; the ROS bridge may convert them to 0
for 16UC1.

CoP: the contact forces of each sole (``mj_contactForce``, rotated to the world) give the foot's
normal force ``F = sum f_z`` and CoP ``sum f_z p / F``; the overall CoP combines both feet.
FSR: four load cells at the robot profile's FSR positions (``feet.fsr_left``) under a rigid sole
plate. With equal cell stiffness the plate settles in a plane, so the readings are affine in the
cell position,
``f_i = l0 + l1 x_i + l2 y_i``, with ``l`` fixed by ``sum f_i = F`` and ``sum f_i p_i = F cop``
(the minimum-norm solution of that 3 x 4 system). When the CoP leaves the FSR quadrilateral a cell
would read a negative force: negative readings are set to zero and the others rescaled to keep the
sum equal to ``F`` (the cell lifted off).
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros.errors import InvalidInputError
import mujoco
import numpy as np

R_CAM_OPTICAL = np.diag([1.0, -1.0, -1.0])


def intrinsics_from_fovy(fovy: float, width: int, height: int) -> np.ndarray:
    """Return the 3x3 pinhole K of a MuJoCo camera (``fovy`` in rad, image size in pixels)."""
    if not (0.0 < fovy < math.pi) or width <= 0 or height <= 0:
        raise InvalidInputError(f'bad camera: fovy={fovy} rad, size={width}x{height}')
    f = (height / 2.0) / math.tan(fovy / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def camera_id(model: mujoco.MjModel, name: str) -> int:
    """Return the camera id, or raise listing the valid camera names."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if cid < 0:
        valid = [model.camera(i).name for i in range(model.ncam)]
        raise InvalidInputError(f'unknown camera {name!r}; valid cameras: {", ".join(valid)}')
    return cid


def camera_intrinsics(model: mujoco.MjModel, name: str) -> np.ndarray:
    """Return K (3, 3) of a named camera from MuJoCo's fovy (deg) and resolution."""
    cid = camera_id(model, name)
    w, h = (int(v) for v in model.cam_resolution[cid])
    return intrinsics_from_fovy(math.radians(float(model.cam_fovy[cid])), w, h)


def camera_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """Return T_world_optical (4, 4) of a named camera (optical: x right, y down, z forward)."""
    cid = camera_id(model, name)
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ R_CAM_OPTICAL
    T[:3, 3] = data.cam_xpos[cid]
    return T


def project(K: np.ndarray, T_world_optical: np.ndarray, p_world: np.ndarray) -> np.ndarray:
    """Project world points (N, 3) to pixels (N, 2) (points must be in front of the camera)."""
    p = np.atleast_2d(p_world)
    R, t = T_world_optical[:3, :3], T_world_optical[:3, 3]
    pc = (p - t) @ R
    uv = pc @ K.T
    return uv[:, :2] / uv[:, 2:3]


@dataclass(frozen=True)
class FootForces:
    """
    Contact reading of one foot (world frame).

    Fields:
        force: total normal (vertical) force (N). cop: CoP on the ground (x, y) (m), NaN if
        force == 0. fsr: the four FSR readings (N) in the profile's ``fsr_left`` order, shape (4,).
        n_contacts: number of active contacts.
    """

    force: float
    cop: np.ndarray
    fsr: np.ndarray
    n_contacts: int


def fsr_matrix(fsr_left: dict, side: str) -> np.ndarray:
    """
    Return P (4, 3) with f = P [F, F x, F y]: the least-norm FSR split of fsr_distribution.

    ``fsr_left``: FSR name -> (x, y) in the left sole frame (m); the right foot mirrors y.
    """
    pts = np.array(list(fsr_left.values()))
    if side == 'right':
        pts[:, 1] *= -1.0
    A = np.vstack([np.ones(4), pts[:, 0], pts[:, 1]])
    return A.T @ np.linalg.inv(A @ A.T)


def fsr_distribution(force: float, cop_sole: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Return the FSR readings (N) of a foot from its normal force, sole CoP (2,), P of a side."""
    if force <= 0.0 or not all(math.isfinite(v) for v in cop_sole):
        return np.zeros(P.shape[0])
    f = P @ (force * np.array([1.0, cop_sole[0], cop_sole[1]]))
    if np.any(f < 0.0):
        f = np.maximum(f, 0.0)
        f *= force / f.sum()
    return f


class ContactReader:
    """Reads per-foot forces, CoP and FSR values from a MuJoCo state."""

    def __init__(self, model: mujoco.MjModel, foot_geoms: dict, sole_sites: dict,
                 fsr_left: dict):
        """
        Bind to ``model``; find each foot's geoms and sole site.

        ``foot_geoms``: side -> sole geom names (a tuple: a foot may have several boxes);
        ``sole_sites``: side -> site name; ``fsr_left``: fsr_matrix's.
        """
        self._fsr = {s: fsr_matrix(fsr_left, s) for s in foot_geoms}
        self.model = model
        self.geom = {s: np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
                                  for n in names]) for s, names in foot_geoms.items()}
        self.site = {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n)
                     for s, n in sole_sites.items()}
        self._f = np.zeros(6)
        # (sides, ngeom) membership table: a contact's feet by two lookups (np.isin sorts)
        self._member = np.zeros((len(self.geom), model.ngeom), bool)
        for k, g in enumerate(self.geom.values()):
            self._member[k, g] = True

    def read(self, data: mujoco.MjData) -> dict:
        """
        Return {'left': FootForces, 'right': FootForces} for the current contacts.

        Each foot sums the world-z force of its contacts in contact order (a contact between
        both feet counts for both).
        """
        acc = {s: [0.0, np.zeros(2), 0] for s in self.geom}
        n = data.ncon
        if n:
            con = data.contact
            frame, pos = con.frame, con.pos
            hit = self._member[:, con.geom1[:n]] | self._member[:, con.geom2[:n]]
            for k, a in enumerate(acc.values()):
                for i in np.flatnonzero(hit[k]).tolist():
                    mujoco.mj_contactForce(self.model, data, i, self._f)
                    fz = abs(float((frame[i].reshape(3, 3).T @ self._f[:3])[2]))
                    a[0] += fz
                    a[1] += fz * pos[i][:2]
                    a[2] += 1
        out = {}
        for side, (fz, m, n) in acc.items():
            cop = m / fz if fz > 1e-9 else np.full(2, np.nan)
            sid = self.site[side]
            R = data.site_xmat[sid].reshape(3, 3)
            cop_sole = (R.T @ (np.append(cop, 0.0) - data.site_xpos[sid]))[:2]
            fsr = fsr_distribution(fz, cop_sole, self._fsr[side])
            out[side] = FootForces(force=fz, cop=cop, fsr=fsr, n_contacts=n)
        return out


def total_cop(feet: dict) -> np.ndarray:
    """Return the overall CoP (2,) from per-foot readings (NaN if nothing touches)."""
    f = sum(ff.force for ff in feet.values())
    if f <= 1e-9:
        return np.full(2, np.nan)
    return sum(ff.force * ff.cop for ff in feet.values() if ff.force > 0) / f


def depth_to_metres(raw: np.ndarray, min_range: float, max_range: float) -> np.ndarray:
    """Return depth (float32 metres) with NaN outside ``[min_range, max_range]``."""
    d = np.asarray(raw, dtype=np.float32).copy()
    d[~((d >= min_range) & (d <= max_range))] = np.nan
    return d
