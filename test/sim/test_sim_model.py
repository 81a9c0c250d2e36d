"""NAO model, analytic IK, scenes and bad-input handling of the simulation."""

import math

from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.robot import ik
from humanoid_vs_ros.robot import model as rm
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.robot.walking_types import Support, WalkingSample
from humanoid_vs_ros.sim import scene as sc
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.simulator import RobotSim
import mujoco
import numpy as np
import pytest

NAO = load_profile('nao')


@pytest.fixture(scope='module')
def sim():
    """Return a standing robot in the empty scene."""
    return RobotSim('empty')


def test_mass_and_limits_follow_nao_reference(sim):
    """Robot mass = sum of the URDF link masses; joint ranges = the URDF limits."""
    m = sim.model
    expected = sum(v * (2 if k in NAO.paired else 1) for k, v in NAO.masses.items())
    assert m.body_subtreemass[sim.torso_id] == pytest.approx(expected, rel=1e-9)
    for name in rm.ALL_JOINTS:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        lo, hi = m.jnt_range[j]
        suffix = name[1:]
        if 'L' + suffix in NAO.left_leg:
            ref = NAO.limits['L' + suffix][:2]
            if name[0] == 'R' and 'Roll' in suffix:
                ref = (-ref[1], -ref[0])
            assert (lo, hi) == pytest.approx(ref)
    assert m.opt.timestep == pytest.approx(0.002)


def test_leg_ik_inverts_mujoco_forward_kinematics(sim):
    """Random leg angles -> MuJoCo sole pose -> closed-form IK returns the same angles."""
    m = mujoco.MjModel.from_xml_string(*sc.build_mjcf(sc.SceneConfig(), rm.RobotParams()))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    adr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
           for n in rm.ALL_JOINTS]
    for _ in range(20):
        q = np.zeros(14)
        q[:6] = rng.uniform([-0.6, -0.3, -1.0, 0.1, -0.8, -0.3], [0.5, 0.5, 0.4, 1.8, 0.8, 0.5])
        q[6:12] = rng.uniform([-0.6, -0.5, -1.0, 0.1, -0.8, -0.5], [0.5, 0.3, 0.4, 1.8, 0.8, 0.3])
        d.qpos[:7] = (0.1, -0.2, 0.3, 1, 0, 0, 0)
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        for side, sl in (('left', slice(0, 6)), ('right', slice(6, 12))):
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, rm.SOLE_SITES[side])
            qs, clipped = ik.leg_ik(side, d.site_xmat[sid].reshape(3, 3),
                                    d.site_xpos[sid] - d.qpos[:3])
            assert not clipped
            np.testing.assert_allclose(qs, q[sl], atol=1e-9)


def test_whole_body_ik_coupled_hip_and_com(sim):
    """Turned feet: equal HipYawPitch, exact sole poses and CoM (checked by MuJoCo FK)."""
    w = ik.WholeBodyIK(sim.model)
    com = np.array([0.02, 0.01, 0.255])
    left, right = np.array([0.03, 0.06, 0.0, 0.25]), np.array([0.0, -0.05, 0.01, -0.1])
    sol = w.solve(com, left, right, 0.0)
    assert sol.q[0] == pytest.approx(sol.q[6], abs=1e-6)
    probe = RobotSim('empty')
    probe.set_kinematic(sol.p_world_torso, sol.yaw, sol.q)
    np.testing.assert_allclose(probe.com(), com, atol=5e-4)
    for side, ref in (('left', left), ('right', right)):
        got = probe.sole_pose(side)
        np.testing.assert_allclose(got[:3], ref[:3], atol=2e-5)
        assert got[3] == pytest.approx(ref[3], abs=2e-5)


@pytest.mark.parametrize('scene', ['empty', 'eye_to_hand'])
def test_the_robot_alone_gives_the_ik_of_the_scene(scene):
    """The IK on build_robot_model() equals the IK on a scene's model (dot-pattern plate too)."""
    on_scene = ik.WholeBodyIK(sc.build_model(sc.load_scene(scene)))
    alone = ik.WholeBodyIK(rm.build_robot_model())
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, yaw = rng.uniform(-1.0, 1.0, 3)
        com = np.array([x, y, 0.255])
        left = np.array([x + rng.uniform(-0.04, 0.04), y + 0.05, rng.uniform(0.0, 0.02), yaw])
        right = np.array([x, y - 0.05, 0.0, yaw + rng.uniform(-0.1, 0.1)])
        a, b = on_scene.solve(com, left, right, yaw), alone.solve(com, left, right, yaw)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.p_world_torso, b.p_world_torso)
        assert (a.yaw, a.com_error) == (b.yaw, b.com_error)


def test_hip_yaw_pitch_is_coupled_in_physics():
    """Only LHipYawPitch is actuated; the equality constraint makes RHipYawPitch follow."""
    s = RobotSim('empty')
    assert 'RHipYawPitch' not in rm.ACTUATED_JOINTS
    q = s.joint_positions()
    q[0] = -0.15
    s.set_joint_targets(q)
    s.step(500)
    got = s.joint_positions()
    assert got[0] == pytest.approx(-0.15, abs=0.03)
    assert got[6] == pytest.approx(got[0], abs=0.01)


def test_unknown_scene_lists_valid_names():
    """An unknown scene name fails at start-up and lists the valid names."""
    with pytest.raises(InvalidParameterError) as exc:
        RobotSim('no_such_scene')
    for name in ('empty', 'eye_in_hand', 'eye_to_hand'):
        assert name in str(exc.value)
    assert set(sc.list_scenes()) >= {'empty', 'eye_in_hand', 'eye_to_hand'}


def test_scene_files_load_with_their_content():
    """Shipped scenes load; the eye-in-hand tube is the paper's 0.44 m tube 0.9 m ahead."""
    s = sc.load_scene('eye_in_hand')
    tube = s.obstacles[0]
    assert tube.shape == 'cylinder' and tube.height() == pytest.approx(0.44)
    assert tube.x == pytest.approx(0.9)
    sim = RobotSim(s)
    T = sim.obstacle_poses()['tube']
    assert T[2, 3] == pytest.approx(0.22)
    assert sc.load_scene('eye_to_hand').pattern is not None


def test_bad_parameters_are_rejected():
    """Out-of-range parameters raise InvalidParameterError naming the parameter."""
    with pytest.raises(InvalidParameterError, match='kp'):
        rm.RobotParams(kp=-1.0)
    with pytest.raises(InvalidParameterError, match='shape'):
        sc.ObstacleConfig('x', 'cone', 0.0, 0.0, (0.1, 0.1))
    with pytest.raises(InvalidParameterError, match='mode'):
        WalkingExecutor(RobotSim('empty'), 'teleport')


def _sample(sim, **kw):
    """Return a standing WalkingSample of ``sim``, fields overridden by ``kw``."""
    com, left, right, yaw = sim.stand_pose()
    fields = {'t': 0.0, 'com_pos': com, 'com_vel': np.zeros(3), 'com_acc': np.zeros(3),
              'zmp': com[:2], 'left_foot': left, 'right_foot': right, 'trunk_yaw': yaw,
              'support': Support.DOUBLE}
    fields.update(kw)
    return WalkingSample(**fields)


def test_nan_sample_is_rejected_and_posture_held():
    """A NaN sample is rejected (status, no exception) and the targets do not change."""
    s = RobotSim('empty')
    ex = WalkingExecutor(s)
    ex.step(_sample(s))
    before = s.data.ctrl.copy()
    com = s.stand_pose()[0].copy()
    com[0] = np.nan
    st = ex.step(_sample(s, com_pos=com))
    assert st.rejected and not st.ok and 'com_pos' in st.message
    np.testing.assert_array_equal(s.data.ctrl, before)
    st = ex.apply_joint_targets(np.full(14, np.nan))
    assert st.rejected
    np.testing.assert_array_equal(s.data.ctrl, before)
    assert np.all(np.isfinite(s.data.qpos))
    assert ex.step('not a sample').rejected
    assert ex.step(_sample(s, left_foot=np.array(['a', 'b', 'c', 'd']))).rejected
    assert ex.step(_sample(s, trunk_yaw=None)).rejected
    np.testing.assert_array_equal(s.data.ctrl, before)


def test_out_of_limit_targets_are_clipped_and_reported():
    """Joint targets beyond the limits are clipped to them and named in the status."""
    s = RobotSim('empty')
    ex = WalkingExecutor(s)
    q = s.joint_positions()
    q[3] = 3.0  # LKneePitch upper limit 2.11255
    st = ex.apply_joint_targets(q)
    assert st.ok and st.clipped == ('LKneePitch',)
    assert ex.targets[3] == pytest.approx(NAO.limits['LKneePitch'][1])
    com = s.stand_pose()[0].copy()
    com[2] = 0.5  # unreachable: legs too short
    st = ex.step(_sample(s, com_pos=com))
    assert st.ok and st.reach_clipped == ('left', 'right')
    st = ex.set_head(3.0, 0.0)
    assert st.clipped == ('HeadYaw',) and ex.head[0] == pytest.approx(NAO.limits['HeadYaw'][:2][1])
    assert math.isfinite(s.torso_pose()[2, 3])


def test_unknown_camera_fails_at_start_up():
    """Cameras named at construction are checked then, with the valid names listed."""
    with pytest.raises(InvalidInputError, match='FixedTop'):
        RobotSim('empty', cameras=('CameraTop', 'CameraBack'))


def test_reset_to_a_walking_sample():
    """reset(sample) starts from the sample's soles and CoM (no jump at the first step)."""
    s = RobotSim('empty')
    com, left, right, yaw = s.stand_pose()
    left = left + np.array([0.02, 0.01, 0.0, 0.1])
    s.reset(_sample(s, left_foot=left, com_pos=com + np.array([0.01, 0.0, -0.01])))
    np.testing.assert_allclose(s.sole_pose('left'), left, atol=1e-6)
    np.testing.assert_allclose(s.com(), com + np.array([0.01, 0.0, -0.01]), atol=6e-4)
    assert s.time == 0.0


def test_state_accessors_are_consistent_with_finite_differences():
    """Torso twist and joint velocities match finite differences of the poses while walking."""
    from humanoid_vs_ros.testing import scripted_walk as sw
    s = RobotSim('empty')
    ex = WalkingExecutor(s)
    walk = sw.ScriptedWalk(sw.footsteps_from_velocity([(1.0, 0.1, 0.0, 0.3)]), sw.GaitParams())
    for k, smp in enumerate(walk.samples()):
        ex.step(smp)
        if k == 120:
            break
    dt = s.timestep
    p0, q0, R0 = s.torso_pose()[:3, 3], s.joint_positions(), s.torso_pose()[:3, :3]
    s.step(1)
    p1, q1, R1 = s.torso_pose()[:3, 3], s.joint_positions(), s.torso_pose()[:3, :3]
    tw, qd = s.torso_twist(), s.joint_velocities()  # semi-implicit Euler: q1 = q0 + dt v1
    np.testing.assert_allclose((p1 - p0) / dt, tw[:3], atol=1e-3)
    W = (R1 @ R0.T - np.eye(3)) / dt
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], tw[3:], atol=2e-3)
    np.testing.assert_allclose((q1 - q0) / dt, qd, atol=1e-6)
    assert np.all(np.abs(s.joint_efforts()) <= 2 * 3.348 + 1e-6)


def test_scene_from_flat_ros_parameter_names_equals_file_loader():
    """Flattened (dotted) parameters of a scene file give the same scene as the file loader."""
    import os
    import yaml
    path = os.path.join(sc.scene_dirs()[0], 'eye_in_hand.yaml')
    with open(path, encoding='utf-8') as f:
        params = yaml.safe_load(f)['mujoco_sim']['ros__parameters']

    def flat(d, prefix=''):
        out = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out.update(flat(v, prefix + k + '.'))
            else:
                out[prefix + k] = v
        return out

    assert sc.scene_from_flat(flat(params), 'eye_in_hand') == sc.load_scene('eye_in_hand')
