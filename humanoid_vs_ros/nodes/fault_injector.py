"""
Fault injector node (hvs-fault-injector): corrupts the sim bridge's sensor streams.

It sits between the sim bridge and perception, and plays a foreign publisher of malformed
messages.

The experiment remaps the bridge's ``/camera/front/image_raw``, ``/camera/front/camera_info`` and
``/camera/depth/image_raw`` to ``*_clean`` (``remap:`` key of the experiment YAML); this node
subscribes to those and republishes on the original names with the faults of its ``faults``
schedule (a YAML list parsed as data by :func:`humanoid_vs_ros.faults.load_schedule`)
applied by the pure functions of :mod:`humanoid_vs_ros.faults`. It is a lockstep
participant: frames received for tick ``t_k`` are republished in its tick ``t_k`` (delayed frames
at the first tick at or after ``stamp + delay``, with their original stamp) before it acknowledges,
so a tracker with ``upstream: [fault_injector]`` sees them in the same tick. ``malformed`` faults
publish, on every tick while active, an image with a wrong encoding or a data size that does not
match height * step, or a /cmd_vel Twist with NaN. One warning line names each fault when it starts
and one info line when it ends. ``phantom_obstacle`` publishes an obstacle point on ``/obstacle``
(robot frame) every tick while active.
"""

from geometry_msgs.msg import PointStamped, Twist
from humanoid_vs_ros import faults
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.lockstep.ticker import make_ticker
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

SPECS = (
    ParamSpec('faults', 'str', 'fault schedule: YAML list of {type: ..., start: s, duration: s, '
              '...} (humanoid_vs_ros.faults)', default='[]'),
    ParamSpec('seed', 'int', 'seed of the random faults (noise, drops, holes, jitter)', low=0,
              high=2 ** 31 - 1, default=0),
    ParamSpec('image_in', 'str', 'clean head-camera image from the bridge',
              default=interfaces.CAMERAS['front'][0] + '_clean'),
    ParamSpec('image_out', 'str', 'faulty head-camera image for perception',
              default=interfaces.CAMERAS['front'][0]),
    ParamSpec('info_in', 'str', 'clean head-camera CameraInfo',
              default=interfaces.CAMERAS['front'][1] + '_clean'),
    ParamSpec('info_out', 'str', 'CameraInfo with the intrinsics faults',
              default=interfaces.CAMERAS['front'][1]),
    ParamSpec('depth_in', 'str', 'clean depth image (32FC1, m)',
              default=interfaces.CAMERAS['depth'][0] + '_clean'),
    ParamSpec('depth_out', 'str', 'depth image with holes and NaNs',
              default=interfaces.CAMERAS['depth'][0]),
)


class FaultInjectorNode(Node):
    """See module docstring."""

    def __init__(self, *, context=None, name: str = 'fault_injector', cli_args=None) -> None:
        """Declare parameters, parse the schedule, wire the topics."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS)
        self.schedule = faults.load_schedule(p['faults'])
        self.seed = p['seed']
        self._queue: list[tuple[float, object, object]] = []
        self._pub_img = self.create_publisher(Image, p['image_out'], 5)
        self._pub_info = self.create_publisher(CameraInfo, p['info_out'], 5)
        self._pub_depth = self.create_publisher(Image, p['depth_out'], 5)
        self.create_subscription(Image, p['image_in'], self._on_image, 5)
        self.create_subscription(CameraInfo, p['info_in'], self._on_info, 5)
        self.create_subscription(Image, p['depth_in'], self._on_depth, 5)
        self._foreign = {}
        for f in self.schedule:
            if isinstance(f, faults.Malformed) and f.topic_name() not in self._foreign:
                kind = Twist if f.what.endswith('_twist') else Image
                self._foreign[f.topic_name()] = self.create_publisher(kind, f.topic_name(), 10)
        self._pub_obstacle = None
        if any(isinstance(f, faults.PhantomObstacle) for f in self.schedule):
            self._pub_obstacle = self.create_publisher(PointStamped, interfaces.OBSTACLE, 10)
        self._started: set[int] = set()
        self._ended: set[int] = set()
        self.published = {'image': 0, 'dropped': 0, 'info': 0, 'depth': 0, 'malformed': 0}
        self._last_image: Image | None = None
        self.ticker = make_ticker(self, self.on_tick, 'clock', 0.0, deliver=[
            self._pub_img, self._pub_info, self._pub_depth] + list(self._foreign.values()))
        self.get_logger().info(f'fault schedule: {len(self.schedule)} fault(s): '
                               + '; '.join(f.describe() for f in self.schedule))

    # --- inputs ---------------------------------------------------------------------------

    def _on_image(self, msg: Image) -> None:
        t = msgs.time_to_sec(msg.header.stamp)
        self._last_image = msg
        try:
            img = msgs.image_to_numpy(msg)
        except InvalidInputError as exc:
            self.get_logger().error(f'clean image rejected: {exc}')
            return
        out = faults.apply_image_faults(img, t, self.schedule, self.seed)
        if out is None:
            self.published['dropped'] += 1
            return
        new = msgs.numpy_to_image(out, msg.encoding, t, msg.header.frame_id)
        new.header = msg.header
        self._enqueue(t, self._pub_img, new)

    def _on_info(self, msg: CameraInfo) -> None:
        t = msgs.time_to_sec(msg.header.stamp)
        try:
            K = msgs.camera_info_k(msg)
        except InvalidInputError as exc:
            self.get_logger().error(f'clean CameraInfo rejected: {exc}')
            return
        K2 = faults.apply_camera_info_faults(K, t, self.schedule)
        if not np.array_equal(K, K2):
            k = [float(v) for v in K2.ravel()]
            msg.k = k
            p = list(msg.p)
            if len(p) == 12:
                p[0], p[1], p[2], p[5], p[6] = k[0], k[1], k[2], k[4], k[5]
                msg.p = p
        self._enqueue(t, self._pub_info, msg, delayed=False)

    def _on_depth(self, msg: Image) -> None:
        t = msgs.time_to_sec(msg.header.stamp)
        if msg.encoding != '32FC1':
            self._enqueue(t, self._pub_depth, msg, delayed=False)
            return
        try:
            depth = msgs.image_to_numpy(msg, '32FC1')
        except InvalidInputError as exc:
            self.get_logger().error(f'clean depth image rejected: {exc}')
            return
        out = faults.apply_depth_faults(depth, t, self.schedule, self.seed)
        new = msgs.numpy_to_image(out.astype(np.float32), '32FC1', t, msg.header.frame_id)
        new.header = msg.header
        self._enqueue(t, self._pub_depth, new, delayed=False)

    def _enqueue(self, t: float, pub, msg, delayed: bool = True) -> None:
        release = t + (faults.frame_delay(t, self.schedule, self.seed) if delayed else 0.0)
        self._queue.append((release, pub, msg))

    # --- tick -----------------------------------------------------------------------------

    def _announce(self, t: float) -> None:
        for i, f in enumerate(self.schedule):
            if i not in self._started and f.active(t):
                self._started.add(i)
                self.get_logger().warning(f'FAULT START t={t:.3f} s: {f.describe()}')
            elif i in self._started and i not in self._ended and not f.active(t):
                self._ended.add(i)
                self.get_logger().info(f'fault end t={t:.3f} s: {f.kind}')

    def on_tick(self, t: float) -> None:
        """Publish the frames due at ``t`` and this tick's malformed messages."""
        self._announce(t)
        due = [q for q in self._queue if q[0] <= t + 1e-9]
        self._queue = [q for q in self._queue if q[0] > t + 1e-9]
        for _, pub, msg in due:
            pub.publish(msg)
            self.published['image' if pub is self._pub_img else
                           'info' if pub is self._pub_info else 'depth'] += 1
        for f in self.schedule:
            if isinstance(f, faults.Malformed) and f.active(t):
                self._foreign[f.topic_name()].publish(self._malformed(f, t))
                self.published['malformed'] += 1
            elif isinstance(f, faults.PhantomObstacle) and f.active(t):
                self._pub_obstacle.publish(msgs.numpy_to_point_stamped([f.x, f.y, 0.0], t,
                                                                       'base_link'))

    def _malformed(self, f: faults.Malformed, t: float):
        """Return the malformed message of ``f`` at ``t``."""
        if f.what == 'nan_twist':
            msg = Twist()
            msg.linear.x = float('nan')
            msg.angular.z = float('nan')
            return msg
        if f.what == 'extreme_twist':
            msg = Twist()
            msg.linear.x = 5.0
            msg.angular.z = 5.0
            return msg
        src = self._last_image
        w, h = (src.width, src.height) if src is not None else (640, 480)
        msg = Image(header=msgs.header(t, 'camera_front_optical'), width=w, height=h,
                    is_bigendian=0)
        if f.what == 'wrong_encoding':
            msg.encoding, msg.step = 'bgr16', w * 6
            msg.data = bytes(h * w * 6)
        else:  # size_mismatch
            msg.encoding, msg.step = 'rgb8', w * 3
            msg.data = bytes((h // 2) * w * 3)
        return msg

    def on_shutdown(self) -> None:
        """Log what was published."""
        self.get_logger().info(f'fault injector published {self.published}')


NODE = FaultInjectorNode


def main(argv=None) -> int:
    """Console script ``hvs-fault-injector``."""
    return run_node(FaultInjectorNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
