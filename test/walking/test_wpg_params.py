"""config/wpg.yaml and WPGParams: defaults mirrored, every parameter documented, validation."""

from dataclasses import fields
from pathlib import Path
import re

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.walking import load_wpg_params, WPGParams
from humanoid_vs_ros.walking.params import params_from_dict
import pytest
import yaml

NAO = load_profile('nao')

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'wpg.yaml'


def test_yaml_and_profile_mirror_dataclass_defaults():
    """wpg.yaml and the default profile's walking values together are the dataclass defaults."""
    doc = yaml.safe_load(CONFIG.read_text())
    values = doc['walking_generator']['ros__parameters']
    robot = NAO.walking_params()
    defaults = {f.name: f.default for f in fields(WPGParams)}
    assert not set(values) & set(robot), 'a parameter declared in both places'
    assert set(values) | set(robot) == set(defaults)
    for name, value in {**values, **robot}.items():
        assert value == pytest.approx(defaults[name]), name
    assert load_wpg_params(CONFIG) == WPGParams()
    assert load_wpg_params(CONFIG, profile=NAO) == WPGParams()


def test_file_value_overrides_the_profile(tmp_path):
    ok = tmp_path / 'ok.yaml'
    ok.write_text('walking_generator:\n  ros__parameters:\n    com_height: 0.25\n')
    p = load_wpg_params(ok, profile=NAO)
    assert p.com_height == 0.25 and p.step_turn_max == NAO.walking['step_turn_max']


def test_every_parameter_has_a_comment_with_unit():
    for line in CONFIG.read_text().splitlines():
        m = re.match(r'^\s{4}(\w+):\s*(\S+)\s*(#.*)?$', line)
        if m:
            comment = m.group(3) or ''
            assert len(comment) > 10, f'{m.group(1)} undocumented'
            assert ',' in comment, f'{m.group(1)} comment lacks a unit'


def test_default_robot_defaults():
    p = WPGParams()
    assert p.foot_outline == NAO.foot_outline_left
    assert p.com_height == NAO.walking['com_height']
    for name in ('step_forward_min', 'step_forward_max', 'step_lateral_min', 'step_lateral_max',
                 'step_turn_max', 'foot_spacing', 'single_support', 'double_support'):
        assert getattr(p, name) == NAO.walking[name], name
    assert p.control_period <= 0.01 and p.horizon == 16 and p.n_footsteps == 2


@pytest.mark.parametrize('name, value', [
    ('control_period', 0.0), ('sampling_period', 0.105), ('horizon', 1), ('horizon', 16.0),
    ('single_support', 0.55), ('zmp_margin', 0.05), ('foot_spacing', 0.2),
    ('step_lateral_max', 0.05), ('freeze_time', 0.5), ('alpha', -1.0), ('gamma', float('nan')),
    ('velocity_window', 2.0), ('capability_factor', 1.5), ('qp_max_iter', 0),
    ('qp_duality_gap', 0.0), ('qp_mu_in', -1e-6), ('qp_rho', float('inf')),
    ('qp_preconditioner', 1),
])
def test_invalid_values_name_the_parameter(name, value):
    with pytest.raises(InvalidParameterError, match=name):
        WPGParams(**{name: value})


def test_loader_rejects_unknown_and_malformed(tmp_path):
    with pytest.raises(InvalidParameterError, match='unknown'):
        params_from_dict({'horizon': 16, 'speed': 1.0})
    bad = tmp_path / 'bad.yaml'
    bad.write_text('other_node:\n  ros__parameters: {}\n')
    with pytest.raises(InvalidParameterError, match='walking_generator'):
        load_wpg_params(bad)
    ok = tmp_path / 'ok.yaml'
    ok.write_text('walking_generator:\n  ros__parameters:\n    horizon: 15\n    alpha: 1\n')
    p = load_wpg_params(ok)
    assert p.horizon == 15 and p.alpha == 1.0
