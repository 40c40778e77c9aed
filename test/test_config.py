"""Parameter files: the shipped ones, plant files they name, and their checks (no ROS)."""

import ast
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from blockroots_ros.config import (DEFAULTS, NODE_PARAMETERS, ConfigError, build_controller,
                                   build_plant, build_reference, check_loop_parameters,
                                   config_path, finite_numbers, load_parameters,
                                   plant_file_path, shipped_file, unknown_parameters)

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config'
PARAMETER_FILES = sorted(path.stem for path in CONFIG.glob('*.yaml')
                         if '/**' in (yaml.safe_load(path.read_text()) or {}))


def test_the_shipped_parameter_files_are_found():
    assert {'two_link_robot', 'jet', 'armax_example', 'two_link_arm',
            'quadruple_tank'} <= set(PARAMETER_FILES)


@pytest.mark.parametrize('name', PARAMETER_FILES)
def test_every_shipped_config_stamps_with_its_plants_own_sample_time(name):
    parameters = load_parameters(config_path(name))
    check_loop_parameters(parameters, build_plant(parameters))


@pytest.mark.parametrize('name, plant_time', [('armax_example', 1.0), ('two_link_robot', 0.05),
                                              ('quadruple_tank', 5.0)])
def test_a_sample_time_other_than_the_plants_is_refused(name, plant_time):
    parameters = load_parameters(config_path(name), {'sample_time': 0.5})
    with pytest.raises(ConfigError, match=f'sample_time is 0.5 s but the plant .* has '
                                          f'T = {plant_time:g} s'):
        check_loop_parameters(parameters, build_plant(parameters))


@pytest.mark.parametrize('key, value, message', [
    ('outputs', 3, 'outputs is 3 but the plant two_link_robot has p = 2'),
    ('inputs', 1, 'inputs is 1 but the plant two_link_robot has m = 2'),
    ('order', 3, r'order is 3 but the plant two_link_robot has order l = n / p = 2'),
])
def test_message_sizes_other_than_the_plants_are_refused(key, value, message):
    parameters = load_parameters(config_path('two_link_robot'), {key: value})
    with pytest.raises(ConfigError, match=message):
        check_loop_parameters(parameters, build_plant(parameters))


@pytest.mark.parametrize('text, key', [
    ('u_min: [yes, -20.0]', 'u_min'),
    ("u_max: ['20', 20.0]", 'u_max'),
    ("desired_poles_real: [0.85, 0.8, 0.75, '0.7']", 'desired_poles_real'),
    ('reference_amplitude: [0.5, null]', 'reference_amplitude'),
])
def test_a_bool_or_a_string_among_numbers_is_refused_not_converted(tmp_path, text, key):
    """YAML reads ``yes`` as true: it must not become a limit of 1 N m."""
    path = tmp_path / 'bad.yaml'
    path.write_text(f'/**:\n  ros__parameters:\n    plant: two_link_robot\n    {text}\n')
    parameters = load_parameters(path)
    with pytest.raises(ConfigError, match=f'^{key} must be a list of numbers, got '):
        build_controller(parameters, build_plant(parameters))
        build_reference(parameters, 10, 2)


@pytest.mark.parametrize('key, value, expected', [
    ('anfis', 'false', 'true or false'),
    ('anfis', 0, 'true or false'),
    ('seed', 1.7, 'an integer'),
    ('seed', True, 'an integer'),
    ('reference_period', '600', 'an integer'),
    ('snr_db', True, 'a number'),
    ('forgetting', '0.99', 'a number'),
    ('identifier_method', 1, 'a string'),
    ('schedule', 'unstable_real@800', 'a list of strings'),
    ('schedule', ['unstable_real@800', 5], 'a list of strings'),
])
def test_a_value_of_the_wrong_kind_is_refused_not_converted(tmp_path, key, value, expected):
    """``bool('false')`` is true and ``int(1.7)`` is 1: the file is refused instead."""
    message = f'{key} must be {expected}, got {re.escape(repr(value))}$'
    with pytest.raises(ConfigError, match=f'^{message}'):
        load_parameters(config_path('two_link_robot'), {key: value})
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {key: value}}}))
    with pytest.raises(ConfigError, match=f"^parameter file .*bad.yaml, section '/..': "
                                          f'{message}'):
        load_parameters(str(path))


@pytest.mark.parametrize('key, value', [
    ('snr_db', 20), ('seed', np.int64(3)), ('forgetting', np.float64(0.99)), ('anfis', True),
    ('schedule', []), ('schedule', ('unstable_real@800',)), ('dither', [0.1, 0.5]),
])
def test_values_of_the_right_kind_are_taken_as_given(key, value):
    assert load_parameters(config_path('two_link_robot'), {key: value})[key] is value


@pytest.mark.parametrize('value, expected', [
    (1.5, [1.5]), ([1, 2], [1.0, 2.0]), ([[0.5, 0.0], [0.0, 0.5]], [0.5, 0.0, 0.0, 0.5]),
])
def test_finite_numbers_flattens_numbers(value, expected):
    assert finite_numbers('x', value).tolist() == expected


def test_a_parameter_file_names_a_shipped_plant_file_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plant = build_plant(load_parameters(config_path('quadruple_tank')))
    assert (plant.name, plant.n, plant.m, plant.p, plant.dt) == ('quadruple_tank', 4, 2, 2, 5.0)
    assert plant_file_path('quadruple_tank_plant.yaml') == shipped_file(
        'quadruple_tank_plant.yaml')


def test_a_plant_file_in_the_working_folder_comes_first(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / 'quadruple_tank_plant.yaml').write_text(
        'name: local\ntype: state_space\ndt: 0.05\nA: [[0.5, 0.0], [0.0, 0.4]]\n'
        'B: [[1.0], [0.0]]\nC: [[1.0, 1.0]]\n')
    assert plant_file_path('quadruple_tank_plant.yaml') == 'quadruple_tank_plant.yaml'
    parameters = load_parameters(config_path('quadruple_tank'), {'order': 2})
    assert build_plant(parameters).name == 'local'


def test_a_missing_plant_file_is_named(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert plant_file_path('no_such_plant.yaml') == 'no_such_plant.yaml'
    with pytest.raises(ConfigError, match='cannot read plant file no_such_plant.yaml'):
        build_plant(load_parameters(None, {'plant': 'no_such_plant.yaml'}))


def test_the_simulator_runs_a_shipped_config_by_name(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'blockroots_ros.sim', '--plant',
                             'quadruple_tank', '--steps', '300', '--out', str(tmp_path)],
                            capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert '"plant": "quadruple_tank"' in (tmp_path / 'summary.json').read_text()


@pytest.mark.parametrize('key, value', [
    ('close_loop_xi', 0.02), ('max_gain_norm', 5e3), ('rechoose_change', 0.3),
    ('rechoose_change', float('inf')), ('rechoose_interval', 20), ('excitation_hold', 3),
    ('adaptation', False),
])
def test_a_files_controller_settings_reach_the_controller(tmp_path, key, value):
    assert DEFAULTS[key] != value
    path = tmp_path / 'loop.yaml'
    path.write_text(yaml.safe_dump({'block_root_controller': {'ros__parameters': {
        key: value}}}))
    parameters = load_parameters(str(path))
    engine = build_controller(parameters, build_plant(parameters))
    assert getattr(engine.controller, key) == value


def test_a_plant_file_takes_its_switches_from_its_own_schedule():
    parameters = load_parameters(config_path('quadruple_tank'),
                                 {'schedule': ['nonminimum_phase@1500']})
    with pytest.raises(ConfigError, match="a plant file's switches go in its own schedule"):
        build_plant(parameters)


@pytest.mark.parametrize('name', ['jet', 'armax_example', 'quadruple_tank'])
def test_model_uncertainty_is_the_robots_only(name):
    parameters = load_parameters(config_path(name), {'uncertainty': 0.1})
    with pytest.raises(ConfigError, match='uncertainty 0.1 is the model uncertainty of the '
                                          'two-link robot; the plant .* has none to set'):
        build_plant(parameters)
    build_plant(load_parameters(config_path(name)))  # the default is no request


def test_the_demo_names_a_plant_without_a_shipped_config(tmp_path, capsys):
    from blockroots_ros.demo import main
    assert main(['--plant', 'submarine', '--out', str(tmp_path)]) == 1
    assert 'no shipped config for --plant submarine' in capsys.readouterr().err


def write_parameter_file(path, sections):
    path.write_text(yaml.safe_dump({name: {'ros__parameters': values}
                                    for name, values in sections.items()}))
    return str(path)


@pytest.mark.parametrize('name, close', [('forgeting', 'forgetting'),
                                         ('desired_pole_real', 'desired_poles_real'),
                                         ('flux_capacitor', None)])
def test_a_parameter_nothing_reads_is_refused_with_the_closest_name(tmp_path, name, close):
    path = write_parameter_file(tmp_path / 'typo.yaml', {'/**': {'order': 2, name: 0.9}})
    hint = rf' \(did you mean {close!r}\?\)' if close else '$'
    with pytest.raises(ConfigError, match=rf"typo.yaml, section '/\*\*': no node of "
                                          rf"blockroots_ros reads {name!r}{hint}"):
        load_parameters(path)
    with pytest.raises(ConfigError, match=rf'no node of blockroots_ros reads {name!r}{hint}'):
        load_parameters(None, {name: 0.9})


def test_sections_for_the_packages_nodes_are_read_and_others_skipped(tmp_path):
    path = write_parameter_file(tmp_path / 'mixed.yaml', {
        '/**': {'forgetting': 0.99, 'use_sim_time': True},
        '/blockroots/ml_identifier': {'forgetting': 0.98},
        'mcap_logger': {'path': 'runs/x.mcap', 'qos_overrides': {'/y': {'subscription': {
            'depth': 10}}}},
        'robot_state_publisher': {'robot_description': '<robot/>'},
    })
    with pytest.warns(UserWarning, match='sections robot_state_publisher are for no node of '
                                         'blockroots_ros .* and were skipped'):
        parameters = load_parameters(path)
    assert parameters['forgetting'] == 0.98  # file order, as in one node's view
    assert parameters['path'] == 'runs/x.mcap'
    assert parameters['qos_overrides./y.subscription.depth'] == 10
    assert 'robot_description' not in parameters
    assert set(DEFAULTS) <= set(parameters)


def test_a_file_that_is_not_a_parameter_file_is_refused(tmp_path):
    """A plant file given where a parameter file belongs gave the defaults before."""
    with pytest.raises(ConfigError, match=r"section 'name' must hold a ros__parameters "
                                          'mapping'):
        load_parameters(shipped_file('quadruple_tank_plant.yaml'))


def declared_parameter_names():
    """The first string argument of every ``declare(...)`` call in the nodes' sources."""
    names = set()
    for source in (pathlib.Path(__file__).resolve().parents[1] / 'blockroots_ros'
                   / 'nodes').glob('*.py'):
        for call in ast.walk(ast.parse(source.read_text())):
            if (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)
                    and call.func.id == 'declare' and len(call.args) > 1
                    and isinstance(call.args[1], ast.Constant)):
                names.add(call.args[1].value)
    return names


def test_the_known_parameters_are_those_the_nodes_declare():
    declared = declared_parameter_names()
    assert {'forgetting', 'path', 'rate', 'wait_for_subscribers'} <= declared  # the scan works
    rclpy_own = {'use_sim_time', 'start_type_description_service'}
    assert declared - set(DEFAULTS) == NODE_PARAMETERS - rclpy_own
    assert unknown_parameters(declared | rclpy_own) == {}


@pytest.mark.parametrize('content, message', [
    (None, 'cannot read parameter file .*absent.yaml'),
    ('/**: {ros__parameters: {order: 2}\n', 'parameter file .*bad.yaml is not valid YAML'),
    ('- order: 2\n', 'parameter file .*bad.yaml must map node names to parameters'),
])
def test_a_parameter_file_that_cannot_be_read_or_parsed_is_named(tmp_path, content, message):
    path = tmp_path / ('absent.yaml' if content is None else 'bad.yaml')
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError, match=message):
        load_parameters(str(path))


@pytest.mark.parametrize('period', [1, 0, -600])
def test_a_reference_period_below_two_steps_is_refused(period):
    parameters = load_parameters(config_path('two_link_robot'), {'reference_period': period})
    with pytest.raises(ConfigError, match=f'reference_period must be at least 2 steps, got '
                                          f'{period}'):
        build_reference(parameters, 100, 2)
    reference = build_reference({**parameters, 'reference_period': 2}, 6, 2)
    np.testing.assert_allclose(np.abs(reference[:, 0]), 0.5, atol=0)  # +-0.5 rad each step
