"""The launch plan: which nodes the loop runs as, with which parameters (no ROS needed).

The launch file itself is run here against a small stand-in for ``launch`` and
``launch_ros``, which cannot be installed on this machine; the processes of the
plan are started for real in ``test_nodes.py``.
"""

import pathlib
import sys
import types

import pytest
import yaml

from blockroots_ros.config import config_path
from blockroots_ros.core.exceptions import ConfigError
from blockroots_ros.launch_plan import (
    LOOP_EXECUTABLES,
    NodeLaunch,
    loop_plan,
    ros_arguments,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
ROBOT = config_path('two_link_robot')


def by_name(plan):
    return {node.executable: node for node in plan}


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_the_plan_starts_the_four_nodes_plant_first(mode):
    plan = loop_plan(ROBOT, mode, steps=3000)
    assert [node.executable for node in plan] == list(LOOP_EXECUTABLES)
    assert all(node.params_file == ROBOT for node in plan)
    nodes = by_name(plan)
    # the identifier and the observer read y
    assert nodes['plant_simulator'].overrides == {'mode': mode, 'steps': 3000,
                                                  'wait_for_subscribers': 2}
    for name in LOOP_EXECUTABLES[1:]:
        assert nodes[name].overrides == {'use_sim_time': mode == 'lockstep'}, name


def test_a_recording_plan_ends_with_the_logger_and_the_plant_waits_for_it(tmp_path):
    record = tmp_path / 'runs' / 'run.mcap'
    plan = loop_plan(ROBOT, record=str(record))
    assert [node.executable for node in plan] == list(LOOP_EXECUTABLES) + ['mcap_logger']
    assert plan[-1].overrides == {'path': str(record)}
    assert plan[0].overrides['wait_for_subscribers'] == 3


def test_a_relative_recording_path_is_made_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert loop_plan(ROBOT, record='run.mcap')[-1].overrides['path'] == \
        str(tmp_path / 'run.mcap')


@pytest.mark.parametrize('record, expected', [('', 5), ('run.mcap', 6)])
def test_the_files_wait_for_subscribers_counts_and_the_logger_adds_one(tmp_path, monkeypatch,
                                                                       record, expected):
    monkeypatch.chdir(tmp_path)
    params_file = tmp_path / 'robot.yaml'
    params_file.write_text(pathlib.Path(ROBOT).read_text() + '\nplant_simulator:\n'
                           '  ros__parameters:\n    wait_for_subscribers: 5\n')
    plant = loop_plan(str(params_file), record=record)[0]
    assert plant.overrides['wait_for_subscribers'] == expected


@pytest.mark.parametrize('executables, readers', [
    (LOOP_EXECUTABLES, 2), (('plant_simulator', 'block_observer'), 1),
    (('plant_simulator',), 0)])
def test_the_plant_waits_for_the_readers_of_y_the_plan_starts(executables, readers):
    plan = loop_plan(ROBOT, executables=executables)
    assert [node.executable for node in plan] == list(executables)
    assert plan[0].overrides['wait_for_subscribers'] == readers


def test_an_explicit_reader_count_is_taken_as_it_is(tmp_path):
    plan = loop_plan(ROBOT, record=str(tmp_path / 'run.mcap'), y_readers=4)
    assert plan[0].overrides['wait_for_subscribers'] == 4


@pytest.mark.parametrize('arguments, match', [
    (dict(mode='fast'), "mode must be one of lockstep, realtime; got 'fast'"),
    (dict(steps=-1), 'steps must be a whole number of at least 0; got -1'),
    (dict(steps=2.5), 'steps must be a whole number of at least 0; got 2.5'),
    (dict(y_readers=True), 'y_readers must be a whole number'),
    (dict(executables=('plant_simulator', 'mcap_replay')), 'not a node of the loop: '
     'mcap_replay'),
])
def test_bad_arguments_are_refused_naming_them(arguments, match):
    with pytest.raises(ConfigError, match=match):
        loop_plan(ROBOT, **arguments)


def test_an_existing_recording_is_refused_before_anything_starts(tmp_path):
    record = tmp_path / 'run.mcap'
    record.write_bytes(b'the last run')
    with pytest.raises(ConfigError, match='the recording .*run.mcap exists already'):
        loop_plan(ROBOT, record=str(record))
    assert record.read_bytes() == b'the last run'


def test_a_bad_parameter_file_is_refused(tmp_path):
    params_file = tmp_path / 'bad.yaml'
    params_file.write_text('plant_simulator:\n  ros__parameters:\n    forgeting: 0.99\n')
    with pytest.raises(ConfigError, match='forgeting'):
        loop_plan(str(params_file))


@pytest.mark.parametrize('value', [True, False, 0, 3000, 'lockstep', '/tmp/1.mcap',
                                   '/tmp/true', 'a "quoted" name: x'])
def test_each_override_goes_on_the_command_line_as_yaml_that_reads_back(value):
    node = NodeLaunch('plant_simulator', '/p/robot.yaml', {'name': value})
    arguments = ros_arguments(node, '/robot')
    assert arguments[:5] == ['--ros-args', '--params-file', '/p/robot.yaml', '-r',
                             '__ns:=/robot']
    flag, setting = arguments[5:]
    assert flag == '-p' and setting.startswith('name:=')
    read_back = yaml.safe_load(setting[len('name:='):])
    assert read_back == value and type(read_back) is type(value)


class _Action:
    """Stands in for a ``launch`` action: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


def launch_stand_in():
    """Modules ``launch``, ``launch.actions``, ``launch.substitutions``, ``launch_ros...``."""
    launch = types.ModuleType('launch')
    launch.LaunchDescription = lambda actions: list(actions)
    actions = types.ModuleType('launch.actions')
    actions.DeclareLaunchArgument = type('DeclareLaunchArgument', (_Action,), {})
    actions.OpaqueFunction = type('OpaqueFunction', (_Action,), {})
    actions.SetEnvironmentVariable = type('SetEnvironmentVariable', (_Action,), {})
    actions.Shutdown = type('Shutdown', (_Action,), {})
    substitutions = types.ModuleType('launch.substitutions')
    substitutions.EnvironmentVariable = _Action
    substitutions.LaunchConfiguration = _LaunchConfiguration
    launch_ros = types.ModuleType('launch_ros')
    launch_ros_actions = types.ModuleType('launch_ros.actions')
    launch_ros_actions.Node = type('Node', (_Action,), {})
    return {'launch': launch, 'launch.actions': actions, 'launch.substitutions': substitutions,
            'launch_ros': launch_ros, 'launch_ros.actions': launch_ros_actions}


@pytest.fixture
def launch_file(monkeypatch):
    """The shipped launch file, loaded against the stand-in."""
    for name, module in launch_stand_in().items():
        monkeypatch.setitem(sys.modules, name, module)
    path = ROOT / 'launch' / 'self_tuning_launch.py'
    module = types.ModuleType('self_tuning_launch')
    exec(compile(path.read_text(), str(path), 'exec'), module.__dict__)
    return module


def launch_arguments(description):
    return {action.args[0]: action.kwargs['default_value'] for action in description
            if type(action).__name__ == 'DeclareLaunchArgument'}


@pytest.mark.parametrize('given', [{}, {'record': 'RECORD', 'mode': 'realtime',
                                         'steps': '400', 'namespace': 'arm'}])
def test_the_launch_file_starts_the_plan_of_its_arguments(launch_file, tmp_path, given):
    description = launch_file.generate_launch_description()
    defaults = launch_arguments(description)
    assert defaults == {'plant': 'two_link_robot', 'params_file': '', 'namespace': 'blockroots',
                        'steps': '0', 'mode': 'lockstep', 'record': ''}
    context = dict(defaults, params_file=ROBOT, **given)
    if 'record' in given:
        context['record'] = str(tmp_path / 'run.mcap')
    opaque = [action for action in description if type(action).__name__ == 'OpaqueFunction']
    nodes = opaque[0].kwargs['function'](context)
    plan = loop_plan(ROBOT, context['mode'], int(context['steps']), context['record'])
    assert len(nodes) == len(plan) == 4 + ('record' in given)
    for node, planned in zip(nodes, plan):
        on_exit = node.kwargs.pop('on_exit')  # every node is required
        assert type(on_exit).__name__ == 'Shutdown'
        assert on_exit.kwargs == {'reason': f'{planned.executable} exited; the loop needs it'}
        assert node.kwargs == dict(package='blockroots_ros', executable=planned.executable,
                                   name=planned.executable, namespace=context['namespace'],
                                   output='screen',
                                   parameters=[ROBOT, planned.overrides])
