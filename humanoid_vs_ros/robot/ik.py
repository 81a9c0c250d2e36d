"""
Whole-body IKs by name (``IK_KINDS``): closed-form legs, a CoM loop on the trunk position.

``nao_analytic`` (:class:`WholeBodyIK`): NAO's legs with the coupled HipYawPitch, described
below. ``closed_form_from_model`` (:class:`ClosedFormFromModel`, the OP3): yaw-roll-pitch-pitch-
pitch-roll legs whose offsets are read from the compiled model (:func:`leg_geometry`).

Why analytic rather than a QP IK (``mink``): each NAO leg has exactly six joints whose three
hip axes intersect at one point, so for a given torso pose each foot pose has a closed-form
solution (a few atan2/acos, microseconds, no iteration, no local minimum, no extra dependency),
fast enough to run at the control rate inside the simulation loop. What the closed form does not
give is handled by two small scalar loops:

  * Coupled HipYawPitch (one motor on NAO): each leg's closed form yields its own HipYawPitch
    angle; they agree only for one trunk yaw. The trunk yaw is therefore solved (secant
    iterations on ``q_L - q_R = 0``) starting from the requested trunk yaw. Decision: the
    requested ``WalkingSample.trunk_yaw`` is only the initial guess; the achieved value is
    reported. Trunk roll and pitch are kept zero (upright trunk).
  * CoM: the trunk position is iterated so that the model CoM (MuJoCo's kinematics on the real
    masses) equals the reference CoM: ``p_torso += c_ref - c_model(p_torso)``, warm-started from
    the previous call's torso-to-CoM offset, so one or two iterations suffice at 100 Hz.

Leg chain (torso frame, URDF axes): hip point H, HipYawPitch about (0, 1/sqrt2, -+1/sqrt2),
HipRoll x, HipPitch y, thigh -L1 z, KneePitch y, tibia -L2 z, AnklePitch y, AnkleRoll x, sole
-Lf z. Writing the HipYawPitch rotation as Rx(+-pi/4) Rz(-+q0) Rx(-+pi/4) turns the hip into a
yaw-roll-pitch triple, so the solution is: ankle roll, knee and ankle pitch from the hip position
seen from the ankle, then the hip angles from a ZXY Euler decomposition.
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot import model as robot_model
from humanoid_vs_ros.robot import model_file
import mujoco
import numpy as np

#: Leg kinematics of the profile this closed form solves (``ik: nao_analytic``).
LEG = robot_model.PROFILE.legs
L1 = LEG.thigh_length
L2 = LEG.tibia_length
LF = LEG.foot_height
MAX_REACH = 0.999 * (L1 + L2)
MIN_REACH = 0.3 * (L1 + L2)
_C45 = math.cos(math.pi / 4)


def rot_x(a: float) -> np.ndarray:
    """Rotation about x, shape (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation about y, shape (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation about z, shape (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_ik(side: str, R_torso_sole: np.ndarray, p_torso_sole: np.ndarray) -> tuple:
    """
    Closed-form IK of one leg.

    Inputs:
        side: 'left' or 'right'.
        R_torso_sole: sole orientation in the torso frame, shape (3, 3).
        p_torso_sole: sole-frame origin in the torso frame, shape (3,) (m).

    Result:
        (q, reach_clipped): q = [HipYawPitch, HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll]
        (rad, unclipped by joint limits), and whether the hip-ankle distance had to be clipped to
        the reachable range (the foot is then as close as possible along the hip-ankle line).
    """
    sgn = 1.0 if side == 'left' else -1.0
    R = np.asarray(R_torso_sole, dtype=float).tolist()
    p = np.asarray(p_torso_sole, dtype=float).tolist()
    # Hip minus ankle, torso frame, then seen from the sole frame: r = R^T (H - p_ankle).
    d = (-p[0] - R[0][2] * LF, sgn * LEG.hip_offset_y - p[1] - R[1][2] * LF,
         LEG.hip_offset_z - p[2] - R[2][2] * LF)
    r = [R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2] for j in range(3)]
    dist = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    clipped = not (MIN_REACH <= dist <= MAX_REACH)
    if clipped:
        new = min(max(dist, MIN_REACH), MAX_REACH)
        r = [v * new / max(dist, 1e-9) for v in r]
        dist = new
    cos_k = (dist * dist - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    q3 = math.acos(max(-1.0, min(1.0, cos_k)))
    q5 = math.atan2(r[1], r[2])
    s_z = math.sqrt(r[1] * r[1] + r[2] * r[2])
    q4 = math.atan2(L2 * math.sin(q3), L1 + L2 * math.cos(q3)) - q3 - math.atan2(r[0], s_z)
    # M = R Rx(-q5) Ry(-(q3 + q4)); N = Rx(-sgn pi/4) M = Rz(a) Rx(b) Ry(g) (ZXY Euler).
    c5, s5 = math.cos(q5), math.sin(q5)
    b = q3 + q4
    cb, sb = math.cos(b), math.sin(b)
    # Rx(-q5) Ry(-b) = [[cb, 0, -sb], [s5 sb, c5, s5 cb], [c5 sb, -s5, c5 cb]]
    E = ((cb, 0.0, -sb), (s5 * sb, c5, s5 * cb), (c5 * sb, -s5, c5 * cb))
    M = [[R[i][0] * E[0][j] + R[i][1] * E[1][j] + R[i][2] * E[2][j] for j in range(3)]
         for i in range(3)]
    c4, s4 = _C45, -sgn * _C45  # cos / sin of -sgn pi/4
    n01 = M[0][1]
    n11 = c4 * M[1][1] - s4 * M[2][1]
    n21 = s4 * M[1][1] + c4 * M[2][1]
    n20 = s4 * M[1][0] + c4 * M[2][0]
    n22 = s4 * M[1][2] + c4 * M[2][2]
    alpha = math.atan2(-n01, n11)
    beta = math.asin(max(-1.0, min(1.0, n21)))
    gamma = math.atan2(-n20, n22)
    q = np.array([-sgn * alpha, beta + sgn * math.pi / 4, gamma, q3, q4, q5])
    return q, clipped


def subtree_bodies(model: mujoco.MjModel, root: int) -> np.ndarray:
    """Return the ids (k,) of body ``root`` and its descendants (the robot in a scene)."""
    def inside(b: int) -> bool:
        while b > 0:
            if b == root:
                return True
            b = model.body_parentid[b]
        return False

    return np.array([b for b in range(model.nbody) if inside(b)])


def sole_pose_world(pose4: np.ndarray) -> tuple:
    """Return (R_world_sole, p_world_sole) of a ``[x, y, z, yaw]`` sole pose (flat foot)."""
    return rot_z(float(pose4[3])), np.asarray(pose4[:3], dtype=float)


@dataclass(frozen=True)
class IKResult:
    """
    Whole-body IK solution.

    Fields:
        q: joint angles in :data:`humanoid_vs_ros.robot.model.ALL_JOINTS` order (rad), clipped to
            the joint limits, shape (14,).
        p_world_torso: torso position (m), shape (3,). yaw: achieved trunk yaw (rad).
        com_error: |c_ref - c_model| after the CoM loop (m).
        clipped: names of joints whose IK angle was outside the limits (clipped).
        reach_clipped: legs ('left'/'right') whose target was out of reach.
    """

    q: np.ndarray
    p_world_torso: np.ndarray
    yaw: float
    com_error: float
    clipped: tuple
    reach_clipped: tuple


class WholeBodyIK:
    """Feet sole poses + CoM + trunk yaw -> joint angles and torso pose (see module docstring)."""

    def __init__(self, model: mujoco.MjModel, head=(0.0, 0.0), com_iters: int = 4,
                 com_tol: float = 5e-4):
        """
        Bind to ``model`` (a private MjData is used for CoM evaluation).

        ``head`` = (HeadYaw, HeadPitch) used for the CoM evaluation (rad).
        """
        self.model = model
        self.data = mujoco.MjData(model)
        self.head = tuple(head)
        self.com_iters = int(com_iters)
        self.com_tol = float(com_tol)
        prof = robot_model.PROFILE
        self._torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, prof.root_body)
        self._root_q = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                           prof.root_joint)]
        self._qadr = np.array([model.jnt_qposadr[mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in robot_model.ALL_JOINTS])
        lim = np.array([robot_model.joint_limits(n)[:2] for n in robot_model.ALL_JOINTS])
        self.lower, self.upper = lim[:, 0], lim[:, 1]
        self._bodies = subtree_bodies(model, self._torso)
        self._mass = model.body_mass[self._bodies]
        self._mass_total = float(self._mass.sum())
        self._offset = None  # torso position minus CoM, world frame
        self._yaw_offset = 0.0  # achieved minus requested trunk yaw (warm start)
        self.yaw_tol = 1e-6  # HipYawPitch mismatch tolerance (rad)

    def reset(self) -> None:
        """Forget the warm starts (torso-to-CoM offset, trunk-yaw correction)."""
        self._offset = None
        self._yaw_offset = 0.0

    def legs(self, yaw: float, p_world_torso: np.ndarray, left: tuple, right: tuple) -> tuple:
        """Solve both legs for a torso pose; return (qL, qR, reach_clipped list)."""
        R_wt = rot_z(yaw)
        out, reach = [], []
        for side, (R_ws, p_ws) in (('left', left), ('right', right)):
            q, c = leg_ik(side, R_wt.T @ R_ws, R_wt.T @ (p_ws - p_world_torso))
            out.append(q)
            if c:
                reach.append(side)
        return out[0], out[1], reach

    def coupled_legs(self, yaw0: float, p_world_torso: np.ndarray, left: tuple,
                     right: tuple) -> tuple:
        """Solve the trunk yaw for equal HipYawPitch angles; return (yaw, qL, qR, reach)."""
        y0 = yaw0
        qL, qR, reach = self.legs(y0, p_world_torso, left, right)
        f0 = qL[0] - qR[0]
        if abs(f0) < self.yaw_tol:
            return y0, qL, qR, reach
        y1 = y0 - f0 / 2.8
        for _ in range(6):
            qL, qR, reach = self.legs(y1, p_world_torso, left, right)
            f1 = qL[0] - qR[0]
            if abs(f1) < self.yaw_tol or f1 == f0:
                break
            y_new = y1 - f1 * (y1 - y0) / (f1 - f0)
            y0, y1, f0 = y1, min(max(y_new, yaw0 - 0.5), yaw0 + 0.5), f1
        return y1, qL, qR, reach

    def com_of(self, yaw: float, p_world_torso: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Return the model CoM (world, shape (3,)) for a torso pose and joint angles (14,)."""
        d = self.data
        d.qpos[self._root_q:self._root_q + 3] = p_world_torso
        d.qpos[self._root_q + 3:self._root_q + 7] = (math.cos(yaw / 2), 0.0, 0.0,
                                                     math.sin(yaw / 2))
        d.qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, d)
        return self._mass @ d.xipos[self._bodies] / self._mass_total

    def solve(self, com_ref: np.ndarray, left_pose4: np.ndarray, right_pose4: np.ndarray,
              trunk_yaw: float) -> IKResult:
        """Whole-body IK for a CoM reference (3,), sole poses ``[x, y, z, yaw]`` and trunk yaw."""
        com_ref = np.asarray(com_ref, dtype=float)
        left, right = sole_pose_world(left_pose4), sole_pose_world(right_pose4)
        if self._offset is None:
            self._offset = np.array([0.0, 0.0, 0.055])
        p_t = com_ref + self._offset
        yaw = float(trunk_yaw) + self._yaw_offset
        err = np.inf
        for _ in range(max(1, self.com_iters)):
            yaw, qL, qR, reach = self.coupled_legs(yaw, p_t, left, right)
            q = np.concatenate([qL, qR, self.head])
            q = np.clip(q, self.lower, self.upper)
            c = self.com_of(yaw, p_t, q)
            e = com_ref - c
            err = float(np.linalg.norm(e))
            if err < self.com_tol:
                break
            p_t = p_t + e
        if err >= self.com_tol:
            yaw, qL, qR, reach = self.coupled_legs(yaw, p_t, left, right)
            q = np.concatenate([qL, qR, self.head])
            q = np.clip(q, self.lower, self.upper)
            err = float(np.linalg.norm(com_ref - self.com_of(yaw, p_t, q)))
        raw = np.concatenate([qL, qR, self.head])
        bad = (raw < self.lower - 1e-9) | (raw > self.upper + 1e-9)
        clipped = tuple(n for n, b in zip(robot_model.ALL_JOINTS, bad) if b)
        self._offset = p_t - com_ref
        self._yaw_offset = float(np.clip(yaw - float(trunk_yaw), -0.3, 0.3))
        return IKResult(q=q, p_world_torso=p_t, yaw=yaw, com_error=err, clipped=clipped,
                        reach_clipped=tuple(reach))


#: Canonical joint axes of a yaw-roll-pitch-pitch-pitch-roll leg (hip yaw z, hip roll x, hip,
#: knee and ankle pitch y, ankle roll x), the chain :class:`ClosedFormFromModel` solves.
CANONICAL_LEG_AXES = ((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0))


@dataclass(frozen=True)
class LegGeometry:
    """
    One leg's kinematics in the trunk frame, read from a compiled model.

    ``yaw_origin`` (3,) hip-yaw joint position (m); ``hip_in_yaw`` (3,) hip roll/pitch point in
    the yaw link (m); ``thigh``, ``shank`` lengths and ``foot`` ankle point to sole (m); ``signs``
    (6,) of the model's joint axes against :data:`CANONICAL_LEG_AXES`.
    """

    yaw_origin: np.ndarray
    hip_in_yaw: np.ndarray
    thigh: float
    shank: float
    foot: float
    signs: np.ndarray


def leg_geometry(model: mujoco.MjModel, joints: tuple, sole_site: str) -> LegGeometry:
    """
    Read one leg's geometry from ``model`` (6 joint names, hip to ankle); raise if it differs.

    The closed form needs: a serial chain, axes along :data:`CANONICAL_LEG_AXES` (either sign),
    unrotated link frames, the hip pitch joint on the hip roll axis, straight thigh and shank along
    z, the ankle roll axis through the ankle pitch axis, the two lateral pitch offsets cancelling,
    and the sole site under the ankle point, parallel to the foot. InvalidParameterError names the
    assumptions that fail.
    """
    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joints]
    if min(jid) < 0:
        raise InvalidParameterError(f'leg joints {joints} not all in the model')
    bodies = [int(model.jnt_bodyid[j]) for j in jid]
    pos = [np.array(model.body_pos[b]) for b in bodies]
    signs = []
    for j, canon in zip(jid, CANONICAL_LEG_AXES):
        axis = np.array(model.jnt_axis[j])
        dot = float(axis @ canon)
        if abs(abs(dot) - 1.0) > 1e-9 or np.any(model.jnt_pos[j] != 0):
            raise InvalidParameterError(f'joint {model.joint(j).name}: axis {axis} is not '
                                        f'+-{canon} through the body origin')
        signs.append(math.copysign(1.0, dot))
    for b in bodies:
        if not np.allclose(model.body_quat[b], (1, 0, 0, 0)):
            raise InvalidParameterError(f'body {model.body(b).name} is rotated; the closed form '
                                        'needs link frames parallel to the trunk at zero angles')
    roll, pitch, knee, ankle, aroll = pos[1], pos[2], pos[3], pos[4], pos[5]
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, sole_site)
    sole = np.array(model.site_pos[site])
    parents = [int(model.body_parentid[b]) for b in bodies]
    checks = {
        'a serial chain (each joint in the child of the previous one)':
            all(parents[i] == bodies[i - 1] for i in range(1, 6)),
        'sole frame parallel to the foot': np.allclose(model.site_quat[site], (1, 0, 0, 0)),
        'pitch joint on the roll axis': abs(pitch[2]) < 1e-12,
        'straight thigh': abs(knee[0]) + abs(knee[1]) < 1e-12,
        'straight shank': abs(ankle[0]) + abs(ankle[1]) < 1e-12,
        'ankle roll axis through the ankle pitch axis': abs(aroll[2]) < 1e-12,
        'lateral offsets cancel': abs(pitch[1] + aroll[1]) < 1e-12,
        'sole under the ankle point': abs(sole[0] + aroll[0]) < 1e-9 and abs(sole[1]) < 1e-12,
    }
    bad = [k for k, ok in checks.items() if not ok]
    if bad:
        raise InvalidParameterError(f'leg {joints[0]}...: the closed-form IK assumptions fail: '
                                    f'{bad}')
    return LegGeometry(yaw_origin=pos[0], hip_in_yaw=roll + np.array([pitch[0], 0.0, 0.0]),
                       thigh=-float(knee[2]), shank=-float(ankle[2]), foot=-float(sole[2]),
                       signs=np.array(signs))


def leg_ik_from_geometry(geo: LegGeometry, R_trunk_sole: np.ndarray, p_trunk_sole: np.ndarray,
                         yaw_guess: float = 0.0) -> tuple:
    """
    Closed-form IK of one yaw-roll-pitch-pitch-pitch-roll leg (:func:`leg_geometry`).

    Hip point H, ankle point A = sole + foot z: knee from |H - A|, ankle roll and pitch from
    ``r = R^T (H - A)``, hip yaw, roll and pitch from the ZXY Euler angles of
    ``R Rx(-roll_a) Ry(-(knee + pitch_a))``. The hip point depends on the yaw when the yaw axis
    misses it (the OP3: 0.1 mm), so it is recomputed for the solved yaw until the yaw repeats
    (a contraction: two or three passes). Decision: the knee-forward branch.
    Inputs: ``R_trunk_sole`` (3, 3), ``p_trunk_sole`` (3,) m, ``yaw_guess`` geometric hip yaw of
    the first pass (rad). Result: ``(q (6,) model joint angles, rad; reach_clipped)``.
    """
    R = np.asarray(R_trunk_sole, dtype=float)
    p = np.asarray(p_trunk_sole, dtype=float)
    L1, L2 = geo.thigh, geo.shank
    A = p + R[:, 2] * geo.foot
    psi = float(yaw_guess)
    clipped = False
    geometric = np.zeros(6)
    for _ in range(6):
        psi_used = psi
        H = geo.yaw_origin + rot_z(psi) @ geo.hip_in_yaw
        r = R.T @ (H - A)
        dist = float(np.linalg.norm(r))
        lo, hi = 0.3 * (L1 + L2), 0.999 * (L1 + L2)
        clipped = not (lo <= dist <= hi)
        if clipped:
            new = min(max(dist, lo), hi)
            r = r * new / max(dist, 1e-9)
            dist = new
        cos_k = (dist * dist - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        t2 = math.acos(max(-1.0, min(1.0, cos_k)))
        phi2 = math.atan2(r[1], r[2])
        alpha = math.atan2(-L1 * math.sin(t2), L2 + L1 * math.cos(t2))
        t3 = alpha - math.atan2(r[0], math.hypot(r[1], r[2]))
        M = R @ rot_x(-phi2) @ rot_y(-(t2 + t3))
        psi = math.atan2(-M[0, 1], M[1, 1])
        phi = math.asin(max(-1.0, min(1.0, M[2, 1])))
        t1 = math.atan2(-M[2, 0], M[2, 2])
        geometric = np.array([psi, phi, t1, t2, t3, phi2])
        if abs(psi - psi_used) < 1e-12:
            break
    return geometric * geo.signs, clipped


class ClosedFormFromModel:
    """
    Whole-body IK of legs that :func:`leg_geometry` accepts, every offset read from the model.

    The profile's ``ik: closed_form_from_model``. Same interface as :class:`WholeBodyIK`. The hip
    yaws are independent (no coupling), so the trunk has the requested yaw; the trunk is upright.
    The trunk position is iterated so that the model CoM (MuJoCo kinematics, ``held`` joints at
    their posture, head at :attr:`head`) equals the reference, warm-started from the previous
    call's trunk-to-CoM offset (trunk frame).
    """

    def __init__(self, model: mujoco.MjModel, profile, head=(0.0, 0.0), com_iters: int = 4,
                 com_tol: float = 2e-4):
        """Bind to ``model`` (a private MjData evaluates the CoM)."""
        self.model = model
        self.data = mujoco.MjData(model)
        self.profile = profile
        self.head = tuple(head)
        self.com_iters, self.com_tol = int(com_iters), float(com_tol)
        self.geo = {'left': leg_geometry(model, profile.left_leg, profile.sole_sites['left']),
                    'right': leg_geometry(model, profile.right_leg,
                                          profile.sole_sites['right'])}

        def qadr(n):
            return model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]

        self._qadr = np.array([qadr(n) for n in profile.all_joints])
        for n, a in profile.held.items():
            self.data.qpos[qadr(n)] = a
        self._torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, profile.root_body)
        self._root_q = qadr(profile.root_joint)
        lim = np.array([profile.limits[n][:2] for n in profile.all_joints])
        self.lower, self.upper = lim[:, 0], lim[:, 1]
        self._bodies = subtree_bodies(model, self._torso)
        self._mass = model.body_mass[self._bodies]
        self._mass_total = float(self._mass.sum())
        self._offset = None
        self._yaw_guess = {'left': 0.0, 'right': 0.0}

    def reset(self) -> None:
        """Forget the warm starts."""
        self._offset = None
        self._yaw_guess = {'left': 0.0, 'right': 0.0}

    def legs(self, yaw: float, p_world_torso: np.ndarray, left4, right4) -> tuple:
        """Solve both legs for a trunk pose; return (qL (6,), qR (6,), reach-clipped sides)."""
        R_wt = rot_z(yaw)
        out, reach = [], []
        for side, pose in (('left', left4), ('right', right4)):
            R_ws, p_ws = sole_pose_world(pose)
            geo = self.geo[side]
            q, c = leg_ik_from_geometry(geo, R_wt.T @ R_ws, R_wt.T @ (p_ws - p_world_torso),
                                        self._yaw_guess[side])
            self._yaw_guess[side] = float(q[0] * geo.signs[0])
            out.append(q)
            if c:
                reach.append(side)
        return out[0], out[1], reach

    def set_pose(self, data: mujoco.MjData, yaw: float, p_world_torso, q) -> None:
        """Write the trunk pose and the joint vector (n,) into ``data.qpos`` (no kinematics)."""
        data.qpos[self._root_q:self._root_q + 3] = p_world_torso
        data.qpos[self._root_q + 3:self._root_q + 7] = (math.cos(yaw / 2), 0.0, 0.0,
                                                        math.sin(yaw / 2))
        data.qpos[self._qadr] = q

    def com_of(self, yaw: float, p_world_torso: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Return the model CoM (world, (3,)) for a trunk pose and joint vector (n,)."""
        self.set_pose(self.data, yaw, p_world_torso, q)
        mujoco.mj_kinematics(self.model, self.data)
        return self._mass @ self.data.xipos[self._bodies] / self._mass_total

    def solve(self, com_ref: np.ndarray, left_pose4: np.ndarray, right_pose4: np.ndarray,
              trunk_yaw: float) -> IKResult:
        """Whole-body IK for a CoM reference (3,), sole poses ``[x, y, z, yaw]`` and trunk yaw."""
        com_ref = np.asarray(com_ref, dtype=float)
        yaw = float(trunk_yaw)
        if self._offset is None:
            self._offset = np.array([0.01, 0.0, 0.005])
        p_t = com_ref + rot_z(yaw) @ self._offset
        err, reach = np.inf, []
        head = np.asarray(self.head, dtype=float)
        for _ in range(max(1, self.com_iters)):
            qL, qR, reach = self.legs(yaw, p_t, left_pose4, right_pose4)
            q = np.clip(np.concatenate([qL, qR, head]), self.lower, self.upper)
            e = com_ref - self.com_of(yaw, p_t, q)
            err = float(np.linalg.norm(e))
            if err < self.com_tol:
                break
            p_t = p_t + e
        if err >= self.com_tol:
            qL, qR, reach = self.legs(yaw, p_t, left_pose4, right_pose4)
            q = np.clip(np.concatenate([qL, qR, head]), self.lower, self.upper)
            err = float(np.linalg.norm(com_ref - self.com_of(yaw, p_t, q)))
        raw = np.concatenate([qL, qR, head])
        bad = (raw < self.lower - 1e-9) | (raw > self.upper + 1e-9)
        clipped = tuple(n for n, b in zip(self.profile.all_joints, bad) if b)
        self._offset = rot_z(yaw).T @ (p_t - com_ref)
        return IKResult(q=q, p_world_torso=p_t, yaw=yaw, com_error=err, clipped=clipped,
                        reach_clipped=tuple(reach))


#: Whole-body IK classes by the name a profile gives in ``ik``.
IK_KINDS = {'nao_analytic': WholeBodyIK, 'closed_form_from_model': ClosedFormFromModel}


def whole_body_ik(profile, model: mujoco.MjModel | None = None, **kwargs):
    """
    Return the whole-body IK a profile names (``profile.ik``), bound to ``model``.

    ``model`` defaults to the robot alone (:func:`~humanoid_vs_ros.robot.model.build_robot_model`
    or :func:`~humanoid_vs_ros.robot.model_file.build_robot_model`); an IK kind that is not
    implemented raises naming the valid kinds.
    """
    try:
        cls = IK_KINDS[profile.ik]
    except KeyError:
        raise InvalidParameterError(
            f'robot {profile.name!r}: ik {profile.ik!r} unknown; valid: {sorted(IK_KINDS)}'
        ) from None
    if cls is ClosedFormFromModel:
        if model is None:
            model = model_file.build_robot_model(profile)
        return cls(model, profile, **kwargs)
    if profile.mjcf != 'generated' or profile != robot_model.PROFILE:
        raise InvalidParameterError(
            f'robot {profile.name!r}: the generated model (and its closed form) is built for '
            f'{robot_model.PROFILE.name!r} only, not for mjcf {profile.mjcf!r}')
    return cls(robot_model.build_robot_model() if model is None else model, **kwargs)
