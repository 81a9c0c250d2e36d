"""
A poster from an image file: a photograph no code here generates (matplotlib's sample photo).

The rendered poster must be that photo, un-mirrored, with the width given and the aspect kept
(checked against the photo warped onto its corners, projected through the camera model), and
the tracker must recover the camera pose from it (eq. (10) ground truth, as test_vision_rendered).
"""

import copy
import shutil

import cv2
from humanoid_vs_ros.core.homography import decompose_homography, invert_homography
from humanoid_vs_ros.core.task_functions import metric_translation
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.sim import scene as sc
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.vision.tracker import FeatureTracker
import matplotlib.cbook
import numpy as np
import pytest

PHOTO = str(matplotlib.cbook.get_sample_data('grace_hopper.jpg', asfileobj=False))
WIDTH = 0.8  # m; the photo is 512 x 600 px, so the poster is 0.9375 m tall


def _poster_scene(**poster):
    params, _ = sc.load_scene_params('poster')
    params = copy.deepcopy(params)
    params['poster'].update(poster)
    return sc.scene_from_dict(params, 'photo')


def _gray(img):
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(float)


def test_the_photo_is_rendered_with_its_aspect_and_the_given_width():
    rows, cols = cv2.imread(PHOTO).shape[:2]
    scene = sc.SceneConfig(poster=sc.PosterConfig(x=1.6, z=0.55, width=0.5, image=PHOTO))
    assert scene.poster.height == pytest.approx(0.5 * rows / cols)
    sim = RobotSim(scene)
    img = sim.render_rgb('CameraTop')
    # the corners of a 0.5 m wide poster of the photo's aspect, from the poster frame
    c, R = scene.poster.frame()
    hw, hh = 0.25, 0.25 * rows / cols
    corners = np.array([c + R @ (sx * hw, sy * hh, 0.0)
                        for sx, sy in ((-1, 1), (1, 1), (1, -1), (-1, -1))])
    uv = sensors.project(sim.intrinsics(), sim.camera_pose('CameraTop'), corners)
    photo = cv2.imread(PHOTO)[..., ::-1]
    src = np.array([[-0.5, -0.5], [cols - 0.5, -0.5], [cols - 0.5, rows - 0.5],
                    [-0.5, rows - 0.5]], np.float32)
    size = (img.shape[1], img.shape[0])

    def corr(pattern, dst):
        G = cv2.getPerspectiveTransform(src, dst.astype(np.float32))
        warped = cv2.warpPerspective(pattern, G, size)
        mask = cv2.erode(cv2.warpPerspective(np.ones((rows, cols), np.uint8), G, size),
                         np.ones((5, 5), np.uint8)) > 0
        return np.corrcoef(_gray(img)[mask], _gray(warped)[mask])[0, 1]

    good = corr(photo, uv)
    assert good > 0.8
    assert corr(np.ascontiguousarray(photo[:, ::-1]), uv) < good - 0.3  # not mirrored
    # a 4:3 poster (the procedural one's aspect) of the same width does not match
    squashed = corners.copy()
    squashed[:, 2] = c[2] + np.sign(squashed[:, 2] - c[2]) * 0.25 * 0.75
    uv43 = sensors.project(sim.intrinsics(), sim.camera_pose('CameraTop'), squashed)
    assert corr(photo, uv43) < good - 0.2
    sim.close()


def test_the_tracker_recovers_the_camera_pose_on_the_photo():
    sim = RobotSim(_poster_scene(image=PHOTO, width=WIDTH), cameras=('CameraTop',))
    K = sim.intrinsics('CameraTop')
    sim.reset(stand_sample(1.0, 0.0, 0.0))
    target, T_w_target = sim.render_rgb('CameraTop'), sim.camera_pose('CameraTop')
    corners = sim.poster_corners_world()
    sim.reset(stand_sample(0.75, -0.1, 0.08))
    current, T_w_cur = sim.render_rgb('CameraTop'), sim.camera_pose('CameraTop')
    sim.close()
    out = FeatureTracker(target, K).update(current)
    assert out.ok and out.inlier_count >= 30

    def plane(T):
        X = (corners - T[:3, 3]) @ T[:3, :3]
        n = np.cross(X[1] - X[0], X[3] - X[0])
        n /= np.linalg.norm(n)
        return (n, float(n @ X[0])) if n @ X[0] > 0 else (-n, -float(n @ X[0]))

    n_cur, _ = plane(T_w_cur)
    _, d_target = plane(T_w_target)
    dec = decompose_homography(invert_homography(out.H), normal_prior=n_cur)
    T_target_cur = np.linalg.inv(T_w_target) @ T_w_cur
    assert np.linalg.norm(metric_translation(dec, d_target) - T_target_cur[:3, 3]) < 0.02


def test_a_large_image_is_resampled_and_keeps_its_aspect(tmp_path):
    big = cv2.resize(cv2.imread(PHOTO), (3072, 3600), interpolation=cv2.INTER_CUBIC)
    path = str(tmp_path / 'big.png')
    cv2.imwrite(path, big)
    p = sc.PosterConfig(z=1.0, width=0.6, image=path)
    tex = p.texture()
    assert max(tex.shape[:2]) == sc.POSTER_MAX_TEXTURE_PX
    assert tex.shape[0] / tex.shape[1] == pytest.approx(3600 / 3072, rel=1e-3)
    assert p.height == pytest.approx(0.6 * 3600 / 3072)


def test_bad_poster_images_fail_naming_poster_image(tmp_path):
    text = tmp_path / 'notes.png'
    text.write_text('not an image')
    tiny = tmp_path / 'tiny.png'
    cv2.imwrite(str(tiny), np.zeros((8, 40, 3), np.uint8))
    shutil.copy(PHOTO, tmp_path / 'photo.bmp')
    cases = [(str(tmp_path / 'missing.jpg'), 'no such file'),
             (str(text), 'not a readable PNG or JPEG'),
             (str(tmp_path / 'photo.bmp'), 'expected a PNG or JPEG file'),
             (str(tiny), 'at least 16 px')]
    for path, message in cases:
        with pytest.raises(InvalidParameterError, match=f'poster.image=.*{message}'):
            sc.PosterConfig(image=path)
    # 1.2 m wide at z = 0.55 m: the photo's 1.41 m height puts its lower edge under the floor
    with pytest.raises(InvalidParameterError, match=r'below the floor.*poster.width'):
        _poster_scene(image=PHOTO)


def test_a_relative_image_path_is_relative_to_the_scene_file(tmp_path):
    params, _ = sc.load_scene_params('poster')
    params = copy.deepcopy(params)
    params['poster'].update(image='photo.jpg', width=WIDTH)
    shutil.copy(PHOTO, tmp_path / 'photo.jpg')
    sc.write_scene(params, str(tmp_path / 'mine.yaml'), 'a test scene')
    scene = sc.load_scene(str(tmp_path / 'mine.yaml'))
    assert scene.poster.image == str(tmp_path / 'photo.jpg')
    assert scene.poster.height == pytest.approx(WIDTH * 600 / 512)
