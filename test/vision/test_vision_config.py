# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""config/vision.yaml: ROS 2 layout, every parameter commented, mirrors the dataclass defaults."""

import re

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.vision.config import default_config_path, load_vision_config, VisionConfig
import pytest
import yaml


def test_yaml_mirrors_defaults():
    """Loading the file gives exactly the dataclass defaults, and covers every field."""
    cfg = load_vision_config()
    assert cfg == VisionConfig()
    doc = yaml.safe_load(default_config_path().read_text())
    for node in ('feature_tracker', 'obstacle_detector'):
        assert 'ros__parameters' in doc[node]
    groups = {**doc['feature_tracker']['ros__parameters'],
              **doc['obstacle_detector']['ros__parameters']}
    for name in ('tracker', 'dot_pattern', 'depth', 'memory', 'eye_to_hand'):
        fields = set(getattr(cfg, name).__dataclass_fields__)
        assert set(groups[name]) == fields, name


def test_every_parameter_has_a_comment():
    """Each leaf parameter line carries a '#' comment with a description and unit."""
    for line in default_config_path().read_text().splitlines():
        if re.match(r'^\s{6,}\w+:\s*\S', line):
            assert '#' in line and len(line.split('#', 1)[1].strip()) > 10, line


def test_unknown_and_invalid_parameters(tmp_path):
    """A typo or an out-of-range value is an error naming the parameter."""
    p = tmp_path / 'v.yaml'
    p.write_text('feature_tracker:\n  ros__parameters:\n    tracker:\n      ratoi: 0.7\n')
    with pytest.raises(InvalidParameterError, match='ratoi'):
        load_vision_config(p)
    p.write_text('obstacle_detector:\n  ros__parameters:\n    depth:\n      cell_m: -1.0\n')
    with pytest.raises(InvalidParameterError, match='cell_m'):
        load_vision_config(p)
    p.write_text('feature_tracker:\n  ros__parameters:\n    tracker:\n      min_inliers: 60\n')
    assert load_vision_config(p).tracker.min_inliers == 60
