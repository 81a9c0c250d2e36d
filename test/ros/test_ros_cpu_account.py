"""
The CPU account of ``hvs-bench loop --account``: what it wraps, reports and tabulates.

No timing is checked (timings belong in the benchmark): the callbacks a node has are the ones
wrapped and counted, a disabled account changes nothing, and the table's per-simulated-second
figures are the report's seconds divided by the simulated time, with the executor the main
thread minus the callbacks.
"""

import json

from humanoid_vs_ros.ros import cpu_account
from humanoid_vs_ros.tools.bench.loop import account_table, read_accounts
import pytest
import rclpy
from rclpy.experimental import EventsExecutor
import rclpy.utilities
from std_msgs.msg import String


def test_callbacks_are_wrapped_counted_and_reported(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('acc', context=ctx)
    got = []
    node.create_subscription(String, '/acc', lambda m: got.append(m.data), 10)
    fired = []
    node.create_timer(0.01, lambda: fired.append(1))
    off = cpu_account.CpuAccount(False)
    off.instrument(node)
    original = [s.callback for s in node.subscriptions]
    acc = cpu_account.CpuAccount(True)
    acc.instrument(node)
    assert [s.callback for s in node.subscriptions] != original
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    pub = node.create_publisher(String, '/acc', 10)
    try:
        i = 0
        while len(got) < 5 or not fired:      # both kinds of callback ran (no time limit)
            pub.publish(String(data=str(i)))
            ex.spin_once(timeout_sec=0.02)
            i += 1
        with acc.step('work'):
            sum(range(10000))
        acc.tick(1.5)
        report = acc.report()
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.utilities.try_shutdown(context=ctx)
    assert got and report['calls']['sub /acc'] == len(got)
    assert any(k.startswith('timer ') for k in report['calls'])
    assert set(report['steps']) == {'work'} and report['ticks'] == 1 and report['sim_s'] == 1.5
    assert report['main_s'] >= sum(report['callbacks'].values()) >= 0.0
    assert 'dds' in report['threads_s']
    with off.step('x'):
        pass
    assert off.steps == {} and off.timed('y')(len) is len


def test_the_table_is_per_simulated_second_and_the_executor_the_rest(tmp_path):
    acc = {'main_s': 2.0, 'callbacks': {'sub /a': 0.5, 'timer f': 0.25}, 'calls': {},
           'steps': {'tick': 0.4}, 'threads_s': {'dds': 0.3}, 'ticks': 48, 'sim_s': 4.0}
    (tmp_path / 'n.log').write_text('[INFO] x\n' + cpu_account.PREFIX + json.dumps(acc) + '\n')
    accounts = read_accounts(tmp_path)
    assert accounts == {'n': acc}
    rows = account_table(accounts, 4.0)['n']
    assert rows['main thread'] == pytest.approx(500.0)
    assert rows['sub /a'] == pytest.approx(125.0) and rows['. tick'] == pytest.approx(100.0)
    assert rows['executor'] == pytest.approx(1e3 * (2.0 - 0.75) / 4.0)
    assert rows['dds threads'] == pytest.approx(75.0)
