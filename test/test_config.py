"""Parameter files: the shipped ones, plant files they name, and their checks (no ROS)."""

import pathlib
import subprocess
import sys

import pytest
import yaml

from blockroots_ros.config import (ConfigError, build_plant, check_loop_parameters, config_path,
                                   load_parameters, plant_file_path, shipped_file)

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
