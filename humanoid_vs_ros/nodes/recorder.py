"""
Recorder node (``hvs-recorder``): the run's topics into a crash-safe rosbag2 (MCAP or sqlite3).

Subscribes to a list of ``/name:package/msg/Type`` topics with raw (serialized CDR)
subscriptions, so nothing is deserialized on the hot path, stamps each message with the node
clock (simulation time with ``use_sim_time``) and writes it with
:class:`~humanoid_vs_ros.bags.writer.CrashSafeBagWriter`; publishes
``diagnostic_msgs/DiagnosticStatus`` on ``/recorder/status`` (values ``received`` and
``flushed``) every ``status_period`` seconds.

A write that fails (a full disk: :class:`~humanoid_vs_ros.bags.files.BagWriteError`
names the file system) stops the node: one error line, then ``[FATAL]`` and exit code 3
(:class:`~humanoid_vs_ros.ros.runner.NodeFailure`); the bag keeps every message up to the last
flush.
"""

import time

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from humanoid_vs_ros.bags.files import BagWriteError, COMPRESSIONS, STORAGES
from humanoid_vs_ros.bags.writer import CrashSafeBagWriter, parse_topic
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.interfaces import message_class, RECORD_QOS
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import NodeFailure, run_node
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

STATUS_TOPIC = '/recorder/status'
#: The topics every run records (absent ones are fine).
DEFAULT_TOPICS = (
    '/clock:rosgraph_msgs/msg/Clock',
    '/camera/front/image_raw:sensor_msgs/msg/Image',
    '/camera/front/camera_info:sensor_msgs/msg/CameraInfo',
    '/camera/depth/image_raw:sensor_msgs/msg/Image',
    '/fixed_camera/image_raw:sensor_msgs/msg/Image',
    '/fixed_camera/camera_info:sensor_msgs/msg/CameraInfo',
    '/vs/homography:std_msgs/msg/Float64MultiArray',
    '/vs/task_error:std_msgs/msg/Float64MultiArray',
    '/vs/interaction_matrix:std_msgs/msg/Float64MultiArray',
    '/vs/twist_transform:std_msgs/msg/Float64MultiArray',
    '/vs/camera_twist:geometry_msgs/msg/TwistStamped',
    '/vs/status:diagnostic_msgs/msg/DiagnosticStatus',
    '/vs/task:std_msgs/msg/Float64MultiArray',
    '/vs/arbiter_status:diagnostic_msgs/msg/DiagnosticStatus',
    '/vs/tbg:std_msgs/msg/Float64MultiArray',
    '/arbiter/twist_in:geometry_msgs/msg/TwistStamped',
    '/cmd_vel:geometry_msgs/msg/Twist',
    '/obstacle:geometry_msgs/msg/PointStamped',
    '/wpg/com:geometry_msgs/msg/PointStamped',
    '/wpg/zmp:geometry_msgs/msg/PointStamped',
    '/wpg/footsteps:nav_msgs/msg/Path',
    '/cop:geometry_msgs/msg/PointStamped',
    '/ground_truth/odom:nav_msgs/msg/Odometry',
    '/ground_truth/target:geometry_msgs/msg/PoseStamped',
    '/lockstep/ack:std_msgs/msg/Header',
    '/experiment/config:std_msgs/msg/String',
    '/wpg/support_foot:geometry_msgs/msg/PointStamped',
    '/ground_truth/obstacles:geometry_msgs/msg/PoseArray',
    '/lockstep/events:diagnostic_msgs/msg/DiagnosticStatus',
    '/vs/scene:visualization_msgs/msg/MarkerArray',
    '/vs/overlay:sensor_msgs/msg/Image',
) + tuple(f'{interfaces.batch_topic(t)}:{m}' for t, m in interfaces.BATCHED.items()
          if t in ('/cop', '/ground_truth/odom', '/wpg/com', '/wpg/zmp', '/wpg/support_foot'))

SPECS = (
    ParamSpec('topics', 'str_list', 'topics to record, each "/name:package/msg/Type"',
              default=list(DEFAULT_TOPICS)),
    ParamSpec('out', 'str', 'bag directory to create (must not exist; empty: ./bag_<time>)',
              'path', default=''),
    ParamSpec('storage', 'str', "rosbag2 storage: mcap (Jazzy's default, opened by Foxglove) | "
              'sqlite3', choices=STORAGES, default='mcap'),
    ParamSpec('compression', 'str', 'MCAP chunk compression (zstd: level 1)',
              choices=COMPRESSIONS, default='zstd'),
    ParamSpec('flush_period', 'float', 'wall-clock period of commits to disk', 's',
              low=0.01, high=60.0, default=0.5),
    ParamSpec('status_period', 'float', 'wall-clock period of /recorder/status (received, '
              'flushed)', 's', low=0.01, high=60.0, default=1.0),
)


class RecorderNode(Node):
    """Raw-subscription recorder writing a crash-safe rosbag2 (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'recorder', cli_args=None) -> None:
        """Declare parameters, open the bag, subscribe to every topic."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        p = setup_node_params(self, SPECS)
        topics = [parse_topic(t) for t in p['topics']]
        if not topics:
            raise InvalidParameterError(f'parameter {name + ".topics"!r} is empty; '
                                        'list at least one "/name:package/msg/Type"')
        out = p['out'] or f'bag_{time.strftime("%Y%m%d_%H%M%S")}'
        classes = {t: message_class(m) for t, m in topics}
        self.bag = CrashSafeBagWriter(out, topics, p['storage'], p['compression'])
        # /clock last: clock masters wait for the recorder on /clock, so by then every other
        # subscription of the recorder exists.
        order = sorted(topics, key=lambda tm: tm[0] == '/clock')
        self._subs = [
            self.create_subscription(classes[t], t, self._make_cb(t), RECORD_QOS, raw=True)
            for t, _ in order]
        self._status = self.create_publisher(DiagnosticStatus, STATUS_TOPIC, 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(p['flush_period'], self._flush, clock=steady)
        self._status_timer = self.create_timer(p['status_period'], self._publish_status,
                                               clock=steady)
        self.get_logger().info(f'recording {len(topics)} topics to {self.bag.path}')

    def _make_cb(self, topic: str):
        def cb(data: bytes) -> None:
            try:
                self.bag.write(topic, self.get_clock().now().nanoseconds, data)
            except BagWriteError as exc:
                self._fail(exc)
        return cb

    def _flush(self) -> None:
        try:
            self.bag.flush()
        except BagWriteError as exc:
            self._fail(exc)

    def _fail(self, exc: BagWriteError) -> None:
        """Stop recording: the bag keeps the last flush (module docstring)."""
        self._timer.cancel()
        raise NodeFailure(f'recording stopped: {exc.strerror} ({self.bag.flushed} of '
                          f'{self.bag.received} messages received are in the bag)') from None

    def _publish_status(self) -> None:
        self._status.publish(DiagnosticStatus(
            level=DiagnosticStatus.OK, name=self.get_name(), message=str(self.bag.path),
            hardware_id=f'rosbag2 {self.bag.storage}',
            values=[KeyValue(key='received', value=str(self.bag.received)),
                    KeyValue(key='flushed', value=str(self.bag.flushed))]))

    def on_shutdown(self) -> None:
        """Close the bag (called on Ctrl-C / SIGTERM and by the orchestrator)."""
        failed = self.bag.failed
        try:
            self.bag.close()
        except BagWriteError as exc:
            raise NodeFailure(f'closing the bag: {exc.strerror}') from None
        if failed is None:
            self.get_logger().info(f'bag closed: {self.bag.path} ({self.bag.received} '
                                   'messages)')


NODE = RecorderNode


def main(argv=None) -> int:
    """Console script ``hvs-recorder``."""
    return run_node(RecorderNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
