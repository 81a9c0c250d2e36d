# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Bag reading, metrics and figures on a real rosbag2 written with analytic signals."""

import math

from humanoid_vs_ros.analysis.figures import comparison_figures, run_figures
from humanoid_vs_ros.analysis.metrics import compute_metrics
from humanoid_vs_ros.bags.reader import load_bag, run_config
from humanoid_vs_ros.core import tbg
import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys import get_typestore, Stores
from scipy.optimize import brentq
import yaml

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
P = tbg.TBGParams(t0=0.0, tf=10.0, delta=0.001, lambda0=0.01)
CONFIG = {'tbg': {'t0': 0.0, 'tf': 10.0, 'delta': 0.001, 'lambda0': 0.01},
          'security_distance': 0.5, 'depth_hfov': 1.0,
          'obstacles': [{'name': 'tube', 'position': [0.6, 0.3, 0.0], 'radius': 0.05}]}


def _bag_time(t_sim):
    """Wall-clock bag timestamps running at a varying rate (lockstep is not real time)."""
    return 1000.0 + 0.3 * t_sim + 0.01 * np.sin(t_sim)


def _header(t):
    sec = int(math.floor(t))
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id='world')


def _quat(yaw):
    return T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                             w=math.cos(yaw / 2))


def _vec(x, y, z):
    return T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)


def _point(x, y, z):
    return T['geometry_msgs/msg/Point'](x=x, y=y, z=z)


def write_bag(path):
    """Write 12 s of analytic signals; return the ground truth used."""
    dt = 0.01
    ts_sim = np.arange(0, 12.0 + 1e-9, dt)
    e0 = np.array([0.4, -0.2, 0.1, 0.05, 0.0, -0.1])
    with Writer(path, version=9) as w:
        def conn(topic, typ):
            return w.add_connection(topic, typ, typestore=TS)
        c = {name: conn(name, typ) for name, typ in (
            ('/clock', 'rosgraph_msgs/msg/Clock'), ('/cmd_vel', 'geometry_msgs/msg/Twist'),
            ('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
            ('/ground_truth/target', 'geometry_msgs/msg/PoseStamped'),
            ('/vs/task_error', 'std_msgs/msg/Float64MultiArray'),
            ('/cop', 'geometry_msgs/msg/PointStamped'),
            ('/wpg/zmp', 'geometry_msgs/msg/PointStamped'),
            ('/wpg/support_foot', 'geometry_msgs/msg/PointStamped'),
            ('/experiment/config', 'std_msgs/msg/String'))}

        def put(topic, msg, t_sim):
            typ = c[topic].msgtype
            w.write(c[topic], int(_bag_time(t_sim) * 1e9), TS.serialize_cdr(msg, typ))

        put('/experiment/config', T['std_msgs/msg/String'](data=yaml.safe_dump(CONFIG)), 0.0)
        for t in ts_sim:
            hdr = _header(t)
            put('/clock', T['rosgraph_msgs/msg/Clock'](clock=hdr.stamp), t)
            vx = 0.1 if t < 5.0 else 0.05
            put('/cmd_vel', T['geometry_msgs/msg/Twist'](linear=_vec(vx, 0.0, 0.0),
                                                         angular=_vec(0.0, 0.0, 0.02)), t)
            pose = T['geometry_msgs/msg/Pose'](position=_point(0.1 * t, 0.02 * t, 0.3),
                                               orientation=_quat(0.02 * t))
            odom = T['nav_msgs/msg/Odometry'](
                header=hdr, child_frame_id='base',
                pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
                twist=T['geometry_msgs/msg/TwistWithCovariance'](
                    twist=T['geometry_msgs/msg/Twist'](linear=_vec(0.1, 0.02, 0.0),
                                                       angular=_vec(0.0, 0.0, 0.02)),
                    covariance=np.zeros(36)))
            put('/ground_truth/odom', odom, t)
            put('/ground_truth/target', T['geometry_msgs/msg/PoseStamped'](
                header=hdr, pose=T['geometry_msgs/msg/Pose'](position=_point(1.0, 0.0, 0.3),
                                                             orientation=_quat(0.0))), t)
            e = tbg.closed_form_error(t, e0, P)
            put('/vs/task_error', T['std_msgs/msg/Float64MultiArray'](
                layout=T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
                data=np.asarray(e, dtype=np.float64)), t)
            # planned ZMP switching feet every 0.5 s (0.1 m apart), measured CoP 3 cm off it
            zmp_y = 0.02 * t + (0.05 if int(t / 0.5) % 2 else -0.05)
            cop_off = 0.03 * math.sin(2 * math.pi * t / 0.5)
            put('/cop', T['geometry_msgs/msg/PointStamped'](
                header=hdr, point=_point(0.1 * t + cop_off, zmp_y, 0.0)), t)
            put('/wpg/zmp', T['geometry_msgs/msg/PointStamped'](
                header=hdr, point=_point(0.1 * t, zmp_y, 0.0)), t)
            # planned support centre: the mid-point of the feet, 0.05 m from the ZMP laterally
            put('/wpg/support_foot', T['geometry_msgs/msg/PointStamped'](
                header=hdr, point=_point(0.1 * t, 0.02 * t, 0.0)), t)
    return ts_sim, e0


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'run'
    ts_sim, e0 = write_bag(path)
    return path, ts_sim, e0


def test_run_config_is_the_last_config_message(tmp_path):
    """The orchestrator publishes its configuration at the start and again at the end."""
    first, last = {'duration': 45.0, 'status': 'running'}, {**CONFIG, 'status': 'finished'}
    path = tmp_path / 'two'
    with Writer(path, version=9) as w:
        cfg = w.add_connection('/experiment/config', 'std_msgs/msg/String', typestore=TS)
        clock = w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=TS)
        for k, data in enumerate((first, last)):
            w.write(cfg, 10 ** 9 * (k * 5 + 1), TS.serialize_cdr(
                T['std_msgs/msg/String'](data=yaml.safe_dump(data)), 'std_msgs/msg/String'))
        for k in range(10):
            w.write(clock, 10 ** 9 * k, TS.serialize_cdr(
                T['rosgraph_msgs/msg/Clock'](clock=_header(float(k)).stamp),
                'rosgraph_msgs/msg/Clock'))
    assert run_config(path) == last == load_bag(path).config
    none = tmp_path / 'none'
    with Writer(none, version=9) as w:
        clock = w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=TS)
        w.write(clock, 0, TS.serialize_cdr(T['rosgraph_msgs/msg/Clock'](clock=_header(0.0).stamp),
                                           'rosgraph_msgs/msg/Clock'))
    assert run_config(none) == {} == load_bag(none).config


def test_a_type_the_record_does_not_keep_is_not_even_decoded(tmp_path):
    """Markers, camera infos and acks are skipped unread: bytes no decoder accepts pass."""
    path = tmp_path / 'skip'
    with Writer(path, version=9) as w:
        scene = w.add_connection('/vs/scene', 'visualization_msgs/msg/MarkerArray',
                                 typestore=TS)
        info = w.add_connection('/camera/front/camera_info', 'sensor_msgs/msg/CameraInfo',
                                typestore=TS)
        cmd = w.add_connection('/cmd_vel', 'geometry_msgs/msg/Twist', typestore=TS)
        clock = w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=TS)
        for k in range(5):
            t = 10 ** 8 * k
            w.write(clock, t, TS.serialize_cdr(T['rosgraph_msgs/msg/Clock'](
                clock=_header(0.1 * k).stamp), 'rosgraph_msgs/msg/Clock'))
            w.write(scene, t, b'\x00\x01\x00\x00\xff\xff\xff\x7f')   # a 2 GB array, then nothing
            w.write(info, t, b'\x00\x01\x00\x00')
            w.write(cmd, t, TS.serialize_cdr(T['geometry_msgs/msg/Twist'](
                linear=_vec(0.1 * k, 0.0, 0.0), angular=_vec(0.0, 0.0, 0.0)),
                'geometry_msgs/msg/Twist'))
    with pytest.raises(Exception):
        TS.deserialize_cdr(b'\x00\x01\x00\x00\xff\xff\xff\x7f',
                           'visualization_msgs/msg/MarkerArray')
    rec = load_bag(path)
    assert sorted(rec.series) == ['/clock', '/cmd_vel']
    assert rec.get('/cmd_vel').data[:, 0] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert load_bag(path, ['/vs/scene']).series.keys() == {'/clock'}


def test_bag_is_loaded_on_the_simulation_clock(bag):
    path, ts_sim, _ = bag
    rec = load_bag(path)
    assert rec.config == CONFIG
    cmd = rec.get('/cmd_vel')
    # /cmd_vel has no header: its times are those of the latest /clock recorded before it.
    np.testing.assert_allclose(cmd.t, ts_sim, atol=1e-6)
    np.testing.assert_allclose(rec.get('/ground_truth/odom').data[:, 3], 0.02 * ts_sim, atol=1e-9)
    with pytest.raises(KeyError, match='recorded'):
        rec.get('/nope')


def test_metrics_match_the_analytic_signals(bag):
    path, ts_sim, e0 = bag
    m = compute_metrics(load_bag(path), wall_time_s=6.0)
    t_end = ts_sim[-1]
    expected = math.hypot(0.1 * t_end - 1.0, 0.02 * t_end)
    assert m['final_position_error_m'] == pytest.approx(expected, abs=1e-9)
    assert m['final_yaw_error_rad'] == pytest.approx(0.02 * t_end, abs=1e-9)
    # 2 % settling time from the closed form (31), solved independently with brentq.
    t_settle = brentq(lambda t: float(tbg.closed_form_error(t, 1.0, P)) - 0.02, 0.1, 10.0)
    assert m['convergence_time_2pct_s'] == pytest.approx(t_settle, abs=0.011)
    assert m['tbg_tf_s'] == 10.0 and m['security_distance_m'] == 0.5
    d = np.hypot(0.1 * ts_sim - 0.6, 0.02 * ts_sim - 0.3)
    assert m['min_obstacle_distance_m'] == pytest.approx(d.min(), abs=1e-9)
    assert m['max_cmd_vel_jump'] == pytest.approx(0.05, abs=1e-9)
    # CoP against the planned ZMP: the 3 cm sine, not the foot-to-foot transfers
    assert m['peak_cop_zmp_deviation_m'] == pytest.approx(0.03, abs=1e-3)
    assert m['rms_cop_zmp_deviation_m'] == pytest.approx(0.03 / math.sqrt(2), abs=1e-3)
    # against the support centre: the 5 cm lateral offset and the 3 cm sine in quadrature
    assert m['peak_cop_excursion_m'] == pytest.approx(math.hypot(0.03, 0.05), abs=1e-3)
    assert m['fell'] is False
    assert m['real_time_factor'] == pytest.approx(t_end / 6.0)


def test_figures_are_written(bag, tmp_path):
    path, _, _ = bag
    rec = load_bag(path)
    files = run_figures(rec, tmp_path)
    names = {f.name for f in files}
    assert {'fig05_tbg.png', 'fig06_task_error.png', 'fig09_cmd_vel.png', 'fig10_cop_frontal.png',
            'fig11_cop_lateral.png', 'fig12_path.png'} <= names
    files += comparison_figures([('a', rec), ('b', rec)], tmp_path)
    for f in files:
        assert f.stat().st_size > 5000


def test_tilt_is_read_from_the_quaternion_and_a_tipped_base_counts_as_a_fall(tmp_path):
    """Base pitched about y by a known angle (height unchanged): tilt column = that angle."""
    pitch = np.radians([0.0, 10.0, 30.0, 50.0, 70.0])
    with Writer(tmp_path / 'b', version=8) as w:
        c = w.add_connection('/ground_truth/odom', 'nav_msgs/msg/Odometry', typestore=TS)
        for k, th in enumerate(pitch):
            t = 0.1 * k
            q = T['geometry_msgs/msg/Quaternion'](
                x=0.0, y=math.sin(th / 2), z=0.0, w=math.cos(th / 2))
            pose = T['geometry_msgs/msg/Pose'](position=_point(0.0, 0.0, 0.3), orientation=q)
            odom = T['nav_msgs/msg/Odometry'](
                header=_header(t), child_frame_id='base',
                pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose,
                                                               covariance=np.zeros(36)),
                twist=T['geometry_msgs/msg/TwistWithCovariance'](
                    twist=T['geometry_msgs/msg/Twist'](linear=_vec(0, 0, 0),
                                                       angular=_vec(0, 0, 0)),
                    covariance=np.zeros(36)))
            w.write(c, int((1.0 + t) * 1e9), TS.serialize_cdr(odom, c.msgtype))
    rec = load_bag(tmp_path / 'b')
    np.testing.assert_allclose(rec.get('/ground_truth/odom').data[:, 7], pitch, atol=1e-9)
    assert compute_metrics(rec)['fell'] is True         # 50 and 70 degrees > 45
    odom = rec.get('/ground_truth/odom')
    odom.t, odom.data = odom.t[:3], odom.data[:3]
    assert compute_metrics(rec)['fell'] is False        # at most 30 degrees, height kept


def test_position_convergence_time_is_the_ground_truth_2pct_time():
    """Robot closing on the target as e^-t (a lateral wobble of the same decay): 2 % at ln 50."""
    from humanoid_vs_ros.bags.reader import RunRecord, Series
    t = np.arange(0.0, 8.0, 0.001)
    r = np.exp(-t)
    ang = 0.3 * np.sin(5 * t)
    odom = np.zeros((len(t), 8))
    odom[:, 0] = 1.0 - r * np.cos(ang)
    odom[:, 1] = r * np.sin(ang)
    odom[:, 2] = 0.3
    target = Series(t=np.array([0.0]), data=np.array([[1.0, 0.0, 0.3, 0.0]]))
    rec = RunRecord(series={'/ground_truth/odom': Series(t=t, data=odom),
                            '/ground_truth/target': target}, config={})
    m = compute_metrics(rec)
    assert m['position_convergence_time_2pct_s'] == pytest.approx(math.log(50.0), abs=2e-3)
    assert m['final_position_error_m'] == pytest.approx(math.exp(-t[-1]), rel=1e-6)


def test_a_status_is_placed_at_its_own_stamp_not_at_the_clock_recorded_before_it(tmp_path):
    """A status received after the next /clock keeps its tick; an unstamped one takes the clock."""
    with Writer(tmp_path / 'b', version=9) as w:
        clock = w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=TS)
        status = w.add_connection('/vs/arbiter_status', 'diagnostic_msgs/msg/DiagnosticStatus',
                                  typestore=TS)
        other = w.add_connection('/wpg/status', 'diagnostic_msgs/msg/DiagnosticStatus',
                                 typestore=TS)

        def diag(values):
            return T['diagnostic_msgs/msg/DiagnosticStatus'](
                level=0, name='n', message='', hardware_id='',
                values=[T['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in values])

        for i, (t_clock, t_status) in enumerate(((2.0, 2.0), (2.1, None), (2.17, 2.1))):
            ns = int((10 + i) * 1e9)
            w.write(clock, ns, TS.serialize_cdr(T['rosgraph_msgs/msg/Clock'](
                clock=_header(t_clock).stamp), 'rosgraph_msgs/msg/Clock'))
            if t_status is not None:   # recorded after the /clock of t_clock
                w.write(status, ns + 1000, TS.serialize_cdr(
                    diag([('stamp', f'{t_status:.9f}'), ('law', 'visual')]),
                    'diagnostic_msgs/msg/DiagnosticStatus'))
            w.write(other, ns + 2000, TS.serialize_cdr(
                diag([('state', 'ok')]), 'diagnostic_msgs/msg/DiagnosticStatus'))
    rec = load_bag(tmp_path / 'b')
    assert rec.get('/vs/arbiter_status').t.tolist() == [2.0, 2.1]
    assert rec.get('/vs/arbiter_status').ragged[1]['law'] == 'visual'
    assert rec.get('/wpg/status').t.tolist() == [2.0, 2.1, 2.17]
