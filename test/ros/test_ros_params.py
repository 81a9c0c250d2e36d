"""Parameters: YAML defaults parsed as data, descriptors, start-up validation."""

from pathlib import Path

from humanoid_vs_ros import config as params
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.nodes import arbiter, recorder, servo_controller
import pytest
import rclpy
from rclpy.parameter import Parameter
import rclpy.utilities
import yaml

CONFIG = Path(__file__).resolve().parents[2] / 'config'
NODE_SPECS = {'arbiter': arbiter.SPECS, 'servo_controller': servo_controller.SPECS,
              'recorder': recorder.SPECS}


@pytest.fixture
def context(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    yield ctx
    rclpy.utilities.try_shutdown(context=ctx)


@pytest.mark.parametrize('name', sorted(NODE_SPECS))
def test_yaml_keys_match_specs_and_defaults_validate(name):
    values = params.load_yaml_params(CONFIG / f'{name}.yaml', name)
    spec_names = {s.name for s in NODE_SPECS[name]}
    assert set(values) - {'use_sim_time'} == spec_names
    params.validate_params(NODE_SPECS[name], values, name)


@pytest.mark.parametrize('name', sorted(NODE_SPECS))
def test_every_yaml_parameter_has_a_comment_with_a_unit(name):
    # Independent of the loader: read the raw text; each key line carries '# ... [unit]'.
    text = (CONFIG / f'{name}.yaml').read_text()
    keys = {s.name for s in NODE_SPECS[name]} | {'use_sim_time'}
    for line in text.splitlines():
        key = line.strip().split(':')[0]
        if key in keys and line.startswith('    ') and not line.startswith('     '):
            comment = line.partition('#')[2] or text.split(line, 1)[0].splitlines()[-1]
            assert '[' in comment and ']' in comment, line


def test_yaml_is_parsed_as_data_not_evaluated(tmp_path):
    evil = tmp_path / 'evil.yaml'
    evil.write_text('n:\n  ros__parameters:\n    x: !!python/object/apply:os.system ["true"]\n')
    with pytest.raises(InvalidParameterError, match='not valid YAML'):
        params.load_yaml_params(evil, 'n')


def test_spec_validation_messages_name_parameter_and_range():
    spec = params.ParamSpec('gain', 'float', 'a gain', '1/s', low=0.0, high=10.0, low_open=True)
    assert spec.validate(3) == 3.0 and isinstance(spec.validate(3), float)
    for bad, why in ((0.0, 'below'), (11.0, 'above'), (float('nan'), 'not finite'),
                     ('x', 'number'), (True, 'number')):
        with pytest.raises(InvalidParameterError) as info:
            spec.validate(bad, 'node.')
        msg = str(info.value)
        assert "'node.gain'" in msg and '(0, 10] 1/s' in msg and why in msg
    choice = params.ParamSpec('mode', 'str', 'm', choices=('a', 'b'))
    with pytest.raises(InvalidParameterError, match=r"'mode'.*one of \['a', 'b'\]"):
        choice.validate('c')
    vec = params.ParamSpec('v', 'float_list', 'v', 'm', low=-1, high=1, length=3)
    with pytest.raises(InvalidParameterError, match='expected 3 values'):
        vec.validate([0.0, 0.0])
    with pytest.raises(InvalidParameterError, match='unknown parameter'):
        params.validate_params((spec,), {'gain': 1.0, 'gian': 2.0})


def test_node_declares_descriptors_with_units_and_ranges(context):
    node = arbiter.ArbiterNode(context=context, cli_args=[])
    try:
        desc = node.describe_parameter('security_distance')
        assert '[m]' in desc.description and desc.read_only
        assert '(0, 10] m' in desc.additional_constraints
        desc = node.describe_parameter('law')
        assert 'tbg' in desc.additional_constraints
        assert node.get_parameter('use_sim_time').value is True
        # YAML default reached the node (read independently from the file).
        raw = yaml.safe_load((CONFIG / 'arbiter.yaml').read_text())
        assert node.get_parameter('tbg_duration').value == raw['arbiter']['ros__parameters'][
            'tbg_duration']
    finally:
        node.destroy_node()


@pytest.mark.parametrize('override,needle', [
    ('security_distance:=-1.0', "'arbiter.security_distance'"),
    ('law:=fancy', "'arbiter.law'"),
    ('tbg_delta:=0.5', "'arbiter.tbg_delta'"),
    ('control_period:=abc', "'arbiter.control_period'"),
])
def test_invalid_override_fails_at_start_up_naming_the_parameter(context, override, needle):
    with pytest.raises(InvalidParameterError) as info:
        arbiter.ArbiterNode(context=context, cli_args=['--ros-args', '-p', override])
    assert needle in str(info.value) and 'valid range' in str(info.value)


def test_params_file_round_trip_keeps_float_types(context, tmp_path):
    f = tmp_path / 'p.yaml'
    params.dump_params_file(f, 'arbiter', {'max_linear': 0.05, 'law': 'exponential'})
    node = arbiter.ArbiterNode(context=context, cli_args=['--ros-args', '--params-file', str(f)])
    try:
        assert node.get_parameter('max_linear').value == 0.05
        assert node.get_parameter('law').value == 'exponential'
        assert node.get_parameter('max_linear').type_ == Parameter.Type.DOUBLE
    finally:
        node.destroy_node()


def test_the_node_parameter_files_are_generated_from_the_specs_and_parse_to_their_defaults():
    from humanoid_vs_ros.tools import node_params
    from humanoid_vs_ros.tools.experiment.spec import REGISTRY
    import importlib
    assert node_params.main(['--check']) == 0, 'run python -m humanoid_vs_ros.tools.node_params'
    for entry, (module, _, _) in REGISTRY.items():
        values = yaml.safe_load((CONFIG / f'{entry}.yaml').read_text())[entry]['ros__parameters']
        specs = importlib.import_module(module).SPECS
        assert {k: v for k, v in values.items() if k != 'use_sim_time'} == params.defaults(specs)
