"""
The simulation facade: a scene with the robot model, its state, sensors and ground truth.

Rendering is headless (EGL unless ``MUJOCO_GL`` says otherwise, :mod:`.render`). Shadows and
reflections are off (see :mod:`.scene`).
"""

import math

from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.robot import ik as wbik
from humanoid_vs_ros.robot import model as robot_model
from humanoid_vs_ros.robot.feedforward import StaticFeedforward
from humanoid_vs_ros.robot.profiles import load_profile, RobotProfile
from humanoid_vs_ros.sim import scene as scene_mod
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim.render import CameraRenderer
import mujoco
import numpy as np


class RobotSim:
    """
    A robot in a scene: physics stepping, rendering, contact sensing and ground truth.

    ``scene`` is a scene name (``config/scenes/<name>.yaml``), a YAML path or a
    :class:`~humanoid_vs_ros.sim.scene.SceneConfig`; unknown names raise listing valid names.
    ``profile``: the robot (None: the default profile); the scene builds it from the generated
    model (:mod:`humanoid_vs_ros.robot.model`) or attaches its file
    (:mod:`humanoid_vs_ros.robot.model_file`). Servo targets of a ``static_feedforward`` profile
    include the static torque over kp (:mod:`humanoid_vs_ros.robot.feedforward`) at reset; the
    walking generator adds it to the targets it sends.
    """

    def __init__(self, scene='empty', robot: robot_model.RobotParams = None,
                 depth_range: tuple | None = None, cameras: tuple = (),
                 profile: RobotProfile | None = None):
        """
        Build and compile the scene, then put the robot in its standing posture.

        ``depth_range``: (min, max) range of the depth sensor (m; None: the profile's depth
        camera's). ``cameras``: camera names the caller will use; checked here so that a wrong
        name fails at start-up (listing the valid names) rather than at the first frame.
        """
        self.profile = profile = profile or load_profile()
        if depth_range is None:
            depth_range = profile.camera('depth').depth_range
        if not (0.0 < float(depth_range[0]) < float(depth_range[1])):
            raise InvalidInputError(f'depth_range must satisfy 0 < min < max, got {depth_range}')
        self.scene = scene if isinstance(scene, scene_mod.SceneConfig) else \
            scene_mod.load_scene(scene)
        if profile.mjcf == 'generated':
            self.robot = robot or robot_model.RobotParams()
        elif robot is not None:
            raise InvalidInputError(f'robot {profile.name!r} keeps its file actuators: '
                                    'no RobotParams')
        else:
            self.robot = None
        self.model = scene_mod.build_model(self.scene, self.robot, profile)
        self.data = mujoco.MjData(self.model)
        self.depth_range = (float(depth_range[0]), float(depth_range[1]))
        m = self.model
        self.torso_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, profile.root_body)
        root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, profile.root_joint)
        self.root_qadr = m.jnt_qposadr[root]
        self.root_vadr = m.jnt_dofadr[root]
        joints = profile.all_joints
        self.joint_qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in joints])
        self.joint_vadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in joints])
        self.act_index = np.array([joints.index(n) for n in profile.actuated_joints])
        self.act_ids = np.array([self._actuator(profile.actuator(n))
                                 for n in profile.actuated_joints])
        held = list(profile.held)
        self._held_qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in held], dtype=int)
        self._held_act = np.array([self._actuator(profile.actuator(n)) for n in held],
                                  dtype=int)
        self._held_q = np.array([profile.held[n] for n in held])
        self._coupled = [joints.index(n) for n in profile.coupled]
        self.contacts = sensors.ContactReader(m, profile.foot_geoms, profile.sole_sites,
                                              profile.fsr_left)
        self.ik = wbik.whole_body_ik(profile, m)
        self.feedforward = StaticFeedforward(profile, m) if profile.static_feedforward else None
        self._own_cameras = {c.name for c in profile.cameras.values()}
        self._renderer = None
        self._robot_bodies = self.ik._bodies
        for name in cameras:
            sensors.camera_id(m, name)
        self.reset()

    def _actuator(self, name: str) -> int:
        """Return an actuator id, or raise naming the actuator the profile expects."""
        a = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if a < 0:
            raise InvalidInputError(f'robot {self.profile.name!r}: no actuator {name!r}')
        return a

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Return the simulation clock, in s."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Return the physics step length, in s."""
        return float(self.model.opt.timestep)

    def cameras(self) -> tuple:
        """Return the names of all cameras."""
        return tuple(self.model.camera(i).name for i in range(self.model.ncam))

    def stand_pose(self) -> tuple:
        """Return (com (3,), left (4,), right (4,), yaw) of the initial standing posture."""
        x, y, yaw = self.scene.robot_x, self.scene.robot_y, self.scene.robot_yaw
        c, s = math.cos(yaw), math.sin(yaw)
        h = self.profile.walking['foot_spacing'] / 2.0
        left = np.array([x - s * h, y + c * h, 0.0, yaw])
        right = np.array([x + s * h, y - c * h, 0.0, yaw])
        com = np.array([x, y, self.profile.walking['com_height']])
        return com, left, right, yaw

    def reset(self, sample=None) -> None:
        """
        Reset time and put the robot in a standing posture (feet on the floor, servos on).

        Without ``sample`` the posture is :meth:`stand_pose` at the scene's initial pose; with a
        :class:`~humanoid_vs_ros.robot.walking_types.WalkingSample` (e.g. the walking
        generator's first one) it is that sample's CoM, soles and trunk yaw, so that execution
        starts without a jump.
        """
        mujoco.mj_resetData(self.model, self.data)
        if sample is None:
            com, left, right, yaw = self.stand_pose()
        else:
            com, left, right = (np.asarray(v, dtype=float) for v in
                                (sample.com_pos, sample.left_foot, sample.right_foot))
            yaw = float(sample.trunk_yaw)
            if not (np.all(np.isfinite(com)) and np.all(np.isfinite(left)) and
                    np.all(np.isfinite(right)) and math.isfinite(yaw)):
                raise InvalidInputError('reset sample must be finite')
        self.ik.reset()
        sol = self.ik.solve(com, left, right, yaw)
        self.data.qpos[self._held_qadr] = self._held_q
        self.data.ctrl[self._held_act] = self._held_q
        self.set_kinematic(sol.p_world_torso, sol.yaw, sol.q)
        q = sol.q
        if self.feedforward is not None:
            zmp = com[:2] if sample is None else np.asarray(sample.zmp, dtype=float)
            support = 'double' if sample is None else sample.support.value
            q = q + self.feedforward.offsets(sol, zmp, left, right, support)
        self.set_joint_targets(q)

    def set_kinematic(self, p_world_torso: np.ndarray, yaw: float, q: np.ndarray) -> None:
        """Set the base pose and joints directly (zero velocities) and recompute the state."""
        d = self.data
        d.qpos[self.root_qadr:self.root_qadr + 3] = p_world_torso
        d.qpos[self.root_qadr + 3:self.root_qadr + 7] = (math.cos(yaw / 2), 0, 0,
                                                         math.sin(yaw / 2))
        d.qpos[self.joint_qadr] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.model, d)

    def set_joint_targets(self, q: np.ndarray) -> None:
        """Set the servo targets from joint angles (n,) in ``all_joints`` order (finite)."""
        q = np.asarray(q, dtype=float)
        n = len(self.profile.all_joints)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise InvalidInputError(f'joint targets must be finite, shape ({n},), got {q!r}')
        self.data.ctrl[self.act_ids] = q[self.act_index]

    def joint_positions(self) -> np.ndarray:
        """Return the measured joint angles (n,) in ``all_joints`` order (rad)."""
        return self.data.qpos[self.joint_qadr].copy()

    def joint_velocities(self) -> np.ndarray:
        """Return the measured joint velocities (n,) in ``all_joints`` order (rad/s)."""
        return self.data.qvel[self.joint_vadr].copy()

    def joint_efforts(self) -> np.ndarray:
        """Return the servo torques (n,) in ``all_joints`` order (N m; coupled: constraint)."""
        tau = np.zeros(len(self.profile.all_joints))
        tau[self.act_index] = self.data.actuator_force[self.act_ids]
        for i in self._coupled:
            tau[i] = self.data.qfrc_constraint[self.joint_vadr[i]]
        return tau

    def torso_twist(self) -> np.ndarray:
        """Return the torso twist [v; w] (6,) in the world frame (m/s, rad/s)."""
        v = self.data.qvel[self.root_vadr:self.root_vadr + 6]
        R = self.data.xmat[self.torso_id].reshape(3, 3)  # free-joint angular velocity is local
        return np.concatenate([v[:3], R @ v[3:6]])

    def step(self, n: int = 1) -> None:
        """
        Advance the physics by ``n`` timesteps.

        ``mj_step`` leaves body, site and camera poses at the pre-integration state; they are
        recomputed here (kinematics, CoM, cameras: a few microseconds) so that ground truth and
        rendered images match the current ``qpos``. Contact forces are those of the last step.
        """
        mujoco.mj_step(self.model, self.data, nstep=int(n))
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    # ----------------------------------------------------------- ground truth
    def torso_pose(self) -> np.ndarray:
        """Return T_world_torso (4, 4)."""
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self.torso_id].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self.torso_id]
        return T

    def base_pose2d(self) -> np.ndarray:
        """Return the base (x, y, yaw): torso position on the ground and trunk yaw."""
        T = self.torso_pose()
        return np.array([T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0])])

    def torso_tilt(self) -> float:
        """Return the angle between the torso z axis and the vertical (rad)."""
        return float(math.acos(max(-1.0, min(1.0, self.data.xmat[self.torso_id][8]))))

    def com(self) -> np.ndarray:
        """Return the robot's centre of mass in the world (3,)."""
        return self.data.subtree_com[self.torso_id].copy()

    def camera_pose(self, name: str) -> np.ndarray:
        """Return T_world_optical (4, 4) of a named camera."""
        return sensors.camera_pose(self.model, self.data, name)

    def intrinsics(self, name: str | None = None) -> np.ndarray:
        """Return K (3, 3) of a named camera (None: the head camera)."""
        return sensors.camera_intrinsics(self.model, name or self.profile.camera('head').name)

    def obstacle_poses(self) -> dict:
        """Return {name: T_world_obstacle (4, 4)} (obstacle frame at its centre)."""
        out = {}
        for o in self.scene.obstacles:
            b = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f'obstacle_{o.name}')
            T = np.eye(4)
            T[:3, :3] = self.data.xmat[b].reshape(3, 3)
            T[:3, 3] = self.data.xpos[b]
            out[o.name] = T
        return out

    def pattern_points_world(self) -> np.ndarray:
        """Return the eye-to-hand dot centres in the world, shape (rows*cols, 3), row-major."""
        if self.scene.pattern is None:
            raise InvalidInputError(f'scene {self.scene.name!r} has no dot pattern')
        T = self.torso_pose()
        local = self.scene.pattern.dots_in_plate() + np.array(self.profile.pattern_mount)
        return local @ T[:3, :3].T + T[:3, 3]

    def poster_corners_world(self) -> np.ndarray:
        """
        Return the poster image corners in the world (4, 3): TL, TR, BR, BL.

        These are the outer corners of the image, i.e. OpenCV pixel coordinates (-0.5, -0.5),
        (W - 0.5, -0.5), (W - 0.5, H - 0.5), (-0.5, H - 0.5) of ``texture.poster(seed=...)``.
        """
        p = self.scene.poster
        if p is None:
            raise InvalidInputError(f'scene {self.scene.name!r} has no poster')
        c, R = p.frame()
        hw, hh = p.width / 2, p.height / 2
        return np.array([c + R @ (sx * hw, sy * hh, 0.0)
                         for sx, sy in ((-1, 1), (1, 1), (1, -1), (-1, -1))])

    # ---------------------------------------------------------------- contact
    def foot_forces(self) -> dict:
        """Return {'left': FootForces, 'right': FootForces}."""
        return self.contacts.read(self.data)

    def cop(self) -> np.ndarray:
        """Return the overall measured CoP (2,) (NaN when airborne)."""
        return sensors.total_cop(self.foot_forces())

    def fsr(self) -> np.ndarray:
        """Return the eight FSR readings (N): left then right, each in sensors.FSR_NAMES order."""
        f = self.foot_forces()
        return np.concatenate([f['left'].fsr, f['right'].fsr])

    def sole_pose(self, side: str) -> np.ndarray:
        """Return the measured sole pose ``[x, y, z, yaw]`` of 'left' or 'right'."""
        sid = self.contacts.site[side]
        R = self.data.site_xmat[sid].reshape(3, 3)
        p = self.data.site_xpos[sid]
        return np.array([p[0], p[1], p[2], math.atan2(R[1, 0], R[0, 0])])

    # -------------------------------------------------------------- rendering
    def _render_context(self) -> CameraRenderer:
        """Return the shared renderer, created on first use."""
        if self._renderer is None:
            self._renderer = CameraRenderer(self.model)
        return self._renderer

    def warmup(self) -> None:
        """Create the GL context and upload textures (~0.3 s) ahead of a timed loop."""
        self.render_rgb()
        self.render_depth()

    def _hidden(self, name: str) -> tuple:
        """Return the geom groups camera ``name`` renders without (the robot's own cameras)."""
        return self.profile.own_camera_hidden_groups if name in self._own_cameras else ()

    def render_rgb(self, name: str | None = None) -> np.ndarray:
        """Render camera ``name`` (None: head): RGB uint8, shape (H, W, 3), row 0 at the top."""
        name = name or self.profile.camera('head').name
        return self._render_context().rgb(self.data, sensors.camera_id(self.model, name),
                                          self._hidden(name))

    def render_depth(self, name: str | None = None) -> np.ndarray:
        """Render depth of camera ``name`` (None: depth): float32 m along the axis, NaN = none."""
        name = name or self.profile.camera('depth').name
        z = self._render_context().depth(self.data, sensors.camera_id(self.model, name),
                                         self._hidden(name))
        return sensors.depth_to_metres(z, *self.depth_range)

    def close(self) -> None:
        """Release the renderers."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
