"""
Static feed-forward on position-servo targets: ``q_servo = q_ik + tau / kp``.

A stiff servo (the generated NAO's kp 400 N m/rad) holds the IK posture; a soft one without
integral action (the OP3's Menagerie servos, kp 21.1 N m/rad, ``static_feedforward: true`` in its
profile) sags under the load: 0.04 rad at the knees standing, the trunk 3 deg back and the swing
foot dragging. The target is therefore offset by the torque that holds the planned posture, over
the servo's stiffness. Decision (a feed-forward on the targets, not a gain change; the file's
gains and force limits are kept):

``tau = g(q) - sum_feet J_foot(a)^T F_foot`` with MuJoCo's gravity and bias forces at zero
velocity (``mj_rne``) and the planned ground reaction ``F = (0, 0, m g)`` applied at the planned
ZMP on the stance foot in single support; in double support it is split between the soles in the
ratio that puts their weighted mean at the ZMP (along the line between the soles, both
application points shifted by the same residual). Velocities, the joints' damping and friction
loss, and the horizontal reaction ``m c_ddot`` are not compensated (with it, forward walks went
9 % beyond the plan instead of 4 %: without the matching trunk accelerations it is not a
consistent inverse dynamics, docs/robots.md).
"""

import mujoco
import numpy as np


class StaticFeedforward:
    """Target offsets (n,) in the profile's joint order for an IK solution and its plan."""

    def __init__(self, profile, model: mujoco.MjModel):
        """Bind to ``model`` (the robot alone or a scene; a private MjData is used)."""
        self.profile = profile
        self.model = m = model
        self.data = mujoco.MjData(m)

        def joint(n):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)

        for n, a in profile.held.items():
            self.data.qpos[m.jnt_qposadr[joint(n)]] = a
        self._qadr = np.array([m.jnt_qposadr[joint(n)] for n in profile.all_joints])
        self._dof = np.array([m.jnt_dofadr[joint(n)] for n in profile.all_joints])
        root = joint(profile.root_joint)
        self._root_q = m.jnt_qposadr[root]
        acts = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, profile.actuator(n))
                for n in profile.all_joints]
        self.kp = np.array([m.actuator_gainprm[a, 0] if a >= 0 else np.inf for a in acts])
        torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, profile.root_body)
        self.mass = float(m.body_subtreemass[torso])
        self.foot_body = {s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b)
                          for s, b in profile.foot_bodies.items()}
        self._jacp = np.zeros((3, m.nv))
        self._bias = np.zeros(m.nv)

    def loads(self, zmp: np.ndarray, left4: np.ndarray, right4: np.ndarray,
              support: str) -> dict:
        """Return {side: (share of the weight, application point (2,))} of the plan."""
        zmp = np.asarray(zmp, dtype=float)
        if support != 'double':
            return {support: (1.0, zmp)}
        pl = np.asarray(left4, dtype=float)[:2]
        pr = np.asarray(right4, dtype=float)[:2]
        u = pr - pl
        a = float(np.clip((zmp - pl) @ u / max(float(u @ u), 1e-12), 0.0, 1.0))
        shift = zmp - ((1.0 - a) * pl + a * pr)
        return {'left': (1.0 - a, pl + shift), 'right': (a, pr + shift)}

    def offsets(self, sol, zmp: np.ndarray, left4: np.ndarray, right4: np.ndarray,
                support: str) -> np.ndarray:
        """
        Return ``tau / kp`` (n,) (rad) for the IK solution ``sol`` and the planned ZMP (2,).

        ``support``: 'double', 'left' or 'right' (the stance foot). Joints without a servo
        (coupled followers) get 0.
        """
        m, d = self.model, self.data
        d.qpos[self._root_q:self._root_q + 3] = sol.p_world_torso
        d.qpos[self._root_q + 3:self._root_q + 7] = (np.cos(sol.yaw / 2), 0.0, 0.0,
                                                     np.sin(sol.yaw / 2))
        d.qpos[self._qadr] = sol.q
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_rne(m, d, 0, self._bias)
        F = np.array([0.0, 0.0, -m.opt.gravity[2] * self.mass])
        tau = self._bias.copy()
        for side, (share, point) in self.loads(zmp, left4, right4, support).items():
            if share <= 0.0:
                continue
            mujoco.mj_jac(m, d, self._jacp, None, np.array([point[0], point[1], 0.0]),
                          self.foot_body[side])
            tau -= self._jacp.T @ (share * F)
        return tau[self._dof] / self.kp
