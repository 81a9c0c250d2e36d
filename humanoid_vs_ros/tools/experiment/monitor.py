"""
The orchestrator's own rclpy node: progress, convergence, latency, and the zero ``/cmd_vel``.

It also publishes the run configuration as YAML on ``/experiment/config`` (recorded in the bag,
read by figures, metrics and replay).
"""

import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped
from humanoid_vs_ros.lockstep.barrier import ACK_TOPIC, CLOCK_TOPIC, EVENTS_TOPIC, LOCKSTEP_QOS
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.conversions import time_to_sec
import rclpy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, Header, String
import yaml

#: Node name of the monitor (a clock master waits for it on /clock).
MONITOR_NAME = 'hvs_experiment'


class Monitor:
    """The orchestrator's own rclpy node (module docstring)."""

    def __init__(self, context, settings: dict) -> None:
        """Create the node in ``context``; ``settings`` are the experiment's run settings."""
        self.tbg_t0 = None
        self.node = rclpy.create_node(MONITOR_NAME, context=context)
        self.settings = settings
        self.sim_time = None
        self.first_tick_wall = None
        self.e0 = None
        self.e_norm = None
        self.below_since = None
        self.converged_at = None
        self.cmd_pub = self.node.create_publisher(Twist, interfaces.CMD_VEL, 10)
        self.node.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, LOCKSTEP_QOS)
        self.node.create_subscription(Float64MultiArray, interfaces.TASK_ERROR, self._on_e, 10)
        self.node.create_subscription(DiagnosticStatus, interfaces.ARBITER_STATUS, self._on_arb,
                                      10)
        self.node.create_subscription(TwistStamped, interfaces.CAMERA_TWIST, self._on_twist,
                                      100)
        self._tick_wall: dict[int, float] = {}
        self.acks: dict[str, float] = {}
        self.node.create_subscription(Header, ACK_TOPIC, self._on_ack, LOCKSTEP_QOS)
        self.latencies: list[float] = []
        #: lockstep waits reported on /lockstep/events: [(node, t, waiting_for, waited_s,
        #: gave_up)]
        self.events: list[tuple] = []
        self.node.create_subscription(DiagnosticStatus, EVENTS_TOPIC, self._on_event,
                                      LOCKSTEP_QOS)
        self.last_tick_wall = None
        self.config_pub = self.node.create_publisher(String, interfaces.EXPERIMENT_CONFIG, 10)

    def _on_event(self, msg) -> None:
        v = {kv.key: kv.value for kv in msg.values}
        self.events.append((msg.name, float(v.get('t', 'nan')), v.get('waiting_for', ''),
                            float(v.get('waited_s', 'nan')), v.get('gave_up') == 'true'))

    def lockstep_summary(self) -> dict:
        """Return the lockstep waits of the run: stalls logged, waits given up, the longest."""
        gave = [e for e in self.events if e[4]]
        return {'stall_events': len(self.events) - len(gave), 'gave_up': len(gave),
                'longest_wait_s': max((e[3] for e in self.events), default=0.0),
                'deterministic': not gave,
                'by_node': {n: sum(1 for e in self.events if e[0] == n)
                            for n in sorted({e[0] for e in self.events})}}

    def _on_ack(self, msg) -> None:
        self.acks[msg.frame_id.lstrip('/')] = time_to_sec(msg.stamp)

    def _on_twist(self, msg) -> None:
        """Tick -> command latency: wall time from /clock t_k to the nu_c stamped t_k."""
        key = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        t_tick = self._tick_wall.pop(key, None)
        if t_tick is not None:
            self.latencies.append(time.monotonic() - t_tick)

    def _on_arb(self, msg) -> None:
        law = {kv.key: kv.value for kv in msg.values}.get('law')
        if self.tbg_t0 is None and law and law != 'stopped':
            self.tbg_t0 = self.sim_time

    def publish_config(self, config: dict) -> None:
        """Publish the run configuration as YAML on /experiment/config (recorded in the bag)."""
        self.config_pub.publish(String(data=yaml.safe_dump(config, sort_keys=False)))

    def _on_clock(self, msg) -> None:
        self.sim_time = time_to_sec(msg.clock)
        self._tick_wall[msg.clock.sec * 1_000_000_000 + msg.clock.nanosec] = time.monotonic()
        if len(self._tick_wall) > 1000:
            for k in sorted(self._tick_wall)[:500]:
                del self._tick_wall[k]
        self.last_tick_wall = time.monotonic()
        if self.first_tick_wall is None:
            self.first_tick_wall = self.last_tick_wall

    def _on_e(self, msg) -> None:
        if not len(msg.data):
            self.e_norm, self.below_since = None, None
            return
        n = float(sum(x * x for x in msg.data) ** 0.5)
        if n != n:  # NaN
            return
        self.e_norm = n
        if self.e0 is None:
            self.e0 = n
        hold = self.settings['convergence_hold']
        if self.e0 > 0 and n <= self.settings['convergence_ratio'] * self.e0:
            if self.below_since is None:
                self.below_since = self.sim_time
            elif (hold > 0 and self.sim_time is not None
                  and self.sim_time - self.below_since >= hold):
                self.converged_at = self.converged_at or self.sim_time
        else:
            self.below_since = None

    def stop_robot(self) -> None:
        """Publish a zero /cmd_vel."""
        self.cmd_pub.publish(Twist())
