"""/wpg/status of the walking generator node: a failed re-plan is reported, then the latch."""

from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.nodes.walking_generator import wpg_status
from humanoid_vs_ros.walking import WalkingPatternGenerator


def _values(msg: DiagnosticStatus) -> dict:
    return {kv.key: kv.value for kv in msg.values}


def test_status_reports_each_failed_replan_then_the_latch():
    gen = WalkingPatternGenerator()
    for _ in range(200):
        gen.step((0.1, 0.0, 0.0))
    ok = wpg_status(gen, 'walking_generator')
    assert ok.level == DiagnosticStatus.OK and _values(ok)['consecutive_failures'] == '0'
    gen.mpc.qp.settings.max_iter = 1   # the real ProxSuite instance can no longer converge
    limit = gen.params.solver_failure_limit
    seen = []
    for _ in range(limit * gen.params.ticks_per_sample):
        gen.step((0.1, 0.0, 0.0))
        if gen.tick % gen.params.ticks_per_sample == 1:
            seen.append(wpg_status(gen, 'walking_generator'))
    levels = [m.level for m in seen]
    assert levels == [DiagnosticStatus.WARN] * (limit - 1) + [DiagnosticStatus.ERROR]
    first, last = _values(seen[0]), _values(seen[-1])
    assert first['status'] == 'solver_failed_stopping' and first['consecutive_failures'] == '1'
    assert 'ProxSuite failed' in first['reason'] and first['reference'] == '[0.0, 0.0, 0.0]'
    assert last['status'] == 'solver_failed_latched'
    assert (last['consecutive_failures'], last['solver_failure_limit']) == (str(limit),
                                                                            str(limit))
    assert 'stopped until reset()' in last['reason'] and last['recoveries'] == '0'
