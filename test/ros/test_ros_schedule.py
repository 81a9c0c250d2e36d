"""
The multi-rate lockstep schedule: who is due when, against exact rational arithmetic.

:class:`~humanoid_vs_ros.lockstep.schedule.TickSchedule` (frame n of a rate is due at the first
tick at or after ``phase + n / rate``) and the experiment's table
(:func:`~humanoid_vs_ros.lockstep.schedule.resolve_schedules`). The expected instants
are computed independently with :class:`fractions.Fraction` (no floating point, no tolerance).
"""

from fractions import Fraction
import math

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.lockstep.schedule import parse_schedule, TickSchedule
from humanoid_vs_ros.lockstep.schedule import resolve_schedules
import pytest

TICK = Fraction(1, 100)   # s
TICK_NS = 10_000_000


def exact_instants(rate, phase, t_end) -> set[int]:
    """Ticks (ns) of frame n at the first tick >= phase + n / rate, up to t_end (s)."""
    rate, phase = Fraction(rate), Fraction(phase)
    out, n = set(), 0
    while phase + n / rate <= t_end:
        k = math.ceil((phase + n / rate) / TICK)
        out.add(int(k * TICK * 10**9))
        n += 1
    return out


def due_set(schedule: TickSchedule, t_end_s: float) -> set[int]:
    return {k * TICK_NS for k in range(int(round(t_end_s / 0.01)) + 1)
            if schedule.due(k * TICK_NS)}


@pytest.mark.parametrize('rate,phase', [(10, 0), (12, 0), (2, 0), (12, Fraction(1, 20)),
                                        (7, Fraction(3, 100))])
def test_one_rate_is_due_at_the_first_tick_of_every_frame(rate, phase):
    s = TickSchedule(TICK_NS, [(float(rate), float(phase))])
    assert due_set(s, 3.0) == exact_instants(rate, phase, 3)


def test_an_image_and_a_replan_at_the_same_instant_make_one_instant():
    """Re-plan at 10 Hz and 12 Hz frames: 0.5 s is frame 6 and re-plan 5 at once."""
    s = parse_schedule('10,12', TICK_NS)
    expected = exact_instants(10, 0, 2) | exact_instants(12, 0, 2)
    got = due_set(s, 2.0)
    assert got == expected
    both = exact_instants(10, 0, 2) & exact_instants(12, 0, 2)
    assert {0, 500_000_000, 1_000_000_000} <= both   # common instants are counted once
    assert len(got) == len(exact_instants(10, 0, 2)) + len(exact_instants(12, 0, 2)) - len(both)


def test_next_and_latest_due_walk_the_same_instants():
    s = parse_schedule('12@0.05', TICK_NS)
    instants = sorted(exact_instants(12, Fraction(1, 20), 2))
    for a, b in zip(instants, instants[1:]):
        assert s.next_due(a) == b
        assert s.latest_due(b - 1) == a
    assert s.latest_due(instants[0] - 1) is None
    assert parse_schedule('*', TICK_NS).next_due(40_000_000) == 50_000_000


def test_bad_schedules_fail_naming_the_item():
    with pytest.raises(InvalidParameterError, match="'x@1'"):
        parse_schedule('10,x@1', TICK_NS)
    with pytest.raises(InvalidParameterError, match='rate'):
        TickSchedule(TICK_NS, [(-1.0, 0.0)])
    with pytest.raises(InvalidParameterError, match='servo.tick_on'):
        resolve_schedules({'servo': ['twelve']}, {})


def test_experiment_table_follows_cameras_nodes_and_the_command_source():
    """The §5.1 graph: tracker on the head camera, servo and arbiter with their upstreams."""
    table = resolve_schedules(
        {'tracker': ['camera:front'], 'servo_controller': ['node:tracker'],
         'arbiter': ['node:servo_controller'], 'walking_generator': ['10'],
         'obstacle_detector': ['camera:depth'], 'recorderless': ['node:absent']},
        {'front': 12.0, 'depth': 2.0, 'fixed': 0.0},
        command_sources={'walking_generator': 'arbiter'})
    assert table['tracker'] == '12'
    assert table['servo_controller'] == '12'
    # the arbiter computes the command of every re-plan at the re-plan instant
    assert table['arbiter'] == '10,12'
    assert table['walking_generator'] == '10'
    assert table['obstacle_detector'] == '2'
    assert table['recorderless'] == '*'   # nothing left: every tick
