"""
The closed loop of Fig. 2 on a real rclpy graph, lockstep, one process per node.

Sim bridge, walking generator, tracker, servo controller, arbiter and recorder, each in its own
process (hvs-experiment).

Checks against independent computations: the ground-truth distance to the goal read back from
the bag with rosbags (not from metrics.json), the robot's height (no fall), the bag's topic list
and types, and two runs of the same configuration compared field by field (determinism).
"""

import json
import math
from pathlib import Path

from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.tools.experiment import orchestrator
from humanoid_vs_ros.tools.experiment import spec as hx
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

SHORT = 's51_ibvs_eye_in_hand_short'
DURATION = 3.0  # sim seconds of each test run

#: The topics an eye-in-hand run without obstacles must record, with their types.
RUN_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/camera/front/image_raw': 'sensor_msgs/msg/Image',
    '/camera/front/camera_info': 'sensor_msgs/msg/CameraInfo',
    '/camera/depth/image_raw': 'sensor_msgs/msg/Image',
    '/vs/task_error': 'std_msgs/msg/Float64MultiArray',
    '/vs/camera_twist': 'geometry_msgs/msg/TwistStamped',
    '/cmd_vel': 'geometry_msgs/msg/Twist',
    '/wpg/com': 'geometry_msgs/msg/PointStamped',
    '/wpg/zmp': 'geometry_msgs/msg/PointStamped',
    '/wpg/footsteps': 'nav_msgs/msg/Path',
    '/wpg/support_foot': 'geometry_msgs/msg/PointStamped',
    '/cop': 'geometry_msgs/msg/PointStamped',
    '/ground_truth/odom': 'nav_msgs/msg/Odometry',
    '/ground_truth/target': 'geometry_msgs/msg/PoseStamped',
    '/joint_states': 'sensor_msgs/msg/JointState',
}
#: metrics that depend on wall-clock timing, not on the simulated run; and the first recorded
#: ||e||, which depends on whether the recorder's subscription matched the servo's publisher
#: before t = 0 (discovery timing; the control itself is compared below, sample by sample).
TIMING_KEYS = {'wall_time_s', 'real_time_factor', 'tick_to_command_latency_ms',
               'initial_task_error_norm', 'task_error_initial', 'convergence_time_s',
               'convergence_time_2pct_s',
               'cmd_vel_count',  # includes the orchestrator's wall-timed zero commands at the end
               'cpu_s_per_sim_s', 'load_average', 'lockstep'}  # CPU, load, wall waits


@pytest.fixture(scope='module')
def isolated():
    res = isolate_this_process()
    yield
    res.release()


def _run(out: Path) -> dict:
    spec = hx.load_experiment(hx.resolve(SHORT))
    spec.settings['duration'] = DURATION
    code = orchestrator.Orchestrator(spec, out, quiet=True).run()
    metrics = json.loads((out / 'metrics.json').read_text())
    assert code == orchestrator.EXIT_OK, metrics
    return metrics


@pytest.fixture(scope='module')
def two_runs(isolated, tmp_path_factory):
    base = tmp_path_factory.mktemp('loop')
    return [(base / n, _run(base / n)) for n in ('a', 'b')]


def _read(bag: Path, topics) -> dict:
    out = {t: [] for t in topics}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _, raw in reader.messages(connections=conns):
            out[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return out


def test_short_lockstep_run_walks_toward_the_goal_without_falling(two_runs):
    """Ground truth from the bag: the distance to the goal decreases, the torso stays up."""
    out, _ = two_runs[0]
    msgs = _read(out / 'bag', ['/ground_truth/odom/batch', '/ground_truth/target'])
    # every tick's ground truth, in the batches (MultiDOFJointTrajectory, one point per tick)
    odom = np.array([[p.transforms[0].translation.x, p.transforms[0].translation.y,
                      p.transforms[0].translation.z]
                     for m in msgs['/ground_truth/odom/batch'] for p in m.points])
    goal = msgs['/ground_truth/target'][-1].pose.position
    d = np.hypot(odom[:, 0] - goal.x, odom[:, 1] - goal.y)
    assert len(odom) >= 0.9 * DURATION / 0.01
    assert d[-1] < d[0] - 0.05, (d[0], d[-1])
    # standing torso height ~0.31 m: a fall brings it below 0.2 m
    assert odom[:, 2].min() > 0.25


def test_bag_is_readable_and_holds_the_run_topics(two_runs):
    """Every run topic is in the bag with its standard type and at least one message."""
    out, _ = two_runs[0]
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = dict.fromkeys(types, 0)
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)  # every message decodes
            counts[conn.topic] += 1
    for topic, msgtype in RUN_TOPICS.items():
        assert types.get(topic) == msgtype, (topic, types.get(topic))
        assert counts[topic] > 0, topic
    # 12 Hz head camera on the tick grid: floor(12 * T) + 1 frames in [0, T] (the recorder may
    # stop before the very last one arrives)
    n_frames = math.floor(12 * DURATION) + 1
    assert n_frames - 1 <= counts['/camera/front/image_raw'] <= n_frames
    info = _read(out / 'bag', ['/camera/front/camera_info'])['/camera/front/camera_info'][0]
    # K of a pinhole with NAO's 47.6 deg vertical FOV at 480 rows: fy = 240 / tan(23.8 deg)
    assert info.k[4] == pytest.approx(240 / math.tan(math.radians(47.6 / 2)), rel=1e-4)


def test_two_lockstep_runs_give_identical_metrics(two_runs):
    """Same configuration twice: identical metrics and bit-identical ground-truth trajectories."""
    (out_a, m_a), (out_b, m_b) = two_runs
    strip = ('status', 'reason', 'node_failures', 'restarts', 'experiment')
    a = {k: v for k, v in m_a.items() if k not in TIMING_KEYS and k not in strip}
    b = {k: v for k, v in m_b.items() if k not in TIMING_KEYS and k not in strip}
    assert a == b
    assert a['final_position_error_m'] is not None

    def traj(out):
        msgs = _read(out / 'bag', ['/ground_truth/odom/batch'])['/ground_truth/odom/batch']
        return np.array([[m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                          + p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec,
                          p.transforms[0].translation.x, p.transforms[0].translation.y]
                         for m in msgs for p in m.points])

    ta, tb = traj(out_a), traj(out_b)
    assert ta.shape == tb.shape
    assert np.array_equal(ta, tb)

    def twists(out):
        msgs = _read(out / 'bag', ['/vs/camera_twist'])['/vs/camera_twist']
        return np.array([[m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                          m.twist.linear.x, m.twist.linear.y, m.twist.angular.z]
                         for m in msgs])

    # the arbiter's output, stamped with its tick: identical sample by sample
    wa, wb = twists(out_a), twists(out_b)
    n = min(len(wa), len(wb))
    # the arbiter runs at the walking generator's 10 Hz re-plans and the 12 Hz frames
    assert n >= 0.9 * DURATION * 20
    assert np.array_equal(wa[:n], wb[:n])


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_scene_torso_marker_is_the_ground_truth_torso_and_the_scene_is_deterministic(two_runs):
    """/vs/scene: the torso box = /ground_truth/odom composed with its geom offset, every frame."""
    import mujoco
    from humanoid_vs_ros.sim.simulator import RobotSim
    sim = RobotSim('poster')
    g = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, 'torso')
    T_geom = np.eye(4)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, sim.model.geom_quat[g])
    T_geom[:3, :3], T_geom[:3, 3] = R.reshape(3, 3), sim.model.geom_pos[g]
    sim.close()
    scenes = []
    for out, _ in two_runs:
        msgs = _read(out / 'bag', ['/vs/scene', '/ground_truth/odom/batch'])
        # every tick's ground truth (the batches; /ground_truth/odom itself is decimated)
        odom = {round(_stamp(m) + p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec, 6):
                p.transforms[0] for m in msgs['/ground_truth/odom/batch'] for p in m.points}
        torso = [(round(_stamp(k), 6), k) for m in msgs['/vs/scene'] for k in m.markers
                 if k.ns == 'robot' and k.id == 3 * g]
        assert len(torso) >= 12 * DURATION - 1                   # the camera rate
        for t, k in torso:
            p, q = odom[t].translation, odom[t].rotation
            T = np.eye(4)
            Rq = np.zeros(9)
            mujoco.mju_quat2Mat(Rq, np.array([q.w, q.x, q.y, q.z]))
            T[:3, :3], T[:3, 3] = Rq.reshape(3, 3), [p.x, p.y, p.z]
            want = (T @ T_geom)[:3, 3]
            got = k.pose.position
            np.testing.assert_allclose([got.x, got.y, got.z], want, atol=1e-6)
        namespaces = {k.ns for m in msgs['/vs/scene'] for k in m.markers}
        assert {'robot', 'world', 'goal', 'com_trail', 'zmp_trail', 'footsteps'} <= namespaces
        scenes.append([(k.ns, k.id, k.pose.position.x, k.pose.position.y, len(k.points))
                       for m in msgs['/vs/scene'] for k in m.markers if k.ns != 'footsteps'])
    n = min(len(s) for s in scenes)
    assert n > 0 and scenes[0][:n] == scenes[1][:n]


def test_overlay_one_per_camera_image_with_the_tracked_points(two_runs):
    """/vs/overlay: one per image (the last ones may be cut by the stop), same image pixels."""
    overlays = []
    # an image's overlay is drawn one frame after its result, published perception_latency
    # frames after the image: the last 1 + latency images of a run may have none
    latency = hx.load_experiment(hx.resolve(SHORT)).settings['perception_latency']
    for out, _ in two_runs:
        msgs = _read(out / 'bag', ['/vs/overlay', '/camera/front/image_raw'])
        cams = {round(_stamp(m), 6) for m in msgs['/camera/front/image_raw']}
        ovl = msgs['/vs/overlay']
        assert len(cams) - 1 - latency <= len(ovl) <= len(cams)
        assert {round(_stamp(m), 6) for m in ovl} <= cams
        assert all(m.encoding == 'rgb8' and (m.width, m.height) == (640, 480) for m in ovl)
        overlays.append(ovl)
    # below the status bar the overlay is the tracker's own output: identical in both runs
    for a, b in zip(*overlays):
        pa = np.frombuffer(bytes(a.data), np.uint8).reshape(480, 640, 3)[24:]
        pb = np.frombuffer(bytes(b.data), np.uint8).reshape(480, 640, 3)[24:]
        assert np.array_equal(pa, pb)
