# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Held-frame counting of the arbiter status on regular and multi-rate tick streams."""

from fractions import Fraction

from humanoid_vs_ros.analysis.metrics import hold_metrics
from humanoid_vs_ros.bags.reader import RunRecord, Series
import numpy as np
import pytest


def _status_record(ticks, frame_stamps, stop_after=None):
    """
    Return the /vs/arbiter_status an arbiter emits: at each tick the age of the newest frame.

    ``ticks`` and ``frame_stamps`` are exact fractions of a second (a frame is usable from its
    own stamp on); ``stop_after``: the law is ``stopped`` from that time.
    """
    frames = sorted(frame_stamps)
    t, ragged = [], []
    for tick in ticks:
        seen = [f for f in frames if f <= tick]
        if not seen:
            continue
        age = float(tick - seen[-1])
        law = 'stopped' if stop_after is not None and tick >= stop_after else 'ibvs'
        t.append(float(tick))
        ragged.append({'law': law, 'task_age': f'{age:.6g}', 'held': str(age > 0.25).lower()})
    st = Series(t=np.array(t), data=np.zeros((len(t), 0)), ragged=ragged)
    return RunRecord(series={'/vs/arbiter_status': st}, config={})


def _grid(period, end):
    n = int(end / period)
    return [k * period for k in range(n + 1)]


CAMERA = Fraction(1, 12)
DROPPED = {7, 8, 20, 41, 42, 43, 77}     # camera frame indices that never arrive


@pytest.mark.parametrize('timing', ['every_tick', 'multi_rate'])
def test_held_frames_count_the_dropped_frames(timing):
    camera = _grid(CAMERA, Fraction(10))
    if timing == 'every_tick':
        # 100 Hz ticks; a frame is seen at the first tick at or after its stamp.
        ticks = _grid(Fraction(1, 100), Fraction(10))
    else:
        # ticks at the camera frames and the 10 Hz re-plans (the two grids meet every 0.5 s)
        ticks = sorted(set(camera) | set(_grid(Fraction(1, 10), Fraction(10))))
    frames = [f for k, f in enumerate(camera) if k not in DROPPED]
    if timing == 'every_tick':
        # the frame is used from the first 100 Hz tick at or after its stamp: that tick's stamp
        frames = [min(t for t in ticks if t >= f) for f in frames]
    m = hold_metrics(_status_record(ticks, frames))
    assert m['held_frames'] == len(DROPPED)
    assert m['tbg_restarts'] == 0 and m['stopped_ticks'] == 0


def test_no_drop_no_held_frame_on_multi_rate_ticks():
    camera = _grid(CAMERA, Fraction(10))
    ticks = sorted(set(camera) | set(_grid(Fraction(1, 10), Fraction(10))))
    assert hold_metrics(_status_record(ticks, camera))['held_frames'] == 0


def test_frames_missing_while_stopped_are_not_held():
    camera = _grid(CAMERA, Fraction(10))
    ticks = sorted(set(camera) | set(_grid(Fraction(1, 10), Fraction(10))))
    # the law stops at 5 s; frames after it are missing, but nothing was commanded from them
    frames = [f for f in camera if f < 5 or f > 8]
    m = hold_metrics(_status_record(ticks, frames, stop_after=Fraction(5)))
    assert m['held_frames'] == 0 and m['stopped_ticks'] > 0


def test_retimes_and_restarts_are_told_apart_and_tf_is_the_published_one():
    """t0 moving while the robot walks is a re-timing; after a stop it is a restart."""
    rows = []
    for k in range(60):
        law = 'stopped' if 30 <= k < 35 else 'visual'
        t0, tf = (0.0, 39.0) if k < 20 else ((2.0, 41.5) if k < 30 else (3.5, 43.0))
        rows.append({'law': law, 'task_age': '0', 'held': 'false', 'tbg_t0': f'{t0:.9g}',
                     'tbg_tf': f'{tf:.9g}'} if law != 'stopped' else
                    {'law': law, 'task_age': 'nan', 'held': 'false', 'tbg_t0': 'nan',
                     'tbg_tf': 'nan'})
    st = Series(t=0.1 * np.arange(60), data=np.zeros((60, 0)), ragged=rows)
    m = hold_metrics(RunRecord(series={'/vs/arbiter_status': st}, config={}))
    assert m['tbg_retimes'] == 1 and m['tbg_restarts'] == 1
    assert m['tbg_tf_first_s'] == 39.0 and m['tbg_tf_final_s'] == 43.0
    assert m['tbg_tf_kept'] is False
