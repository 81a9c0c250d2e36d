"""
The graph's interfaces: topic names, QoS profiles, frames and array layouts (standard types only).

Matrices travel on ``std_msgs/Float64MultiArray`` with a labelled layout (see
:mod:`humanoid_vs_ros.ros.conversions`); the labels below name the quantity and are checked on
reception. Every node and tool takes these names from here. :func:`message_class` turns a
``pkg/msg/Type`` name into its rclpy message class (the recorder, the replay).
"""

import importlib

from humanoid_vs_ros.errors import InvalidParameterError
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# --- topics -------------------------------------------------------------------------------
CMD_VEL = '/cmd_vel'
JOINT_TARGETS = '/joint_targets'
#: the walking generator's joint targets up to its next re-plan (trajectory_msgs/JointTrajectory)
JOINT_TRAJECTORY = '/joint_trajectory'
TARGET_IMAGE = '/vs/target_image'
HOMOGRAPHY = '/vs/homography'
CORRESPONDENCES = '/vs/correspondences'
TRACKER_STATUS = '/vs/tracker_status'
TASK = '/vs/task'
TASK_ERROR = '/vs/task_error'
INTERACTION_MATRIX = '/vs/interaction_matrix'
SERVO_STATUS = '/vs/status'
#: eye-in-hand: the robot base in the target view's base frame (PoseStamped), from the homography
BASE_POSE = '/vs/base_pose'
CAMERA_TWIST = '/vs/camera_twist'
ARBITER_STATUS = '/vs/arbiter_status'
TBG = '/vs/tbg'
OBSTACLE = '/obstacle'
OBSTACLE_STATUS = '/obstacle/status'
#: the 3-D scene (visualization_msgs/MarkerArray, frame world; sim/scene_markers.py namespaces)
SCENE = '/vs/scene'
#: the servo overlay (sensor_msgs/Image rgb8, one per processed camera image)
OVERLAY = '/vs/overlay'
#: the frame of every scene marker
SCENE_FRAME = 'world'
#: frame of BASE_POSE: the robot base where the target image was taken (the goal)
TARGET_BASE_FRAME = 'target_base'
EXPERIMENT_CONFIG = '/experiment/config'
#: suffix of the batched form of a high-rate topic: every sample since the previous batch
BATCH_SUFFIX = '/batch'


def batch_topic(topic: str) -> str:
    """Return the batched topic of ``topic`` (e.g. ``/cop`` -> ``/cop/batch``)."""
    return topic + BATCH_SUFFIX


#: The high-rate topics that have a batched form, and the batch's message type.
BATCHED = {
    '/joint_states': 'trajectory_msgs/msg/JointTrajectory',
    '/cop': 'nav_msgs/msg/Path',
    '/fsr': 'std_msgs/msg/Float64MultiArray',
    '/ground_truth/odom': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/wpg/com': 'nav_msgs/msg/Path',
    '/wpg/zmp': 'nav_msgs/msg/Path',
    '/wpg/support_foot': 'nav_msgs/msg/Path',
    '/odom': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
}


#: Camera streams of the sim bridge: key -> (image topic, camera_info topic, optical frame).
CAMERAS = {
    'front': ('/camera/front/image_raw', '/camera/front/camera_info', 'camera_front_optical'),
    'depth': ('/camera/depth/image_raw', '/camera/depth/camera_info', 'camera_depth_optical'),
    'fixed': ('/fixed_camera/image_raw', '/fixed_camera/camera_info', 'fixed_camera_optical'),
}
#: Optical frame of each camera stream (the frame_id of its images).
FRAMES = {key: frame for key, (_, _, frame) in CAMERAS.items()}

# --- array layouts (label of the first dimension) -----------------------------------------
#: tracker homography G (3, 3), p_cur ~ G p_ref in pixels
HOMOGRAPHY_LABEL = 'G_cur_from_ref_px'
#: /vs/task (13, 6): row 0 e, rows 1-6 L_hat, rows 7-12 M; or (17, 6) with the IBVS geometry
#: (core.prediction.IbvsGeometry) below: rows 13-15 [H | n/d | m* | 0] (columns 0-2 H (3, 3),
#: column 3 n/d (1/m), column 4 m* = [x, y, 1], column 5 reserved 0), row 16 the walking-projection
#: weights (all 0: the law gets e itself)
TASK_LABEL = 'task_e_Lhat_M'
#: rows of /vs/task without and with the IBVS geometry
TASK_ROWS = 13
TASK_ROWS_GEOMETRY = 17
#: /vs/task_error (6,)
ERROR_LABEL = 'e'
#: /vs/interaction_matrix (6, 6)
L_LABEL = 'L_hat'
#: /vs/correspondences (N, 4): u_target, v_target, u_current, v_current (px)
CORRESPONDENCES_LABEL = 'uv_ref_uv_cur_px'
#: /vs/tbg (4,): h, dh/dt, lambda_v, h_t of eqs. (22), (23), (40)
TBG_LABEL = 'tbg'
#: /fsr (8,): left then right foot, N
FSR_LABEL = 'fsr_N'

# --- QoS ----------------------------------------------------------------------------------
#: The target image: published once, kept for late subscribers.
TARGET_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The recorder's subscriptions: reliable and deep, so bursts are not dropped.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


def message_class(msgtype: str):
    """Return the rclpy message class of ``'pkg/msg/Type'`` (raise if not importable)."""
    pkg, _, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise InvalidParameterError(f'message type {msgtype!r} is not installed') from None
