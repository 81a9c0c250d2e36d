"""The Foxglove layout of resource/: every panel configured, every topic and field recorded."""

import json
from pathlib import Path
import re

from humanoid_vs_ros.bags.writer import parse_topic
from humanoid_vs_ros.nodes.recorder import DEFAULT_TOPICS
from rosbags.typesys import get_typestore, Stores

LAYOUT = Path(__file__).resolve().parents[2] / 'resource' / 'foxglove_layout.json'


def _panels(tree) -> list:
    if isinstance(tree, str):
        return [tree]
    return _panels(tree['first']) + _panels(tree['second'])


def _field_type(ts, msgtype: str, path: list) -> str:
    """Follow ``path`` (field names, ``name[i]`` for an element) through the definitions."""
    for name in path:
        kind, detail = dict(ts.fielddefs[msgtype][1])[name.split('[')[0]]
        if '[' in name:                      # array or sequence: (element, size)
            assert int(kind) in (3, 4), name
            kind, detail = detail[0]
        msgtype = detail if int(kind) == 2 else detail[0]    # 2: a message, 1: a base type
    return msgtype


def test_the_layout_shows_recorded_topics_and_fields_only():
    layout = json.loads(LAYOUT.read_text())
    panels = _panels(layout['layout'])
    assert sorted(panels) == sorted(layout['configById'])
    kinds = {p.split('!')[0] for p in panels}
    assert {'3D', 'Image', 'Plot'} <= kinds
    recorded = dict(parse_topic(t) for t in DEFAULT_TOPICS)
    cfg = layout['configById']
    assert set(cfg['3D!scene']['topics']) == {'/vs/scene'} and cfg['3D!scene']['followTf'] == \
        'world'
    assert cfg['Image!overlay']['imageMode']['imageTopic'] in recorded
    ts = get_typestore(Stores.ROS2_JAZZY)
    paths = [p['value'] for k, c in cfg.items() if k.startswith('Plot') for p in c['paths']]
    assert {'/cmd_vel.linear.x', '/vs/task_error.data[0]'} <= set(paths)
    for value in paths:
        topic, *fields = re.split(r'\.', value)
        assert topic in recorded, value
        leaf = _field_type(ts, recorded[topic], fields)
        assert leaf in ('float64', 'float32'), (value, leaf)
