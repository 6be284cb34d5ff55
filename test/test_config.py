"""The typed configuration: the shipped YAML loads, and every kind of bad value is refused."""
import pytest
import yaml

from hexapod_hormone.core.config import (Config, field_specs, flatten_mapping, load_config, parse_schedule,
                                         write_params_file)
from hexapod_hormone.core.paths import share_file


def test_shipped_yaml_loads_and_equals_the_dataclass_defaults():
    assert load_config() == Config()


def test_shipped_yaml_lists_every_parameter_exactly_once():
    doc = yaml.safe_load(share_file('config', 'hexapod.yaml').read_text())
    keys = [key for section in doc.values() for key in flatten_mapping(section['ros__parameters'])]
    assert sorted(keys) == sorted([*field_specs(), 'use_sim_time'])


@pytest.mark.parametrize('key,value,message', [
    ('hormone.alpha', 1.5, r'hormone.alpha: 1.5 is out of range \[0.0, 1.0\]'),
    ('hormone.window', 1, r'hormone.window: 1 is out of range'),
    ('hormone.window', 'fifty', r"hormone.window: 'fifty' has type str, expected int"),
    ('hormone.gamma', float('nan'), r'hormone.gamma: nan is not a finite number'),
    ('mechanism', 'ahm2', r"mechanism: 'ahm2' is not one of ahm, iahm, tripod"),
    ('hormone.decay_convention', 'linear', r"not one of clearance, retention"),
    ('gui', 1, r'gui: 1 has type int, expected bool'),
    ('damage.schedule', '90:R9', r"unknown leg 'R9'"),
    ('damage.schedule', '90:R2;80:L3', r'must be finite, >= 0 and increasing'),
    ('damage.schedule', 'R2', r'is not of the form "T:LEGS"'),
    ('hormone.mi_min', 0.5, r'mi_min 0.5 must not exceed hormone.mi_max 0.19'),
    ('sim.servo_rate', 241.0, r'sim.servo_rate 241.0 x physics step 0.00416667 s = 1.00417: a motor cannot '
                              r'close more than its whole position error in one physics step \(at most 240 1/s'),
    ('sim.servo_rate', 0.0, r'sim.servo_rate: 0.0 is out of range'),
    ('no.such_key', 1, r"unknown config key 'no.such_key'"),
])
def test_bad_value_is_refused_with_a_message_naming_key_and_value(key, value, message):
    with pytest.raises(ValueError, match=message):
        Config().replace({key: value})


def test_integer_is_accepted_for_a_float_key():
    assert Config().replace({'hormone.alpha': 0}).hormone.alpha == 0.0


def test_unknown_key_in_a_yaml_file_is_refused(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('/**:\n  ros__parameters:\n    hormone:\n      alpah: 0.2\n')
    with pytest.raises(ValueError, match=r"unknown config key\(s\) hormone.alpah"):
        load_config(path)


def test_file_that_is_not_a_parameters_file_is_refused(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('mechanism: ahm\n')
    with pytest.raises(ValueError, match='expected a ROS parameters file'):
        load_config(path)


@pytest.mark.parametrize('text,kind', [('/**:\n  ros__parameters: [1, 2]\n', 'list'),
                                       ('/**:\n  ros__parameters: 5\n', 'int'),
                                       ('/**:\n  ros__parameters: {}\nhexapod_sim:\n  ros__parameters: x\n', 'str')])
def test_parameters_that_are_not_a_mapping_are_refused(tmp_path, text, kind):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=f'must be a mapping of keys to values, not {kind}'):
        load_config(path)


def test_a_ros2_param_dump_of_one_node_is_a_config_file(tmp_path):
    path = tmp_path / 'dump.yaml'
    path.write_text('/cpg_L1:\n  ros__parameters:\n    control_period: 0.1\n    hormone:\n      mi_gain: 0.2\n'
                    '    leg: L1\n    start_type_description_service: true\n    use_sim_time: true\n')
    assert load_config(path) == Config().replace({'hormone.mi_gain': 0.2})


def test_the_shipped_file_has_only_the_shared_section():
    """rcl applies a node's own section of a parameters file after the command line's -p (which
    counts as /**), so a key there would ignore ``--params-file config/hexapod.yaml -p gui:=true``."""
    assert list(yaml.safe_load(share_file('config', 'hexapod.yaml').read_text())) == ['/**']


def test_merged_file_keeps_each_override_in_the_section_of_its_key(tmp_path):
    source, target = tmp_path / 'source.yaml', tmp_path / 'params.yaml'
    source.write_text(share_file('config', 'hexapod.yaml').read_text().replace('    gui: false', '')
                      + 'hexapod_sim:\n  ros__parameters:\n    gui: false\n')
    write_params_file(source, target, {'gui': True, 'hormone.gamma': 0.001})
    doc = yaml.safe_load(target.read_text())
    assert list(doc) == ['/**', 'hexapod_sim'] and doc['hexapod_sim']['ros__parameters']['gui'] is True
    assert 'gui' not in doc['/**']['ros__parameters']
    assert doc['/**']['ros__parameters']['hormone']['gamma'] == 0.001
    assert load_config(target) == Config().replace({'gui': True, 'hormone.gamma': 0.001})


def test_merged_file_of_a_ros2_param_dump_gives_every_node_the_values(tmp_path):
    """A dump's section names one node; launch.sh hands the merged file to all nine."""
    dump = tmp_path / 'dump.yaml'
    dump.write_text('/hormone_gland:\n  ros__parameters:\n    hormone:\n      gamma: 0.002\n    use_sim_time: true\n')
    target = tmp_path / 'params.yaml'
    write_params_file(dump, target, {'gui': True, 'mechanism': 'tripod'})
    doc = yaml.safe_load(target.read_text())
    assert list(doc) == ['/**'] and doc['/**']['ros__parameters']['use_sim_time'] is True
    assert load_config(target) == Config().replace({'gui': True, 'mechanism': 'tripod', 'hormone.gamma': 0.002})


def test_schedule_parses_into_times_and_canonical_leg_order():
    assert parse_schedule('90:R2,L3; 200:') == [(90.0, ('L3', 'R2')), (200.0, ())]


@pytest.mark.parametrize('substeps, rate, gain', [(24, 24.0, 0.1), (48, 24.0, 0.05), (12, 24.0, 0.2),
                                                  (48, 48.0, 0.1), (1, 10.0, 1.0)])
def test_the_motors_position_gain_is_the_servo_rate_times_the_physics_step(substeps, rate, gain):
    config = Config().replace({'sim.substeps': substeps, 'sim.servo_rate': rate})
    assert config.position_gain == pytest.approx(gain, rel=1e-12)


def test_derived_values():
    config = Config(mechanism='ahm')
    assert config.physics_dt == pytest.approx(0.1 / 24)
    assert config.position_gain == 0.1      # exactly PyBullet's default gain, so 1/240 s runs are unchanged
    assert config.receptor_schedule == 'always'
    assert Config(mechanism='iahm').receptor_schedule == 'round_robin'


@pytest.mark.parametrize('key,choice', [(key, choice) for key, spec in field_specs().items() for choice in spec[4] or ()])
def test_every_choice_is_a_string_to_yaml(key, choice):
    """``-p key:=choice`` and the parameters file are YAML: on, off, yes, no would arrive as booleans."""
    assert yaml.safe_load(choice) == choice
