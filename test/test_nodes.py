"""The nodes as ROS users run them: ament index, separate processes, graph, parameters.

The ros2 CLI cannot be installed here; these tests use the protocols it uses: the
ament index lookup of ``lib/blockroots_ros/<exe>`` (``ros2 run``), the graph API
(``ros2 topic``) and the parameter services through ``AsyncParameterClient``
(``ros2 param``). ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a per-run
ROS_DOMAIN_ID are set by conftest.py.
"""

import ast
import os
import pathlib
import signal
import subprocess
import sys
import time
import uuid

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from blockroots_ros.config import build_controller, build_plant, build_reference  # noqa: E402
from blockroots_ros.config import DEFAULTS, config_path, load_parameters  # noqa: E402
from blockroots_ros.core.simulation import simulate, summarize  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXECUTABLES = ('plant_simulator', 'ml_identifier', 'block_observer', 'block_root_controller',
               'self_tuning_system')


def unique_namespace():
    return '/t' + uuid.uuid4().hex[:8]


@pytest.fixture
def ros_node():
    rclpy.init()
    node = rclpy.create_node('test_inspector_' + uuid.uuid4().hex[:6])
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def spin_until(node, predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return True
    return False


def test_every_executable_is_where_ros2_run_looks():
    from blockroots_ros.demo import executable
    for name in EXECUTABLES + ('demo', 'paper_tables'):
        assert os.access(executable(name), os.X_OK), name


def test_launch_file_is_installed_and_parses():
    from ament_index_python.packages import get_package_share_directory
    path = pathlib.Path(get_package_share_directory('blockroots_ros')) / 'launch' / \
        'self_tuning_launch.py'
    tree = ast.parse(path.read_text())
    functions = {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    assert 'generate_launch_description' in functions
    text = path.read_text()
    # the nodes come from launch_plan.loop_plan (test_launch_plan.py runs the file)
    assert 'from blockroots_ros.launch_plan import loop_plan' in text
    assert "SetEnvironmentVariable('OPENBLAS_NUM_THREADS'" in text  # README, Two commands
    for plant in ('two_link_robot', 'jet', 'armax_example', 'two_link_arm', 'quadruple_tank'):
        assert (path.parent.parent / 'config' / f'{plant}.yaml').is_file()


def test_colcon_build_into_a_temporary_workspace(tmp_path, ros_node):
    colcon = pathlib.Path(sys.executable).parent / 'colcon'
    subprocess.run([str(colcon), '--log-base', str(tmp_path / 'log'), 'build',
                    '--base-paths', str(ROOT), '--build-base', str(tmp_path / 'build'),
                    '--install-base', str(tmp_path / 'install'), '--merge-install'],
                   check=True, capture_output=True, timeout=300)
    exe = tmp_path / 'install' / 'lib' / 'blockroots_ros' / 'ml_identifier'
    assert os.access(exe, os.X_OK)
    namespace = unique_namespace()
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = f'{tmp_path / "install"}:{env["AMENT_PREFIX_PATH"]}'
    env['PYTHONPATH'] = str(tmp_path / 'install' / 'lib' / 'python3.11' / 'site-packages')
    process = subprocess.Popen(
        [str(exe), '--ros-args', '--params-file', config_path('two_link_robot'),
         '-r', f'__ns:={namespace}', '-r', 'parameters:=theta_estimate'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        found = spin_until(ros_node, lambda: any(
            name == f'{namespace}/theta_estimate'
            for name, _ in ros_node.get_topic_names_and_types()), 20)
        assert found, 'the remapped, namespaced topic did not appear'
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            raise


def nodes_against_engine(tmp_path, params_file, steps):
    """Run the four nodes (``run_demo``) and the offline engine on one config.

    Checks that they agree sample for sample (``y``, ``u``, the closing step), that the
    controller's counters on its ``gains`` topic are the engine's, and that every node
    exited cleanly; returns the parameters, the nodes' summary and the
    engine's record.
    """
    from blockroots_ros.demo import run_demo
    summary = run_demo(steps, str(tmp_path), str(params_file), namespace=unique_namespace(),
                       progress=False)
    parameters = load_parameters(str(params_file))
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, steps, plant.p), steps)
    signals = np.load(tmp_path / 'signals.npz')
    np.testing.assert_array_equal(signals['y'], record.y)
    np.testing.assert_array_equal(signals['u'], record.u)
    assert summary['closed_at'] == record.closed_at
    assert summary['exit_codes'] == [0, 0, 0, 0]
    # from the gains topic, and the identifier's from parameters
    engine = summarize(record)
    for counter in ('gain_updates', 'feedforward_updates', 'solvent_choices',
                    'solvent_searches', 'identifier_restarts'):
        assert summary[counter] == engine[counter], counter
    # the whole run's saturation counts come with gains(N), sent only with a delay
    delay = load_parameters(str(params_file)).get('estimate_delay', DEFAULTS['estimate_delay'])
    for counter in ('saturated_steps', 'protected_steps'):
        assert summary[counter] == (engine[counter] if delay else None), counter
    return parameters, summary, record


@pytest.mark.parametrize('estimate_delay', [1, 0])
def test_four_processes_reproduce_the_offline_engine(tmp_path, estimate_delay):
    steps = 900
    params_file = config_path('two_link_robot')
    if estimate_delay != load_parameters(params_file)['estimate_delay']:
        text = pathlib.Path(params_file).read_text()
        params_file = tmp_path / 'robot.yaml'
        params_file.write_text(text.replace('estimate_delay: 1', 'estimate_delay: 0'))
    parameters, summary, record = nodes_against_engine(tmp_path, params_file, steps)
    assert parameters['estimate_delay'] == estimate_delay
    assert record.closed_at is not None
    for key in ('loop_rate_hz', 'latency_ms_p50', 'latency_ms_p99'):
        assert summary[key] > 0
    # the plant's own final report on /diagnostics
    health = summary['plant_diagnostics']
    assert health['done'] == 'True' and health['mode'] == 'lockstep'
    assert float(health['step']) == steps
    assert float(health['timeouts']) == 0 and float(health['dropped_messages']) == 0
    assert 0 < float(health['round_trip_ms_p50']) <= float(health['round_trip_ms_p99'])
    assert float(health['step_rate_hz']) > 0
    assert (tmp_path / 'report.png').stat().st_size > 10000


@pytest.mark.parametrize('config, steps', [('armax_example', 400), ('quadruple_tank', 700)])
def test_four_processes_run_plants_of_other_sample_times(tmp_path, config, steps):
    """Example 2 (T = 1 s) and the quadruple tank's plant file (T = 5 s) through the nodes.

    Every node stamps sample k at k T with its ``sample_time``; until the shipped
    armax_example config set it to 1 s, its loop stalled at the second sample.
    """
    parameters, summary, record = nodes_against_engine(tmp_path, config_path(config), steps)
    assert summary['plant'] == record.plant == config
    assert record.closed_at is not None and summary['stable']


def test_four_processes_report_the_feedforward_gain_computed_for_a_kept_feedback_gain(
        tmp_path):
    """The jet at T = 0.01 s with robust solvents: after the loop closes (step 2150) most
    re-designs are ill-conditioned, so the controller keeps ``K_FB`` and computes ``K_FF``
    again (51 times by step 2300); the nodes' count comes from the ``gains`` topic."""
    text = pathlib.Path(config_path('jet')).read_text()
    edits = [('sample_time: 0.05', 'sample_time: 0.01'),
             ('solvent_choice: gain', 'solvent_choice: robust'),
             ('desired_poles_real: [0.95, 0.9, 0.86, 0.82]',
              'desired_poles_real: [0.99, 0.9792, 0.9704, 0.9608]'),
             ('reference_period: 600', 'reference_period: 3000')]
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    params_file = tmp_path / 'fast_jet.yaml'
    params_file.write_text(text)
    _, summary, record = nodes_against_engine(tmp_path, params_file, 2300)
    assert record.closed_at is not None and summary['feedforward_updates'] > 0


def test_four_processes_run_a_three_by_three_plant_file(tmp_path):
    """p = m = 3 (n = 6) through the nodes: every message is sized by outputs and inputs."""
    import yaml
    coefficient_rng = np.random.default_rng(5)
    A = [[[-0.6, 0.1, 0.0], [0.05, -0.5, 0.1], [0.0, 0.1, -0.7]],
         [[0.1, 0.0, 0.02], [0.0, 0.08, 0.0], [0.03, 0.0, 0.12]]]
    B = np.array([np.eye(3) + 0.2 * coefficient_rng.uniform(-1, 1, (3, 3)),
                  0.3 * coefficient_rng.uniform(-1, 1, (3, 3))])
    plant_file = tmp_path / 'plant3.yaml'
    plant_file.write_text(yaml.safe_dump({
        'type': 'armax', 'dt': 0.1, 'A': A, 'B': B.tolist(),
        'D': [(0.3 * np.eye(3)).tolist(), (0.05 * np.eye(3)).tolist()],
        'noise_cov': (0.01 * np.eye(3)).tolist()}))
    params_file = tmp_path / 'params3.yaml'
    params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'plant': str(plant_file), 'order': 2, 'outputs': 3, 'inputs': 3, 'sample_time': 0.1,
        'desired_poles_real': [0.6, 0.55, 0.5, 0.45, 0.4, 0.35],
        'desired_poles_imag': [0.0] * 6, 'u_min': [-5.0] * 3, 'u_max': [5.0] * 3,
        'reference_amplitude': [1.0, 0.5, -0.5], 'reference_period': 200}}}))
    _, summary, record = nodes_against_engine(tmp_path, params_file, 700)
    assert record.y.shape == (700, 3) and record.closed_at is not None and summary['stable']


def test_four_processes_close_an_open_loop_that_a_jump_made_unstable(tmp_path):
    """Robot seed 122's loop is still open at the jump to ``unstable_real`` at step 1500;
    the controller closes it once a re-fit is unstable beyond its error bars, which it
    knows from the identifier's ``status/unstable``. Without that value on the wire the
    loop would stay open (and the run part from the offline engine's) while the arm swings
    out. Once closed, the config's ``protect_unstable`` rule takes its protecting input on
    some saturated steps; that input predicts with the observer's innovation, which the
    controller node gets from the ``innovation`` topic, so the match covers that path too.
    (With 1 N m of start-up PRBS on both joints, the config before 2026-12-20: with the
    config's per joint the loop has closed on that seed before the jump.)"""
    steps = 1600
    text = pathlib.Path(config_path('two_link_robot')).read_text()
    assert '    excitation: [0.5, 2.5]\n' in text
    params_file = tmp_path / 'robot.yaml'
    params_file.write_text(text.replace('    seed: 0\n', "    seed: 122\n"
                                        "    schedule: ['unstable_real@1500']\n", 1).replace(
        '    excitation: [0.5, 2.5]\n', '    excitation: 1.0\n'))
    parameters, summary, record = nodes_against_engine(tmp_path, params_file, steps)
    assert parameters['seed'] == 122 and parameters['schedule'] == ['unstable_real@1500']
    assert parameters['excitation'] == 1.0
    assert 1500 < record.closed_at < steps
    assert parameters['saturation'] == 'protect_unstable'
    assert summary['protected_steps'] == record.final['protected_steps'] > 0  # 8 of 34 here
    assert summary['saturated_steps'] == record.final['saturated_steps'] > 0
    assert summary['identifier_restarts'] == record.final['identifier_restarts'] >= 1


@pytest.fixture
def running_loop(tmp_path):
    from blockroots_ros.demo import start_nodes
    namespace = unique_namespace()
    processes = start_nodes(config_path('two_link_robot'), namespace, 100000,
                            log_dir=str(tmp_path), y_subscribers=2)
    yield namespace, processes
    from blockroots_ros.demo import stop_processes
    stop_processes(processes)


def call(node, future, timeout=10.0):
    assert spin_until(node, future.done, timeout), 'no answer from the parameter service'
    return future.result()


def test_inspection_like_ros2_topic_and_param(running_loop, ros_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    from blockroots_ros.core.armax import ArmaxModel
    from blockroots_ros.nodes.common import LOOP_QOS, matrix_names, named_values, stamp_step

    namespace, _ = running_loop
    expected = {f'{namespace}/{topic}' for topic in (
        'y', 'u', 'u_applied', 'r', 'state', 'innovation', 'parameters', 'gains',
        'observer_gain')}
    assert spin_until(ros_node, lambda: expected <= {
        name for name, _ in ros_node.get_topic_names_and_types()}, 30)
    types = dict(ros_node.get_topic_names_and_types())
    assert types[f'{namespace}/gains'] == ['sensor_msgs/msg/JointState']
    wanted = {(name, namespace) for name in ('plant_simulator', 'ml_identifier',
                                             'block_observer', 'block_root_controller')}
    assert spin_until(ros_node, lambda: wanted <= set(
        ros_node.get_node_names_and_namespaces()), 30)

    gains, models = {}, {}
    ros_node.create_subscription(JointState, f'{namespace}/gains', lambda m: gains.__setitem__(
        stamp_step(m.header.stamp, 0.05), named_values(m)), LOOP_QOS)
    ros_node.create_subscription(
        JointState, f'{namespace}/parameters', lambda m: models.__setitem__(
            stamp_step(m.header.stamp, 0.05), np.array(m.position[:24])), LOOP_QOS)
    assert spin_until(ros_node, lambda: any(g.get('status/closed_loop') for g in
                                            gains.values()), 90), 'the loop never closed'
    last = gains[max(gains)]
    assert last['status/saturated_steps'] >= 0 and last['status/protected_steps'] >= 0
    # the loop closed on a choice of solvents (taken on the worker thread, in real time)
    assert 1 <= last['status/solvent_choices'] and 0 <= last['status/solvent_searches'] <= \
        last['status/solvent_choices']

    client = AsyncParameterClient(ros_node, f'{namespace}/block_root_controller')
    assert client.wait_for_services(10.0)
    values = call(ros_node, client.get_parameters(['desired_poles_real'])).values
    assert list(values[0].double_array_value) == [0.85, 0.8, 0.75, 0.7]
    descriptors = call(ros_node, client.describe_parameters(['u_min', 'dither'])).descriptors
    assert descriptors[0].read_only and not descriptors[1].read_only
    assert 'PRBS' in descriptors[1].description

    def double_array(name, numbers):
        return Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=numbers))

    refused = call(ros_node, client.set_parameters(
        [double_array('desired_poles_real', [0.85, 0.8, 0.75, 1.2])])).results[0]
    assert not refused.successful and 'unit circle' in refused.reason
    refused = call(ros_node, client.set_parameters(
        [double_array('desired_poles_real', [0.85, 0.8])])).results[0]
    assert not refused.successful and '4' in refused.reason
    refused = call(ros_node, client.set_parameters([double_array('u_min', [-1.0, -1.0])]))
    assert not refused.results[0].successful
    hold = call(ros_node, client.describe_parameters(['excitation_hold'])).descriptors[0]
    assert not hold.read_only and hold.integer_range[0].from_value == 1

    def double(name, number):
        return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                         double_value=number))

    def integer(name, number):
        return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                         integer_value=number))

    assert not call(ros_node, client.set_parameters([integer('excitation_hold', 0)])).results[
        0].successful  # below its range
    assert call(ros_node, client.set_parameters([integer('excitation_hold', 3)])).results[
        0].successful
    values = call(ros_node, client.get_parameters(['desired_poles_real'])).values
    assert list(values[0].double_array_value) == [0.85, 0.8, 0.75, 0.7]
    # the PRBS amplitudes take one number for every input or one per input, nothing else
    excitation = call(ros_node, client.describe_parameters(['excitation'])).descriptors[0]
    assert excitation.dynamic_typing and 'one per input' in excitation.description
    assert call(ros_node, client.set_parameters([double_array('excitation', [0.5, 2.5])])
                ).results[0].successful
    values = call(ros_node, client.get_parameters(['excitation'])).values
    assert list(values[0].double_array_value) == [0.5, 2.5]
    assert call(ros_node, client.set_parameters([double('dither', 0.2)])).results[0].successful
    for wrong in (double_array('excitation', [0.5, 2.5, 1.0]), double('dither', -0.1),
                  Parameter(name='excitation', value=ParameterValue(
                      type=ParameterType.PARAMETER_STRING, string_value='large'))):
        refused = call(ros_node, client.set_parameters([wrong])).results[0]
        assert not refused.successful and 'one or 2 non-negative numbers' in refused.reason
    values = call(ros_node, client.get_parameters(['excitation'])).values
    assert list(values[0].double_array_value) == [0.5, 2.5]

    identifier = AsyncParameterClient(ros_node, f'{namespace}/ml_identifier')
    assert identifier.wait_for_services(10.0)
    switched = call(ros_node, identifier.set_parameters([Parameter(
        name='anfis', value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                           bool_value=True))])).results[0]
    assert switched.successful  # ANFIS is a runtime parameter

    level, evidence = call(ros_node, identifier.describe_parameters(
        ['batch_check_level', 'unstable_evidence'])).descriptors
    assert not level.read_only and not evidence.read_only
    assert level.floating_point_range[0].to_value < 1.0 and 'chi-square' in level.description
    refused = call(ros_node, identifier.set_parameters([double('batch_check_level', 1.5)]))
    assert not refused.results[0].successful  # beyond its range
    kept = call(ros_node, identifier.set_parameters([double('batch_check_level', 0.999),
                                                      double('unstable_evidence', 4.0)]))
    assert all(result.successful for result in kept.results)  # the config's values again
    refused = call(ros_node, identifier.set_parameters([double('change_threshold', 1.5)]))
    assert not refused.results[0].successful  # in its range, but not above p = 2
    assert 'must exceed the number of outputs p = 2' in refused.results[0].reason
    values = call(ros_node, identifier.get_parameters(['change_threshold'])).values
    assert values[0].double_value == 8.0  # unchanged
    cap = call(ros_node, client.describe_parameters(['max_gain_norm'])).descriptors[0]
    assert not cap.read_only and '|K_FB|' in cap.description
    refused = call(ros_node, client.set_parameters([double('max_gain_norm', 0.0)])).results[0]
    assert not refused.successful  # in its range, but not positive
    assert 'max_gain_norm must be a positive number' in refused.reason
    assert call(ros_node, client.set_parameters([double('max_gain_norm', 2e4)])).results[
        0].successful
    values = call(ros_node, client.get_parameters(['max_gain_norm'])).values
    assert values[0].double_value == 2e4

    new_poles = [0.6, 0.55, 0.5, 0.45]
    # the gains of sample k are designed on parameters(k - estimate_delay)
    delay = load_parameters(config_path('two_link_robot'))['estimate_delay']

    def placed_poles(step):
        K = np.array([gains[step][n] for n in matrix_names('K_FB', 2, 4)]).reshape(2, 4)
        form = ArmaxModel.from_theta(models[step - delay], 2, 2, 2).innovations_form()
        return np.sort(np.linalg.eigvals(form.A_o - form.B_o @ K).real)

    placing = {}  # step: whether its gains place the new poles, once both are in

    def first_with_new_poles(after):
        for k in sorted(set(gains) - set(placing)):
            if k > after and k - delay in models:
                placing[k] = np.allclose(placed_poles(k), sorted(new_poles), rtol=0.0,
                                         atol=1e-6)
        return next((k for k in sorted(placing) if placing[k]), None)

    changed_at = max(gains)
    old_poles = [0.7, 0.75, 0.8, 0.85]
    # the check below can tell the old poles from the new ones
    assert any(np.allclose(placed_poles(k), old_poles, rtol=0.0, atol=1e-6) for k in gains
               if k - delay in models and gains[k]['status/closed_loop'])
    accepted = call(ros_node, client.set_parameters(
        [double_array('desired_poles_real', new_poles)])).results[0]
    assert accepted.successful
    # the loop steps in lockstep as fast as it can, so the newest gains this node has taken
    # can be many samples behind the controller's: wait for the first that place the new poles
    assert spin_until(ros_node, lambda: first_with_new_poles(changed_at) is not None, 60), \
        'no gains placed the new poles within 60 s'
    moved_at = first_with_new_poles(changed_at)
    before = np.array([gains[changed_at][n] for n in matrix_names('K_FB', 2, 4)])
    after = np.array([gains[moved_at][n] for n in matrix_names('K_FB', 2, 4)])
    assert np.abs(after - before).max() > 1e-3  # new gains were published

    # `ros2 service list -t` and `ros2 service call .../ml_identifier/restart`: the
    # identifier starts a new warm start (status/ready 0 until it is in); the loop stays closed
    from std_srvs.srv import Trigger
    service = f'{namespace}/ml_identifier/restart'
    assert (service, ['std_srvs/srv/Trigger']) in ros_node.get_service_names_and_types()
    ready = {}
    ros_node.create_subscription(
        JointState, f'{namespace}/parameters', lambda m: ready.__setitem__(
            stamp_step(m.header.stamp, 0.05), named_values(m)['status/ready']), LOOP_QOS)
    trigger = ros_node.create_client(Trigger, service)
    assert trigger.wait_for_service(timeout_sec=10)
    answer = call(ros_node, trigger.call_async(Trigger.Request()))
    assert answer.success and 'restarts from its current estimate' in answer.message
    asked_at = int(answer.message.rsplit('k >= ', 1)[1])
    assert spin_until(ros_node, lambda: any(k >= asked_at and not value
                                            for k, value in ready.items()), 30)
    restarted_at = min(k for k, value in ready.items() if k >= asked_at and not value)
    assert spin_until(ros_node, lambda: any(k > restarted_at and value
                                            for k, value in ready.items()), 60), \
        'the new warm start never came'
    assert all(gains[k]['status/closed_loop'] for k in gains if k >= asked_at)

    # `ros2 param set .../block_root_controller adaptation false`: while the estimate
    # moves after that restart, the gains stay those in force; true again re-designs
    k_names = matrix_names('K_FB', 2, 4) + matrix_names('K_FF', 2, 2)

    def boolean(name, value):
        return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                         bool_value=value))

    assert call(ros_node, client.set_parameters([boolean('adaptation', False)])).results[
        0].successful
    set_at = max(gains)
    before = min(k for k in gains if k >= set_at - 100)
    assert gains[set_at]['status/gain_updates'] > gains[before]['status/gain_updates']
    assert spin_until(ros_node, lambda: max(gains) >= set_at + 300, 60)
    held_count = gains[max(gains)]['status/gain_updates']
    held = [k for k in sorted(gains) if k > set_at and gains[k]['status/gain_updates']
            == held_count]
    assert held[-1] - held[0] >= 200, 'the gains did not stay for 200 samples'
    assert len({tuple(gains[k][name] for name in k_names) for k in held}) == 1
    assert call(ros_node, client.set_parameters([boolean('adaptation', True)])).results[
        0].successful
    assert spin_until(ros_node, lambda: gains[max(gains)]['status/gain_updates'] > held_count,
                      30), 'no re-design once adaptation was on again'


@pytest.mark.parametrize('name', EXECUTABLES)
def test_shutdown_on_sigint_is_clean_and_quick(name, ros_node):
    from blockroots_ros.demo import executable
    namespace = unique_namespace()
    process = subprocess.Popen([executable(name), '--ros-args', '--params-file',
                                config_path('two_link_robot'), '-r', f'__ns:={namespace}'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node_name = 'plant_simulator' if name == 'self_tuning_system' else name
    assert spin_until(ros_node, lambda: (node_name, namespace) in set(
        ros_node.get_node_names_and_namespaces()), 30)
    start = time.monotonic()
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=10)
    elapsed = time.monotonic() - start
    assert elapsed < 2.0, f'{name} took {elapsed:.2f} s to stop'
    assert process.returncode == 0
    assert 'Traceback' not in output


@pytest.mark.parametrize('executor_kind', ['events', 'single'])
def test_a_node_whose_loop_diverged_stops_with_status_1_and_says_why(capfd, executor_kind):
    """A callback's DivergedError (a plant or an estimate that overflowed) ends the spin:
    the node logs the reason, shuts down in the safe order and the process exits 1."""
    from blockroots_ros.core.exceptions import DivergedError
    from blockroots_ros.nodes.common import run_nodes
    rclpy.init()
    node = rclpy.create_node('diverging_' + uuid.uuid4().hex[:6])
    ticks = []

    def overflow():
        ticks.append(time.monotonic())
        if len(ticks) == 3:
            raise DivergedError('plant: the state overflowed at step 7: the loop diverged')

    node.create_timer(0.01, overflow)
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        assert run_nodes([node], executor_kind) == 1
    finally:  # run_nodes took SIGINT and SIGTERM over for its spin
        for number, handler in handlers.items():
            signal.signal(number, handler)
    assert len(ticks) == 3  # it stopped at the error
    assert not rclpy.ok()  # and shut down
    err = capfd.readouterr().err
    assert 'plant: the state overflowed at step 7: the loop diverged; stopping' in err
    assert 'Traceback' not in err


def test_a_parameter_no_node_reads_is_named_in_a_warning(ros_node):
    """ROS 2 ignores an undeclared parameter; a misspelt one would go unnoticed."""
    from blockroots_ros.demo import executable
    import threading
    namespace = unique_namespace()
    process = subprocess.Popen([executable('block_observer'), '--ros-args', '--params-file',
                                config_path('two_link_robot'), '-r', f'__ns:={namespace}',
                                '-p', 'forgeting:=0.98'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(process.stdout), daemon=True)
    reader.start()
    try:
        # the warning, not the node's appearance in the graph: the node is in the graph
        # before it has warned, and a SIGINT then ended it before the warning (CI, once)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any('is read by no node' in line
                                                      for line in list(lines)):
            time.sleep(0.05)
        assert spin_until(ros_node, lambda: ('block_observer', namespace) in set(
            ros_node.get_node_names_and_namespaces()), 30)
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=10)
        reader.join(timeout=10)
    output = ''.join(lines)
    assert process.returncode == 0
    assert ("parameter 'forgeting' is read by no node of blockroots_ros and is ignored; did "
            "you mean 'forgetting'?") in output
    assert output.count('is read by no node') == 1  # the file's own names are all known


def test_malformed_messages_are_dropped_and_counted(ros_node):
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable
    from blockroots_ros.nodes.common import LOOP_QOS, vector_message
    namespace = unique_namespace()
    process = subprocess.Popen([executable('block_root_controller'), '--ros-args',
                                '--params-file', config_path('two_link_robot'),
                                '-r', f'__ns:={namespace}'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    publisher = ros_node.create_publisher(JointState, f'{namespace}/state', LOOP_QOS)
    reference = ros_node.create_publisher(JointState, f'{namespace}/r', LOOP_QOS)
    parameters = ros_node.create_publisher(JointState, f'{namespace}/parameters', LOOP_QOS)
    try:
        assert spin_until(ros_node, lambda: all(
            topic.get_subscription_count() > 0 for topic in (publisher, reference, parameters)),
            30)
        parameters.publish(b'\x00\x01\x00\x00' + b'\xff' * 9)  # garbled CDR bytes
        publisher.publish(vector_message(0, 0.05, ['x1', 'x2'], [1.0, 2.0]))  # wrong length
        reference.publish(vector_message(0, 0.05, ['y1', 'y2'], [float('nan'), 0.0]))
        bad = vector_message(0, 0.05, ['x1', 'x2', 'x3', 'x4'], [0.0] * 4)
        bad.header.stamp.nanosec = 7  # not a multiple of T
        publisher.publish(bad)
        spin_until(ros_node, lambda: False, 1.5)
        assert process.poll() is None, 'the node crashed on a malformed message'
    finally:
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=10)
    assert 'dropped a malformed state (1 so far)' in output
    assert 'dropped a malformed r' in output
    assert 'dropped a malformed parameters (1 so far)' in output
    assert 'Traceback' not in output


def test_plant_simulator_runs_the_nonlinear_arm(ros_node):
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable
    from blockroots_ros.nodes.common import LOOP_QOS
    namespace = unique_namespace()
    process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                config_path('two_link_arm'), '-r', f'__ns:={namespace}', '-p',
                                'wait_for_subscribers:=1', '-p', 'lockstep_timeout:=0.01'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    received = []
    ros_node.create_subscription(JointState, f'{namespace}/y', received.append, LOOP_QOS)
    try:
        assert spin_until(ros_node, lambda: len(received) >= 20, 30)
    finally:
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=10)
    assert 'two_link_arm' in output and list(received[0].name) == ['theta1', 'theta2']


@pytest.mark.parametrize('steps, warned', [(20, True), (0, False), (60, False)])
def test_the_plant_warns_of_a_switch_after_its_last_step(ros_node, capfd, steps, warned):
    from rclpy.parameter import Parameter

    from blockroots_ros.nodes.plant_simulator import PlantSimulatorNode
    node = PlantSimulatorNode(namespace=unique_namespace(), parameter_overrides=[
        Parameter('schedule', value=['unstable_real@50']), Parameter('steps', value=steps)])
    node.destroy_node()
    message = 'plant switches at steps [50] come after the last sample (19); they never happen'
    assert (message in capfd.readouterr().err) == warned


def test_the_plant_snr_changes_at_run_time_as_if_the_plant_were_made_with_it(ros_node):
    """``ros2 param set .../plant_simulator snr_db 40`` scales the noise of the running plant
    to that of the plant made at 40 dB (the core's ``set_noise_scale``)."""
    from rclpy.parameter import Parameter

    from blockroots_ros.core.plants import two_link_robot
    from blockroots_ros.nodes.plant_simulator import PlantSimulatorNode
    node = PlantSimulatorNode(namespace=unique_namespace(), parameter_overrides=[
        Parameter('seed', value=3), Parameter('snr_db', value=30.0)])
    try:
        np.testing.assert_allclose(node.plant.H, two_link_robot(snr_db=30.0, seed=3).H,
                                   rtol=1e-12, atol=0)
        for snr_db in (40.0, 20.0):
            assert node.set_parameters([Parameter('snr_db', value=snr_db)])[0].successful
            np.testing.assert_allclose(node.plant.H, two_link_robot(snr_db=snr_db, seed=3).H,
                                       rtol=1e-12, atol=0)
    finally:
        node.destroy_node()


@pytest.mark.parametrize('name, arguments, message', [
    ('plant_simulator', ['-p', 'snr_db:=500.0'], 'Parameter snr_db out of range Min: -20.0, '
                                                 'Max: 120.0'),
    ('ml_identifier', ['-p', 'forgetting:=fast'], "Trying to set parameter 'forgetting' to "
                                                  "'fast' of type 'STRING'"),
    ('mcap_replay', ['-p', 'rate:=-1.0'], 'Parameter rate out of range'),
    ('block_observer', ['-r', '__ns:=/bad name'], "Couldn't parse remap rule"),
])
def test_a_start_up_argument_rclpy_refuses_is_an_error_not_a_traceback(name, arguments,
                                                                         message):
    """Out of a descriptor's range, of the wrong type, or not a valid rule: exit 2."""
    from blockroots_ros.demo import executable
    result = subprocess.run([executable(name), '--ros-args', *arguments],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'error: ' in result.stderr and message in result.stderr
    assert 'Traceback' not in result.stderr


def test_the_identifier_logs_a_change_threshold_a_fitting_model_would_pass(ros_node, capfd):
    """The core's FalseAlarmWarning reaches the node's log, at start-up and at run time."""
    from rclpy.parameter import Parameter

    from blockroots_ros.nodes.ml_identifier import MlIdentifierNode
    node = MlIdentifierNode(namespace=unique_namespace(), parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('change_threshold', value=2.5)])
    try:
        started = capfd.readouterr().err
        results = node.set_parameters([Parameter('change_threshold', value=3.0),
                                       Parameter('change_threshold', value=8.0)])
        set_later = capfd.readouterr().err
    finally:
        node.destroy_node()
    assert all(result.successful for result in results)
    assert node.estimator.change_threshold == 8.0
    assert '[WARN]' in started and 'change_threshold 2.5: with p = 2 outputs' in started
    assert 'change_threshold 3: with p = 2 outputs' in set_later  # the 8 draws none
    assert 'change_threshold 8' not in set_later


def test_identifier_refuses_a_change_threshold_at_or_below_p_at_start_up():
    """The detector's statistic averages p = 2 while the model fits: 2.0 would restart always."""
    from blockroots_ros.demo import executable
    result = subprocess.run([executable('ml_identifier'), '--ros-args', '--params-file',
                             config_path('two_link_robot'), '-r', f'__ns:={unique_namespace()}',
                             '-p', 'change_threshold:=2.0'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'change_threshold 2 must exceed the number of outputs p = 2' in result.stderr


@pytest.mark.parametrize('config, sample_time, refused', [
    ('armax_example', '0.05', 'sample_time is 0.05 s but the plant armax_example has T = 1 s'),
    ('quadruple_tank', '5.0', None)])
def test_plant_simulator_stamps_with_its_plants_own_sample_time(ros_node, config, sample_time,
                                                                refused):
    """The nodes match messages by their stamps ``k T``; another T would stall the loop.

    The quadruple tank is a plant file (``config/quadruple_tank_plant.yaml``, T = 5 s) that
    its parameter file names from the share folder.
    """
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step
    namespace = unique_namespace()
    process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                config_path(config), '-r', f'__ns:={namespace}', '-p',
                                f'sample_time:={sample_time}', '-p', 'wait_for_subscribers:=1',
                                '-p', 'lockstep_timeout:=0.01'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    received = []
    ros_node.create_subscription(JointState, f'{namespace}/y', received.append, LOOP_QOS)
    try:
        if refused:
            output, _ = process.communicate(timeout=60)
            assert process.returncode == 2 and refused in output
            return
        assert spin_until(ros_node, lambda: len(received) >= 5, 30)
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            process.communicate(timeout=10)
    steps = [stamp_step(message.header.stamp, float(sample_time)) for message in received[:5]]
    assert steps == list(range(5))


def test_real_time_plant_keeps_its_period_and_reports_it(ros_node):
    from diagnostic_msgs.msg import DiagnosticArray

    from blockroots_ros.demo import executable, stop_processes
    namespace = unique_namespace()
    samples = 200
    process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                config_path('jet'), '-r', f'__ns:={namespace}', '-p',
                                'mode:=realtime', '-p', 'sample_time:=0.01', '-p',
                                f'steps:={samples}', '-p', 'wait_for_subscribers:=0'])
    reports = []

    def on_diagnostics(message):
        for status in message.status:
            if status.name == f'{namespace}/plant_simulator: loop':
                reports.append({item.key: item.value for item in status.values})

    ros_node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    try:
        assert spin_until(ros_node, lambda: reports and reports[-1]['done'] == 'True', 60)
    finally:
        stop_processes([process])
    final = reports[-1]
    assert final['mode'] == 'realtime' and float(final['step']) == samples
    # a steady 100 Hz timer: the median period is T; a few late steps on a shared machine
    # are allowed, a lost phase (every step counted late) is not
    np.testing.assert_allclose(float(final['period_ms_median']), 10.0, atol=0.5)
    assert float(final['missed_deadlines']) <= 0.05 * samples
    # each missed-deadline event has its wall-clock window; an event counts 1 or more
    windows = [tuple(map(float, item.split(':')))
               for item in final['missed_deadline_windows'].split()]
    assert len(windows) <= float(final['missed_deadlines'])
    assert (len(windows) == 0) == (float(final['missed_deadlines']) == 0)
    assert all(start <= end for start, end in windows)
    assert 'round_trip_ms_p50' not in final  # no controller: u never came
    assert float(final['held_inputs']) == samples  # so every step held the last input


def fifo_allowed() -> bool:
    """Whether this process may put a thread in the ``SCHED_FIFO`` class."""
    probe = subprocess.run([sys.executable, '-c', 'import os; os.sched_setscheduler('
                            '0, os.SCHED_FIFO, os.sched_param(1))'], capture_output=True)
    return probe.returncode == 0


def test_real_time_starts_once_the_loop_is_connected(ros_node):
    # the plant's threads take its nice and, where allowed, its SCHED_FIFO priority
    fifo_priority = 5 if fifo_allowed() else 0
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step
    namespace = unique_namespace()
    process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                config_path('jet'), '-r', f'__ns:={namespace}', '-p',
                                'mode:=realtime', '-p', 'sample_time:=0.01', '-p',
                                'wait_for_subscribers:=1', '-p', 'nice:=3', '-p',
                                f'realtime_priority:={fifo_priority}'])
    outputs = []
    ros_node.create_subscription(JointState, f'{namespace}/y', outputs.append, LOOP_QOS)
    try:
        # y has its subscriber, but no controller publishes u yet: no step
        assert not spin_until(ros_node, lambda: outputs, 3.0)
        ros_node.create_publisher(JointState, f'{namespace}/u', LOOP_QOS)
        assert spin_until(ros_node, lambda: len(outputs) >= 10, 30)
        threads = os.listdir(f'/proc/{process.pid}/task')
        assert {os.getpriority(os.PRIO_PROCESS, int(thread)) for thread in threads} == {3}
        if fifo_priority:
            assert {os.sched_getscheduler(int(thread)) for thread in threads} == {os.SCHED_FIFO}
            assert {os.sched_getparam(int(thread)).sched_priority for thread in threads} == {
                fifo_priority}
    finally:
        stop_processes([process])
    assert stamp_step(outputs[0].header.stamp, 0.01) == 0


def test_real_time_loop_closes_on_the_chosen_solvents(ros_node, tmp_path):
    """The robot's four nodes in real time (T = 0.05 s): the solvents are chosen on a
    worker thread, and the loop closes only once that choice is in, on its gains.

    Before the choice the controller designs on unit-vector solvents, whose K_FB is
    several times larger on this plant; the bound is computed here, from the offline
    loop on the same configuration (synchronous choice), halfway between the two in
    ratio.
    """
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import start_nodes, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS, named_values, stamp_step
    parameters = load_parameters(config_path('two_link_robot'))
    plant = build_plant(parameters)
    engine = build_controller(parameters, plant)
    reference = build_reference(parameters, 1500, plant.p)
    norms = []  # |K_FB| of the design in use or on hold, and whether the loop is closed
    for k in range(1500):
        plant.step(engine.step(plant.output(), reference[k]))
        design = engine.controller.design
        if design is not None:
            norms.append((engine.controller.closed_loop, np.linalg.norm(design.K)))
        if engine.controller.closed_loop:
            break
    assert norms[-1][0], 'the offline loop did not close'
    unit_norm, chosen_norm = norms[-2][1], norms[-1][1]
    assert unit_norm > 2 * chosen_norm  # the two designs are told apart
    bound = np.sqrt(unit_norm * chosen_norm)

    namespace = unique_namespace()
    gains, outputs = {}, {}
    ros_node.create_subscription(JointState, f'{namespace}/gains', lambda m: gains.__setitem__(
        stamp_step(m.header.stamp, 0.05), named_values(m)), LOOP_QOS)
    ros_node.create_subscription(JointState, f'{namespace}/y', lambda m: outputs.__setitem__(
        stamp_step(m.header.stamp, 0.05), np.array(m.position)), LOOP_QOS)
    processes = start_nodes(config_path('two_link_robot'), namespace, 100000,
                            log_dir=str(tmp_path), y_subscribers=3, mode='realtime')
    closed_at = []

    def closed_and_run_on():
        if not closed_at:
            closed_at.extend(sorted(k for k, g in gains.items() if g['status/closed_loop'])[:1])
        return bool(closed_at) and max(gains) >= closed_at[0] + 200

    try:
        # the offline loop closes at 480; 1500 steps are 75 s
        assert spin_until(ros_node, closed_and_run_on, 100), 'the loop did not close'
    finally:
        stop_processes(processes)
    first = closed_at[0]
    K_first = [value for name, value in gains[first].items() if name.startswith('K_FB')]
    print(f'offline: |K_FB| {unit_norm:.0f} on unit vectors, {chosen_norm:.0f} chosen; real '
          f'time: closed at {first} with {np.linalg.norm(K_first):.0f} (bound {bound:.0f})')
    assert np.linalg.norm(K_first) < bound
    assert all(g['status/closed_loop'] for k, g in gains.items() if k >= first)
    after = np.array([y for k, y in outputs.items() if k >= first])
    amplitude = max(parameters['reference_amplitude'])
    assert len(after) >= 150 and np.abs(after).max() < 3 * amplitude  # bounded, not diverging
    log = (tmp_path / 'block_root_controller.log').read_text()
    assert 'Traceback' not in log


def test_the_plant_reports_the_input_it_applied_when_one_came_late(ros_node):
    """Real time: a u(k) that has not come by the next tick leaves the last input held,
    and u_applied(k) says so; the identifier and the observer learn from u_applied."""
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step, vector_message
    namespace = unique_namespace()
    process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                config_path('two_link_robot'), '-r', f'__ns:={namespace}',
                                '-p', 'mode:=realtime', '-p', 'steps:=30', '-p',
                                'wait_for_subscribers:=1'])
    publisher = ros_node.create_publisher(JointState, f'{namespace}/u', LOOP_QOS)
    withheld = {5, 6, 12}  # the controller "misses" these: no u(k) at all
    applied = {}

    def on_output(message):
        step = stamp_step(message.header.stamp, 0.05)
        if step not in withheld:
            publisher.publish(vector_message(step, 0.05, ['u1', 'u2'], [float(step), -1.0],
                                             'effort'))

    ros_node.create_subscription(JointState, f'{namespace}/y', on_output, LOOP_QOS)
    ros_node.create_subscription(JointState, f'{namespace}/u_applied', lambda m: applied.
                                 __setitem__(stamp_step(m.header.stamp, 0.05), m.effort[0]),
                                 LOOP_QOS)
    try:
        assert spin_until(ros_node, lambda: len(applied) >= 29, 30)
    finally:
        stop_processes([process])
    # each step applied its own u(k), or the newest earlier one the plant had when u(k)
    # had not come by the next tick (on a loaded machine a u can come late and be held)
    sequence = [applied[k] for k in range(29)]
    print('applied:', sequence)
    assert all(value <= k for k, value in enumerate(sequence))  # never one from the future
    assert sequence == sorted(sequence)  # never an older one than before
    assert not withheld & set(sequence)  # never sent, never applied
    assert applied[5] == applied[6] == 4.0 or applied[4] < 4.0  # u(4) held over 5 and 6
    assert sum(value == k for k, value in enumerate(sequence)) >= 20


def test_a_plant_simulator_whose_plant_overflows_exits_1_and_says_why(ros_node, tmp_path):
    """A plant file that switches at step 3 to eigenvalues of 50: with u = 0 its state
    passes the range of floating point by step 190, and the node stops there, with no
    traceback."""
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step, vector_message
    plant_file = tmp_path / 'runaway.yaml'
    plant_file.write_text(
        'name: runaway\ntype: state_space\ncontinuous: false\ndt: 5.0\n'
        'A: [[0.5, 0, 1, 0], [0, 0.5, 0, 1], [0, 0, 0.5, 0], [0, 0, 0, 0.5]]\n'
        'B: [[1, 0], [0, 1], [1, 0], [0, 1]]\nC: [[1, 0, 0, 0], [0, 1, 0, 0]]\nsnr_db: 30\n'
        'schedule:\n  - step: 3\n    label: runaway\n'
        '    A: [[50, 0, 1, 0], [0, 50, 0, 1], [0, 0, 50, 0], [0, 0, 0, 50]]\n')
    namespace = unique_namespace()
    log = tmp_path / 'plant_simulator.log'
    with open(log, 'w', encoding='utf-8') as output:
        process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                    config_path('quadruple_tank'), '-r', f'__ns:={namespace}',
                                    '-p', f'plant:={plant_file}', '-p', 'wait_for_subscribers:=1'],
                                   stdout=output, stderr=subprocess.STDOUT)
    publisher = ros_node.create_publisher(JointState, f'{namespace}/u', LOOP_QOS)
    steps = []

    def on_output(message):
        steps.append(stamp_step(message.header.stamp, 5.0))
        publisher.publish(vector_message(steps[-1], 5.0, ['u1', 'u2'], [0.0, 0.0], 'effort'))

    ros_node.create_subscription(JointState, f'{namespace}/y', on_output, LOOP_QOS)
    try:
        assert spin_until(ros_node, lambda: process.poll() is not None, 60), 'still running'
    finally:
        stop_processes([process])
    text = log.read_text()
    print(f'last y at step {steps[-1]}:', text.strip().splitlines()[-1])
    assert process.returncode == 1
    assert 100 < steps[-1] < 200 and steps == list(range(len(steps)))
    assert f'runaway: the state overflowed at step {steps[-1]}' in text
    assert 'the loop diverged; stopping' in text and 'Traceback' not in text


def test_executor_choice_is_checked():
    from blockroots_ros.core.exceptions import ConfigError
    from blockroots_ros.nodes.common import make_executor
    with pytest.raises(ConfigError, match='BLOCKROOTS_EXECUTOR must be one of events, single'):
        make_executor('threads')


@pytest.mark.parametrize('offered, reliable, latched', [
    (['loop'], True, True),
    (['loop', 'volatile'], True, False),
    (['loop', 'best_effort'], False, True),
])
def test_the_logger_subscribes_with_what_every_writer_offers(offered, reliable, latched):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from blockroots_ros.nodes.common import LOOP_QOS
    from blockroots_ros.nodes.mcap_logger import recording_qos
    profiles = {'loop': LOOP_QOS,
                'volatile': QoSProfile(depth=10),
                'best_effort': QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                                          durability=DurabilityPolicy.TRANSIENT_LOCAL)}
    qos = recording_qos([profiles[name] for name in offered])
    assert (qos.reliability == ReliabilityPolicy.RELIABLE) == reliable
    assert (qos.durability == DurabilityPolicy.TRANSIENT_LOCAL) == latched
    assert qos.depth == LOOP_QOS.depth


def test_lockstep_waits_longer_for_the_first_input(ros_node):
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS
    namespace = unique_namespace()
    process = subprocess.Popen([executable('plant_simulator'), '--ros-args', '--params-file',
                                config_path('two_link_robot'), '-r', f'__ns:={namespace}', '-p',
                                'wait_for_subscribers:=1', '-p', 'lockstep_timeout:=0.05', '-p',
                                'startup_timeout:=1.5'])
    arrivals = []
    ros_node.create_subscription(JointState, f'{namespace}/y',
                                 lambda _: arrivals.append(time.monotonic()), LOOP_QOS)
    try:
        assert spin_until(ros_node, lambda: len(arrivals) >= 4, 30)
    finally:
        stop_processes([process])
    # nobody sends u: u(0) is awaited startup_timeout, later inputs lockstep_timeout
    assert arrivals[1] - arrivals[0] >= 1.4
    assert max(np.diff(arrivals[1:4])) < 1.0


@pytest.mark.parametrize('parameters_first', [True, False])
def test_a_gains_message_holds_the_counts_taken_before_its_samples_input(ros_node,
                                                                        parameters_first):
    """Sample k's ``gains`` are taken right after ``adapt(k)``, whether ``x_bar(k)`` came
    before ``parameters(k)`` or after, so its saturation count is that of samples 0 to
    k-1 either way. (Until 2026-12-22 it was 0 to k when ``x_bar(k)`` came first.)"""
    from rclpy.parameter import Parameter

    from blockroots_ros.nodes.block_root_controller import BlockRootControllerNode
    from blockroots_ros.nodes.joint_state_wire import WireSample
    from blockroots_ros.nodes.ml_identifier import parameter_names
    node = BlockRootControllerNode(namespace=unique_namespace(), parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('estimate_delay', value=0),
        Parameter('u_min', value=[-0.1, -0.1]), Parameter('u_max', value=[0.1, 0.1])])
    try:
        gains, inputs = [], []
        node.gain_publisher.publish = lambda step, values: gains.append(
            (step, dict(zip(node.gain_names, values))))
        node.u_publisher.publish = lambda step, values: inputs.append((step, values))
        names = parameter_names(2, 2, 2)
        estimate = dict.fromkeys(names, 0.0)  # not ready: the loop stays open on any model
        estimate['status/xi_estimate'] = 1.0
        for k in range(3):
            stamp = k * 50_000_000  # k T, T = 0.05 s
            model = (node.on_parameters, WireSample(
                stamp, names, np.array([estimate[name] for name in names])))
            rest = [(callback, WireSample(stamp, (), np.zeros(size))) for callback, size in (
                (node.on_state, 4), (node.on_innovation, 2), (node.on_reference, 2))]
            for callback, sample in [model] + rest if parameters_first else rest + [model]:
                callback(sample)
        # the start-up PRBS of 1 against limits of 0.1: every sample saturates
        assert [step for step, _ in inputs] == [0, 1, 2]
        np.testing.assert_allclose(np.abs([u for _, u in inputs]), 0.1, rtol=0, atol=1e-15)
        assert [step for step, _ in gains] == [0, 1, 2]
        assert [values['status/saturated_steps'] for _, values in gains] == [0, 1, 2]
        assert node.controller.counters.saturated_steps == 3
    finally:
        node.destroy_node()


def test_parameters_are_read_by_name_and_from_logs_without_the_restart_count(rng):
    """``status/restarts`` came on 2026-12-22: a logged ``parameters`` message without it
    still gives its model and status; one without another entry is refused."""
    from blockroots_ros.core import example2_model
    from blockroots_ros.nodes.block_observer import model_from_message
    from blockroots_ros.nodes.joint_state_wire import WireSample
    from blockroots_ros.nodes.ml_identifier import parameter_names
    names = parameter_names(2, 2, 2)
    assert 'status/restarts' in names
    model = example2_model()
    values = dict(zip(names, np.zeros(len(names))))
    values.update(zip(names[:24], model.theta))
    values.update({'status/ready': 1.0, 'status/xi_estimate': 0.003, 'status/restarts': 2.0})
    ours = model_from_message(WireSample(0, names, np.array(list(values.values()))), 2, 2, 2)
    older = [name for name in reversed(names) if name != 'status/restarts']
    logged = model_from_message(WireSample(0, tuple(older), np.array(
        [values[name] for name in older])), 2, 2, 2)
    for parsed in (ours, logged):
        np.testing.assert_array_equal(parsed[0].theta, model.theta)
        assert parsed[1].ready and parsed[1].xi_estimate == 0.003 and not parsed[1].unstable
    incomplete = [name for name in names if name != 'status/ready']
    assert model_from_message(WireSample(0, tuple(incomplete), np.array(
        [values[name] for name in incomplete])), 2, 2, 2) is None


def test_the_identifiers_restart_service_restarts_it_with_the_next_sample(ros_node, capfd):
    """``~/restart`` (``std_srvs/srv/Trigger``, as ``ros2 service call`` sends it) between
    ``y(299)`` and ``y(300)``: the published estimates are those of a
    :class:`RecursiveArmax` whose ``request_restart()`` came there, and not those of one
    left alone. Example 2's process, warm-started at 240, change detection off."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    from blockroots_ros.core import RecursiveArmax, example2_data, relative_parameter_error
    from blockroots_ros.nodes.joint_state_wire import WireSample
    from blockroots_ros.nodes.ml_identifier import MlIdentifierNode
    namespace = unique_namespace()
    node = MlIdentifierNode(namespace=namespace, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('warmup', value=240),
        Parameter('change_threshold', value=0.0)])
    executor = SingleThreadedExecutor()
    try:
        published = {}
        node.publisher.publish = lambda step, values: published.update({step: values.copy()})
        # as `ros2 service list -t` finds it
        assert spin_until(ros_node, lambda: (f'{namespace}/ml_identifier/restart',
                                             ['std_srvs/srv/Trigger']) in
                          ros_node.get_service_names_and_types(), 10)
        executor.add_node(node)
        executor.add_node(ros_node)
        client = ros_node.create_client(Trigger, f'{namespace}/ml_identifier/restart')
        assert client.wait_for_service(timeout_sec=10)
        data = example2_data(np.random.default_rng(7), samples=600)
        settings = dict(warmup=240, dt=node.dt, restart_covariance=DEFAULTS[
            'restart_covariance'], batch_checks=DEFAULTS['batch_checks'])
        requested, alone = RecursiveArmax(2, 2, 2, **settings), RecursiveArmax(2, 2, 2, **settings)
        responses = []
        for k in range(600):
            if k == 300:
                for _ in range(2):  # the second call finds the restart already requested
                    future = client.call_async(Trigger.Request())
                    executor.spin_until_future_complete(future, timeout_sec=10)
                    responses.append(future.result())
                requested.request_restart()
            stamp = round(k * node.dt * 1e9)
            if k:
                node.on_input(WireSample(round((k - 1) * node.dt * 1e9), (), data.u[k - 1]))
            node.on_output(WireSample(stamp, (), data.y[k]))
            previous = data.u[k - 1] if k else np.zeros(2)
            requested.update(data.y[k], previous)
            alone.update(data.y[k], previous)
            np.testing.assert_allclose(published[k][:24], requested.theta, rtol=1e-12,
                                       atol=1e-14)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert all(response.success for response in responses)
    assert [response.message.endswith('k >= 300') for response in responses] == [True, False]
    assert responses[1].message.endswith('k >= 300 (already requested)')
    assert node.estimator.restarts == node.estimator.requested_restarts == 1
    assert relative_parameter_error(alone.theta, published[599][:24]) > 1e-3
    log = capfd.readouterr().err  # the restart is logged once, as asked for, not detected
    assert log.count('y(300): the estimator restarts from its current estimate, as '
                     '~/restart asked (1 restarts so far)') == 1
    assert 'signals a change' not in log


@pytest.mark.parametrize('sim_time', [True, False])
@pytest.mark.parametrize('node_module, node_class, executor_of', [
    ('block_root_controller', 'BlockRootControllerNode',
     lambda node: node.controller.solvent_executor),  # the solvent choices
    ('ml_identifier', 'MlIdentifierNode', lambda node: node.estimator.fit_executor),  # fits
])
def test_slow_work_runs_off_the_loop_only_in_real_time(ros_node, sim_time, node_module,
                                                        node_class, executor_of):
    import importlib

    from rclpy.parameter import Parameter

    from blockroots_ros.nodes.common import DaemonExecutor
    node_type = getattr(importlib.import_module(f'blockroots_ros.nodes.{node_module}'),
                        node_class)
    node = node_type(namespace=unique_namespace(),
                     parameter_overrides=[Parameter('use_sim_time', value=sim_time)])
    try:
        executor = executor_of(node)
        if sim_time:
            assert executor is None  # lockstep: in line, deterministic
        else:
            assert isinstance(executor, DaemonExecutor)
    finally:
        node.destroy_node()


def readme_parameter_table():
    """The README's table of node parameters: node -> (runtime names, read-only names).

    The backticked words of each column; values such as `rml` or `clip` among them are
    no parameter's name, and the comparison below leaves them out.
    """
    import re
    text = (ROOT / 'README.md').read_text()
    header = '| node | changeable at run time | read-only |'
    rows = text[text.index(header):].split('\n\n', 1)[0].splitlines()[2:]
    table = {}
    for row in rows:
        cells = re.split(r'(?<!\\)\|', row)[1:-1]
        node, runtime, read_only = (set(re.findall(r'`([^`]+)`', cell)) for cell in cells)
        table[node.pop()] = (runtime, read_only)
    return table


@pytest.mark.parametrize('node_module, node_class, one_of_its_names', [
    ('plant_simulator', 'PlantSimulatorNode', 'outputs'),
    ('ml_identifier', 'MlIdentifierNode', 'outputs'),
    ('block_observer', 'BlockObserverNode', 'outputs'),
    ('block_root_controller', 'BlockRootControllerNode', 'outputs'),
    ('mcap_logger', 'McapLoggerNode', 'flush_interval'),
    ('mcap_replay', 'McapReplayNode', 'paused'),
])
def test_the_readme_lists_each_nodes_parameters_in_the_right_column(ros_node, tmp_path,
                                                                     node_module, node_class,
                                                                     one_of_its_names):
    """What ``ros2 param describe`` would say of each parameter, against the README."""
    import importlib

    from rclpy.parameter import Parameter
    node_type = getattr(importlib.import_module(f'blockroots_ros.nodes.{node_module}'),
                        node_class)
    overrides = []
    if node_module.startswith('mcap_'):  # the logger writes a file, the replay reads one
        from conftest import write_counting_log
        path = tmp_path / 'parameters.mcap'
        if node_module == 'mcap_replay':
            write_counting_log(path, 3)
        overrides = [Parameter('path', value=str(path))]
    node = node_type(namespace=unique_namespace(), parameter_overrides=overrides)
    try:
        names = [name for name in node.list_parameters([], 0).names  # 0: every depth
                 if name not in ('use_sim_time', 'start_type_description_service')
                 and not name.startswith('qos_overrides.')]
        descriptors = node.describe_parameters(names)
    finally:
        node.destroy_node()
    assert one_of_its_names in names  # the listing works
    runtime = {name for name, d in zip(names, descriptors) if not d.read_only}
    read_only = {name for name, d in zip(names, descriptors) if d.read_only}
    listed_runtime, listed_read_only = readme_parameter_table()[node_module]
    assert runtime == listed_runtime & set(names)
    assert read_only == listed_read_only & set(names)


def test_the_controllers_rechoice_settings_are_runtime_parameters(ros_node):
    """``rechoose_change`` and ``rechoose_interval`` reach the core controller at start-up
    and when set later; a value out of range is refused and the old one kept."""
    from rclpy.parameter import Parameter

    from blockroots_ros.nodes.block_root_controller import BlockRootControllerNode
    node = BlockRootControllerNode(namespace=unique_namespace(), parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('rechoose_interval', value=20)])
    try:
        controller = node.controller
        assert controller.rechoose_interval == 20 and controller.rechoose_change == 0.1
        descriptors = node.describe_parameters(['rechoose_change', 'rechoose_interval'])
        assert not any(descriptor.read_only for descriptor in descriptors)
        assert descriptors[1].integer_range[0].from_value == 1
        for name, value in (('rechoose_interval', 0), ('rechoose_change', -0.1),
                            ('rechoose_change', float('nan')), ('rechoose_interval', 2.5)):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, (name, value)
        assert controller.rechoose_interval == 20 and controller.rechoose_change == 0.1
        results = node.set_parameters([Parameter('rechoose_interval', value=5),
                                       Parameter('rechoose_change', value=float('inf'))])
        assert all(result.successful for result in results)
        assert controller.rechoose_interval == 5 and controller.rechoose_change == float('inf')
    finally:
        node.destroy_node()


@pytest.mark.skipif(not fifo_allowed(), reason='SCHED_FIFO not permitted here')
def test_daemon_executor_runs_its_work_in_the_normal_class_under_a_real_time_caller():
    import threading

    from blockroots_ros.nodes.common import DaemonExecutor
    policies = {}

    def real_time_caller():
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(5))
        policies['caller'] = os.sched_getscheduler(0)
        future = DaemonExecutor().submit(lambda: os.sched_getscheduler(0))
        policies['worker'] = future.result(timeout=10)

    thread = threading.Thread(target=real_time_caller)
    thread.start()
    thread.join(10)
    assert policies == {'caller': os.SCHED_FIFO, 'worker': os.SCHED_OTHER}


def test_daemon_executor_hands_back_results_and_errors_without_holding_up_exit():
    import threading

    from blockroots_ros.nodes.common import DaemonExecutor
    executor = DaemonExecutor()
    seen = []

    def work(value):
        seen.append(threading.current_thread().daemon)
        return value * 2

    assert executor.submit(work, 21).result(timeout=10) == 42
    assert seen == [True]
    failing = executor.submit(lambda: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        failing.result(timeout=10)
