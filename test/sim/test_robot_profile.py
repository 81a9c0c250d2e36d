"""The NAO robot profile against independent sources: the compiled model, physics, stated facts."""

import copy
import math
from pathlib import Path
import re

from humanoid_vs_ros.config import find_config
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot import ik
from humanoid_vs_ros.robot import model as rm
from humanoid_vs_ros.robot import model_file
from humanoid_vs_ros.robot.profiles import load_profile, profile_from_dict, ROBOT_SPEC
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.walking.params import params_from_dict
import mujoco
import numpy as np
import pytest
import yaml

NAO = load_profile('nao')


@pytest.fixture(scope='module')
def robot():
    """Return the compiled robot alone and its data at the zero posture (kinematics done)."""
    m = rm.build_robot_model()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    return m, d


def test_joint_and_actuator_names_are_those_of_the_compiled_model(robot):
    """The model generator spells its joints itself; the profile's lists must name them all."""
    m, _ = robot
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    hinges = {m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == hinge}
    assert hinges == set(NAO.all_joints) and len(NAO.all_joints) == len(hinges)
    assert tuple(m.actuator(i).name for i in range(m.nu)) == NAO.actuated_joints
    for i in range(m.nu):  # actuator names = joint names, and each drives its namesake
        assert m.joint(int(m.actuator_trnid[i, 0])).name == m.actuator(i).name
    free = [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_FREE]
    assert free == [NAO.root_joint]
    assert m.body(int(m.jnt_bodyid[m.joint(NAO.root_joint).id])).name == NAO.root_body
    eq = [(m.joint(int(m.eq_obj1id[k])).name, m.joint(int(m.eq_obj2id[k])).name)
          for k in range(m.neq)]
    assert dict(eq) == NAO.coupled


def test_leg_kinematics_are_the_compiled_models_geometry(robot):
    """Hip, knee, ankle and sole positions of the compiled model at zero angles."""
    m, d = robot
    leg = NAO.legs
    for side, sgn, chain in (('left', 1.0, NAO.left_leg), ('right', -1.0, NAO.right_leg)):
        p = {n: d.xanchor[m.joint(n).id] - d.xpos[m.body(NAO.root_body).id] for n in chain}
        hip, knee, ankle = p[chain[0]], p[chain[3]], p[chain[4]]
        assert hip == pytest.approx([0.0, sgn * leg.hip_offset_y, leg.hip_offset_z], abs=1e-12)
        assert np.linalg.norm(knee - hip) == pytest.approx(leg.thigh_length, abs=1e-12)
        assert np.linalg.norm(ankle - knee) == pytest.approx(leg.tibia_length, abs=1e-12)
        sole = d.site_xpos[m.site(NAO.sole_sites[side]).id] - d.xpos[m.body(NAO.root_body).id]
        assert ankle[2] - sole[2] == pytest.approx(leg.foot_height, abs=1e-12)
        axis = d.xaxis[m.joint(chain[0]).id]  # the 45-degree hip joint, mirrored in z
        expected = np.array(leg.hip_yaw_pitch_axis_left) * (1.0, 1.0, sgn)
        assert axis == pytest.approx(expected / np.linalg.norm(expected), abs=1e-12)
    # the closed form of the profile's ``ik`` solves exactly this leg
    assert NAO.ik in ik.IK_KINDS and (ik.L1, ik.L2, ik.LF) == (
        leg.thigh_length, leg.tibia_length, leg.foot_height)


def test_feet_sensors_and_pattern_mount_fit_the_compiled_body(robot):
    """Sole boxes span the outline; FSRs lie on the soles; the plate is above the head."""
    m, d = robot
    for side in ('left', 'right'):
        g = m.geom(NAO.foot_geoms[side][0]).id
        site = m.site(NAO.sole_sites[side]).id
        R = d.site_xmat[site].reshape(3, 3)
        centre = R.T @ (d.geom_xpos[g] - d.site_xpos[site])
        half = m.geom_size[g]
        box = (centre[0] - half[0], centre[0] + half[0], centre[1] - half[1], centre[1] + half[1])
        assert box == pytest.approx(NAO.foot_outline(side), abs=1e-9)
        x0, x1, y0, y1 = NAO.foot_outline(side)
        sgn = 1.0 if side == 'left' else -1.0
        for x, y in NAO.fsr_left.values():
            assert x0 < x < x1 and y0 < sgn * y < y1
    head = m.geom('head').id
    top = d.geom_xpos[head][2] + m.geom_size[head][0] - d.xpos[m.body(NAO.root_body).id][2]
    assert NAO.pattern_mount[2] > top + 0.03


def test_profile_matches_the_facts_it_was_taken_from(robot):
    """Stated NAO facts (nao_description, NAO docs): total mass, foot size, camera geometry."""
    m, _ = robot
    assert NAO.total_mass == pytest.approx(5.305, abs=5e-4)                  # stated total
    assert m.body_subtreemass[m.body(NAO.root_body).id] == pytest.approx(NAO.total_mass)
    x0, x1, y0, y1 = NAO.foot_outline_left
    assert (x1 - x0, y1 - y0) == pytest.approx((0.157, 0.088), abs=1e-9)   # 157 x 88 mm
    cam = NAO.camera('head')
    # square pixels: the two fields of view and the image size describe one pinhole
    fx = cam.width / 2 / math.tan(cam.hfov / 2)
    fy = cam.height / 2 / math.tan(cam.vfov / 2)
    assert fx == pytest.approx(fy, rel=2e-3)
    # the compiled camera (MuJoCo's fovy and resolution) is the profile's
    c = m.camera(cam.name).id
    assert tuple(m.cam_resolution[c]) == (cam.width, cam.height)
    assert math.radians(m.cam_fovy[c]) == pytest.approx(cam.vfov, rel=1e-6)
    lo, hi = NAO.camera('depth').depth_range
    assert 0.0 < lo < hi


def test_step_limits_keep_the_feet_apart_and_the_right_side_mirrors():
    """The narrowest lateral step clears the foot width; right roll limits mirror the left."""
    w = NAO.walking
    x0, x1, y0, y1 = NAO.foot_outline_left
    assert w['step_lateral_min'] >= (y1 - y0) - 1e-12
    assert w['step_lateral_min'] <= w['foot_spacing'] <= w['step_lateral_max']
    for left, right in zip(NAO.left_leg, NAO.right_leg):
        lo, hi, effort, vel = NAO.limits[left]
        if 'Roll' in left:
            lo, hi = -hi, -lo
        assert NAO.limits[right] == (lo, hi, effort, vel)


def test_a_second_profile_is_data_and_unknown_names_are_rejected():
    """Another robot is another file; what the package cannot build for it fails by name."""
    with pytest.raises(InvalidParameterError, match="unknown robot profile 'no_such_robot'.*nao"):
        load_profile('no_such_robot')
    with pytest.raises(InvalidParameterError, match='plain name'):
        load_profile('../robots/nao')
    assert 'nao' in ROBOT_SPEC.choices   # the node parameter lists the files there are
    with pytest.raises(InvalidParameterError, match="'robot' = 'no_such_robot'"):
        ROBOT_SPEC.validate('no_such_robot')
    doc = yaml.safe_load(find_config('robots/nao.yaml').read_text(encoding='utf-8'))
    small = copy.deepcopy(doc)
    small.update(name='small', ik='small_analytic')
    small['walking']['com_height'] = 0.24
    other = profile_from_dict(small)
    assert params_from_dict({}, other).com_height == 0.24
    assert params_from_dict({}, NAO).com_height == NAO.walking['com_height']
    with pytest.raises(InvalidParameterError, match='small_analytic'):
        ik.whole_body_ik(other)
    broken = copy.deepcopy(doc)
    del broken['walking']['step_turn_max']
    with pytest.raises(InvalidParameterError, match='step_turn_max'):
        profile_from_dict(broken)
    broken = copy.deepcopy(doc)
    del broken['joints']['limits']['HeadYaw']
    with pytest.raises(InvalidParameterError, match='HeadYaw'):
        profile_from_dict(broken)


def test_a_file_robot_whose_package_is_missing_fails_naming_what_to_install():
    """mjcf: file with an absent package: the model, the IK and the simulator name the pip line."""
    doc = yaml.safe_load(find_config('robots/op3.yaml').read_text(encoding='utf-8'))
    doc['model_file'].update(package='no_such_robot_assets', install='no-such-robot-assets==1.0')
    absent = profile_from_dict(doc)
    assert not model_file.available(absent)
    for build in (model_file.build_robot_model, ik.whole_body_ik,
                  lambda p: RobotSim('empty', profile=p)):
        with pytest.raises(InvalidParameterError, match='no-such-robot-assets==1.0'):
            build(absent)
    doc['mjcf'] = 'downloaded'
    with pytest.raises(InvalidParameterError, match="mjcf 'downloaded'.*generated.*file"):
        profile_from_dict(doc)
    doc['mjcf'] = 'file'
    doc['own_camera_hidden_groups'] = [7]
    with pytest.raises(InvalidParameterError, match='own_camera_hidden_groups'):
        profile_from_dict(doc)


#: The project's NAO reference sheet, ``shared/reference/nao.md`` in a folder above the checkout.
REFERENCE = next((p / 'shared' / 'reference' / 'nao.md' for p in Path(__file__).resolve().parents
                  if (p / 'shared' / 'reference' / 'nao.md').exists()), Path('/nonexistent'))


def _numbers(text: str) -> list[float]:
    """Return the numbers of a reference table cell (unicode minus and ± read as signs)."""
    return [float(v) for v in re.findall(r'-?\d+\.\d+|-?\d+', text.replace('−', '-')
                                                                  .replace('±', ''))]


@pytest.mark.skipif(not REFERENCE.exists(), reason='no NAO reference sheet above the checkout')
def test_profile_agrees_with_the_nao_reference_sheet():
    """Kinematics, limits and FSRs as the project's NAO reference sheet states them."""
    text = REFERENCE.read_text(encoding='utf-8')
    rows = dict(re.findall(r'^\| ([^|]+?) \| ([^|]+?) \|', text, re.MULTILINE))
    leg = NAO.legs
    hip = _numbers(rows['hip joints from torso origin'])
    assert (hip[1], hip[2]) == (leg.hip_offset_y, leg.hip_offset_z)
    assert _numbers(rows['thigh length (hip to knee)']) == [leg.thigh_length]
    assert _numbers(rows['tibia length (knee to ankle)']) == [leg.tibia_length]
    assert _numbers(rows['sole below ankle']) == [leg.foot_height]
    assert _numbers(rows['HeadYaw joint from torso'])[-1] == NAO.neck_offset_z
    top = _numbers(rows['top camera in head frame'])
    assert tuple(top[:3]) == NAO.camera('head').in_head and top[3] == NAO.camera('head').pitch
    x0, x1, y0, y1 = _numbers(rows['foot outline, left foot, ankle frame'])[:4]
    assert (x0, x1, y0, y1) == NAO.foot_outline_left
    limits = re.findall(r'^\| (\w+) \| ([^|]+) \| ([^|]+) \|', text, re.MULTILINE)
    checked = 0
    for joint, rng, effort in limits:
        if 'L' + joint in NAO.limits:
            lo, hi = _numbers(rng)
            e, v = _numbers(effort)
            assert NAO.limits['L' + joint] == (lo, hi, e, v), joint
            checked += 1
    assert checked == 6
    fsr = dict(re.findall(r'(front-left|front-right|rear-left|rear-right) \(([^)]+)\)', text))
    assert {k.replace('-', '_'): tuple(_numbers(v)) for k, v in fsr.items()} == NAO.fsr_left
