"""Unit tests of humanoid_vs_ros.faults against independent computations."""

import math

from humanoid_vs_ros import faults as F
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np
import pytest

RNG = np.random.default_rng(7)
TEXTURE = RNG.integers(30, 220, size=(120, 160), dtype=np.uint8)


def test_pixel_noise_std_is_sigma():
    """Measured noise std on a mid-grey image = sqrt(sigma^2 + 1/12) (rounding), mean 0."""
    flat = np.full((400, 400), 128, np.uint8)
    f = F.PixelNoise(sigma=4.0)
    out = F.apply_image_faults(flat, 1.0, [f], seed=3)
    d = out.astype(float) - 128.0
    assert d.std() == pytest.approx(math.sqrt(16.0 + 1.0 / 12.0), rel=0.02)
    assert abs(d.mean()) < 0.05
    # deterministic from seed and time, different at another time or seed
    assert np.array_equal(out, F.apply_image_faults(flat, 1.0, [f], seed=3))
    assert not np.array_equal(out, F.apply_image_faults(flat, 1.01, [f], seed=3))
    assert not np.array_equal(out, F.apply_image_faults(flat, 1.0, [f], seed=4))


def test_motion_blur_kernel_energy_and_row_average():
    """Kernel sums to 1; a horizontal blur equals numpy's per-row moving average."""
    for length, angle in ((1, 0.0), (7, 0.0), (9, 0.7), (15, -2.0)):
        k = F.motion_blur_kernel(length, angle)
        assert k.sum() == pytest.approx(1.0)
        assert np.count_nonzero(k) <= length
    out = F.apply_image_faults(TEXTURE, 0.5, [F.MotionBlur(length=5, angle=0.0)])
    padded = np.pad(TEXTURE.astype(float), ((0, 0), (2, 2)), mode='edge')
    expected = np.stack([np.convolve(r, np.ones(5) / 5, mode='valid') for r in padded])
    assert np.abs(out.astype(float) - expected).max() <= 0.5 + 1e-6
    # a flat image is unchanged (energy preserved)
    flat = np.full((50, 50, 3), 77, np.uint8)
    assert np.array_equal(F.motion_blur(flat, 11, 1.0), flat)


def test_brightness_step_shifts_the_mean_and_window():
    """Mean shifts by the offset exactly (no clipping range); inactive outside the window."""
    f = F.Brightness(offset=20.0, start=1.0, duration=0.5)
    out = F.apply_image_faults(TEXTURE, 1.2, [f])
    assert out.astype(float).mean() - TEXTURE.astype(float).mean() == pytest.approx(20.0)
    assert np.array_equal(F.apply_image_faults(TEXTURE, 1.5, [f]), TEXTURE)
    assert np.array_equal(F.apply_image_faults(TEXTURE, 0.99, [f]), TEXTURE)


def test_occlusion_covers_the_fraction_for_two_seconds():
    """The grey-filled fraction of the image is 50 %; only during [start, start + 2 s)."""
    img = np.zeros((480, 640, 3), np.uint8)
    f = F.Occlusion(fraction=0.5, start=1.0)
    assert f.duration == 2.0
    out = F.apply_image_faults(img, 2.9, [f])
    assert np.mean(np.all(out == 128, axis=2)) == pytest.approx(0.5)
    assert not out[:, 320:].any()
    assert not F.apply_image_faults(img, 3.0, [f]).any()
    roi = F.apply_image_faults(img, 1.0, [F.Occlusion(fraction=0.25, roi=(100, 50, 300, 250))])
    assert np.count_nonzero(roi[..., 0]) == 50 * 200


def test_total_loss_blank_and_drop_for_three_seconds():
    """Blank mode gives a flat image (no texture); drop mode gives no frame; 3 s window."""
    f = F.TotalLoss(start=2.0)
    assert f.duration == 3.0
    assert np.ptp(F.apply_image_faults(TEXTURE, 4.9, [f])) == 0
    assert np.array_equal(F.apply_image_faults(TEXTURE, 5.0, [f]), TEXTURE)
    assert F.apply_image_faults(TEXTURE, 2.0, [F.TotalLoss(mode='drop', start=2.0)]) is None


def test_frame_drop_rate_is_the_probability():
    """Over 4000 frames the dropped share is 30 % within 3 binomial sigmas; deterministic."""
    f = F.FrameDrop(probability=0.3)
    small = TEXTURE[:4, :4]
    dropped = [F.apply_image_faults(small, k * 0.01, [f], seed=1) is None for k in range(4000)]
    sd = math.sqrt(0.3 * 0.7 / 4000)
    assert abs(np.mean(dropped) - 0.3) < 3 * sd
    again = [F.apply_image_faults(small, k * 0.01, [f], seed=1) is None for k in range(4000)]
    assert dropped == again


def test_frame_delay_bounds():
    """Fixed delay = delay; jittered delays uniform in [0, delay] (mean delay / 2)."""
    assert F.frame_delay(1.0, [F.FrameDelay(delay=0.2)]) == 0.2
    assert F.frame_delay(1.0, []) == 0.0
    d = np.array([F.frame_delay(k * 0.01, [F.FrameDelay(delay=0.2, jitter=True)])
                  for k in range(3000)])
    assert d.min() >= 0.0 and d.max() <= 0.2
    assert d.mean() == pytest.approx(0.1, abs=3 * 0.2 / math.sqrt(12 * 3000))
    with pytest.raises(InvalidParameterError, match='delay'):
        F.FrameDelay(delay=0.25)


def test_wrong_intrinsics_projection():
    """A point projected with the wrong K = (1.1 f) x / z + (c + d): closed form."""
    K = np.array([[550.0, 0, 320.0], [0, 550.0, 240.0], [0, 0, 1]])
    f = F.WrongIntrinsics(focal_scale=1.1, dcx=20.0, dcy=-20.0)
    K2 = F.apply_camera_info_faults(K, 0.0, [f])
    X = np.array([0.3, -0.2, 2.0])
    p = K2 @ X
    assert p[:2] / p[2] == pytest.approx([1.1 * 550 * 0.15 + 340.0, 1.1 * 550 * -0.1 + 220.0])
    assert np.array_equal(K, [[550.0, 0, 320.0], [0, 550.0, 240.0], [0, 0, 1]])
    for bad in ({'focal_scale': 1.2}, {'dcx': 21.0}, {'dcy': -25.0}):
        with pytest.raises(InvalidParameterError, match=next(iter(bad))):
            F.WrongIntrinsics(**bad)


def test_depth_holes_and_nans_fractions():
    """Zero blocks cover hole_fraction of the blocks; NaN share ~ nan_fraction of the rest."""
    depth = np.full((480, 640), 1.5, np.float32)
    f = F.DepthHoles(hole_fraction=0.25, hole_size=16, nan_fraction=0.1)
    out = F.apply_depth_faults(depth, 0.3, [f], seed=2)
    zeros = out == 0.0
    blocks = (out != 1.5).reshape(30, 16, 40, 16).all(axis=(1, 3))  # zero (or NaN over zero)
    assert blocks.sum() == round(0.25 * 1200)
    nan = np.isnan(out)
    n = out.size
    assert abs(nan.mean() - 0.1) < 3 * math.sqrt(0.1 * 0.9 / n)
    rest = ~zeros & ~nan
    assert np.all(out[rest] == 1.5)
    assert np.array_equal(out, F.apply_depth_faults(depth, 0.3, [f], seed=2), equal_nan=True)


def test_schedule_parsing_names_bad_entries():
    """Unknown type / field and out-of-range values raise naming them; ints become floats."""
    s = F.parse_schedule([{'type': 'pixel_noise', 'sigma': 5, 'start': 1},
                          {'type': 'occlusion', 'roi': [0, 0, 10, 10]}])
    assert isinstance(s[0], F.PixelNoise) and s[0].sigma == 5.0 and s[1].roi == (0, 0, 10, 10)
    assert 'pixel_noise' in s[0].describe()
    with pytest.raises(InvalidParameterError, match=r'sigma.*\(0, 5\]'):
        F.parse_schedule([{'type': 'pixel_noise', 'sigma': 6}])
    with pytest.raises(InvalidParameterError, match='unknown type'):
        F.parse_schedule([{'type': 'gremlins'}])
    with pytest.raises(InvalidParameterError, match='bogus'):
        F.parse_schedule([{'type': 'frame_drop', 'bogus': 1}])
    with pytest.raises(InvalidParameterError, match='probability'):
        F.parse_schedule([{'type': 'frame_drop', 'probability': 1.5}])
    with pytest.raises(InvalidParameterError, match='what'):
        F.Malformed(what='garbage')


def test_phantom_obstacle_and_extreme_twist_parameters():
    """Phantom obstacle coordinates are range-checked; extreme_twist targets /cmd_vel."""
    s = F.parse_schedule([{'type': 'phantom_obstacle', 'x': 0, 'y': 0.1},
                          {'type': 'malformed', 'what': 'extreme_twist'}])
    assert s[0].x == 0.0 and s[1].topic_name() == '/cmd_vel'
    with pytest.raises(InvalidParameterError, match=r"'x'.*\[-5, 5\] m"):
        F.PhantomObstacle(x=6.0)


def test_matrix_experiment_remaps_the_bridge_through_the_injector(tmp_path):
    """The overlay's remap: reaches the bridge's ROS arguments; the injector reads *_clean."""
    from humanoid_vs_ros.faults import load_schedule
    from humanoid_vs_ros.tools import fault_matrix
    from humanoid_vs_ros.tools.experiment import spec as experiment
    import yaml
    case = fault_matrix.CASES_BY_NAME['malformed_image']
    path = tmp_path / 'e.yaml'
    path.write_text(yaml.safe_dump(fault_matrix.build_experiment(case)))
    spec = experiment.load_experiment(path)
    nodes = {n.name: n for n in spec.nodes}
    args = nodes['sim_bridge'].remap_args()
    assert args[0::2] == ['-r'] * len(fault_matrix.BRIDGE_REMAP)
    assert set(args[1::2]) == {f'{a}:={b}' for a, b in fault_matrix.BRIDGE_REMAP.items()}
    assert '/camera/front/image_raw:=/camera/front/image_raw_clean' in args
    sched = load_schedule(nodes['fault_injector'].params['faults'])
    assert [f.what for f in sched] == ['wrong_encoding', 'size_mismatch']
    assert nodes['tracker'].params['upstream'] == ['fault_injector']
    bad = tmp_path / 'bad.yaml'
    data = fault_matrix.build_experiment(case)
    data['nodes']['sim_bridge']['remap'] = {'/a': 3}
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(InvalidParameterError, match='remap'):
        experiment.load_experiment(bad)
