"""The benchmarks' ``KEY=VALUE`` options: the README's figures are run with them."""

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'benchmarks'))

import pole_accuracy  # noqa: E402
import robot_seeds  # noqa: E402


@pytest.fixture
def parser():
    import argparse
    return argparse.ArgumentParser(prog='bench')


def test_overrides_are_yaml_values_of_robot_parameters(parser):
    overrides = robot_seeds.parse_overrides(
        parser, ['desired_poles_real=[0.9,0.87,0.72,0.67]', 'solvent_choice=gain',
                 'excitation_hold=3'])
    assert overrides == {'desired_poles_real': [0.9, 0.87, 0.72, 0.67],
                         'solvent_choice': 'gain', 'excitation_hold': 3}


@pytest.mark.parametrize('item, message', [
    ('dither', '--design needs KEY=VALUE'),
    ('=1', '--design needs KEY=VALUE'),
    ('no_such_parameter=1', '--design: the robot config has no parameter no_such_parameter'),
])
def test_a_bad_override_is_refused_naming_the_option(parser, capsys, item, message):
    with pytest.raises(SystemExit):
        robot_seeds.parse_overrides(parser, [item], '--design')
    assert message in capsys.readouterr().err


def test_pole_accuracy_refuses_an_unknown_design_parameter_before_it_runs(capsys):
    with pytest.raises(SystemExit):
        pole_accuracy.main(['--design', 'bogus=1'])
    assert '--design: the robot config has no parameter bogus' in capsys.readouterr().err
