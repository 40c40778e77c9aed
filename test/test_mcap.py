"""MCAP logging, replay, recovery and reading of foreign or broken files (no rosbag2)."""

import os
import signal
import subprocess
import time
import uuid

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from blockroots_ros.config import config_path, load_parameters  # noqa: E402
from blockroots_ros.mcap_io import (  # noqa: E402
    McapFileError,
    McapLog,
    read_messages,
    recover,
    summary,
)

from conftest import write_counting_log  # noqa: E402

LOOP = ('y', 'u', 'u_applied', 'r', 'state', 'innovation', 'parameters', 'gains', 'observer_gain')


@pytest.fixture(scope='module')
def demo_run(tmp_path_factory):
    from blockroots_ros.demo import run_demo
    out = tmp_path_factory.mktemp('demo')
    namespace = '/m' + uuid.uuid4().hex[:6]
    result = run_demo(400, str(out), namespace=namespace, progress=False)
    return out, namespace, result


def test_every_published_message_is_in_the_file(demo_run):
    out, namespace, result = demo_run
    facts = summary(str(out / 'run.mcap'))
    # with estimate_delay 1 the controller designs the gains of sample 400 (on
    # parameters(399)) as soon as u(399) is out, before it learns the run is over
    delay = load_parameters(config_path('two_link_robot'))['estimate_delay']
    for topic in LOOP:
        expected = 400 + delay if topic == 'gains' else 400
        assert facts[f'{namespace}/{topic}']['count'] == expected, topic
        assert facts[f'{namespace}/{topic}']['type'] == 'sensor_msgs/msg/JointState'
        assert 'reliability: 1' in facts[f'{namespace}/{topic}']['qos']
    assert facts['/clock']['count'] == 400
    assert facts[f'{namespace}/true_parameters']['count'] == 1
    assert result['message_counts']['u'] == 400


def test_the_launch_files_recording_begins_with_the_first_sample(tmp_path):
    """``record:=FILE``: the launch plan's nodes as processes, as ``ros2 launch`` starts them.

    The plant waits for the logger (one more reader of ``y``): without it, nothing
    is published; once it runs, the file holds every sample from 0, more than the
    1000 that the writers' transient-local history would let a late logger catch up on.
    """
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable, stop_processes
    from blockroots_ros.launch_plan import loop_plan, ros_arguments
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step
    namespace = '/r' + uuid.uuid4().hex[:6]
    record, steps = tmp_path / 'run.mcap', 1200
    plan = loop_plan(config_path('two_link_robot'), steps=steps, record=str(record))
    assert plan[-1].executable == 'mcap_logger'

    def start(node):
        log = open(tmp_path / f'{node.executable}.log', 'w', encoding='utf-8')
        return subprocess.Popen([executable(node.executable)] + ros_arguments(node, namespace),
                                stdout=log, stderr=subprocess.STDOUT)

    rclpy.init()
    watcher = rclpy.create_node('launch_watcher')  # reads u only: not one of y's readers
    inputs = []
    watcher.create_subscription(JointState, f'{namespace}/u', lambda message: inputs.append(
        stamp_step(message.header.stamp, 0.05)), LOOP_QOS)
    processes = [start(node) for node in plan[:-1]]
    try:
        deadline = time.monotonic() + 30
        while watcher.count_publishers(f'{namespace}/u') == 0 and time.monotonic() < deadline:
            rclpy.spin_once(watcher, timeout_sec=0.1)
        assert watcher.count_publishers(f'{namespace}/u') == 1, 'the controller did not start'
        waited_until = time.monotonic() + 3.0
        while time.monotonic() < waited_until:
            rclpy.spin_once(watcher, timeout_sec=0.1)
        assert inputs == [], 'the loop started without its logger'
        processes.append(start(plan[-1]))
        deadline = time.monotonic() + 120
        while len(inputs) < steps and time.monotonic() < deadline:
            rclpy.spin_once(watcher, timeout_sec=0.1)
    finally:
        codes = stop_processes(processes)  # the logger last
        watcher.destroy_node()
        rclpy.try_shutdown()
    assert inputs == list(range(steps))
    assert codes == [0] * len(plan)
    facts = summary(str(record))
    for topic in ('y', 'u', 'u_applied', 'r', 'state', 'innovation', 'parameters',
                  'observer_gain'):
        assert facts[f'{namespace}/{topic}']['count'] == steps, topic
    assert facts['/clock']['count'] == steps
    recorded = [stamp_step(m.message.header.stamp, 0.05)
                for m in read_messages(str(record), [f'{namespace}/y'])]
    assert recorded == list(range(steps))


def test_decoded_values_equal_the_published_ones(demo_run):
    out, namespace, _ = demo_run
    signals = np.load(out / 'signals.npz')
    y = np.array([m.message.position for m in read_messages(str(out / 'run.mcap'),
                                                            [f'{namespace}/y'])])
    u = np.array([m.message.effort for m in read_messages(str(out / 'run.mcap'),
                                                          [f'{namespace}/u'])])
    np.testing.assert_array_equal(y, signals['y'])
    np.testing.assert_array_equal(u, signals['u'])
    applied = np.array([m.message.effort for m in read_messages(
        str(out / 'run.mcap'), [f'{namespace}/u_applied'])])
    np.testing.assert_array_equal(applied, u)  # lockstep, no timeout: each u is applied


def test_file_follows_the_ros2_profile(demo_run):
    from mcap.reader import make_reader
    out, namespace, _ = demo_run
    with open(out / 'run.mcap', 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        info = reader.get_summary()
    assert header.profile == 'ros2'
    schema = next(s for s in info.schemas.values() if s.name == 'sensor_msgs/msg/JointState')
    assert schema.encoding == 'ros2msg'
    text = schema.data.decode()
    assert 'MSG: std_msgs/Header' in text and 'MSG: builtin_interfaces/Time' in text
    assert all(c.message_encoding == 'cdr' for c in info.channels.values())
    assert info.statistics.chunk_count >= 1 and info.chunk_indexes
    assert all(index.compression == 'zstd' for index in info.chunk_indexes)


def test_another_reader_decodes_every_message(demo_run):
    """mcap-ros2-support parses our ros2msg schemas with its own CDR decoder (no rclpy)."""
    from mcap_ros2.reader import read_ros2_messages
    out, namespace, _ = demo_run
    decoded = [message for message in read_ros2_messages(str(out / 'run.mcap'))]
    total = sum(fact['count'] for fact in summary(str(out / 'run.mcap')).values())
    assert len(decoded) == total
    first_y = next(m for m in decoded if m.channel.topic == f'{namespace}/y')
    assert list(first_y.ros_msg.name) == ['theta1', 'theta2']


def test_report_reads_the_log_like_the_demo(demo_run, tmp_path):
    import json

    from blockroots_ros.report import main
    out, _, result = demo_run
    assert main([str(out / 'run.mcap'), '--out', str(tmp_path), '--refit']) == 0
    report = json.loads((tmp_path / 'summary.json').read_text())
    for key in ('xi_final', 'tracking_rms', 'gain_updates', 'closed_at', 'rejected_designs',
                'solvent_choices', 'saturated_steps', 'protected_steps',
                'identifier_restarts'):
        assert report[key] == result[key], key
    # the log holds gains(400) (estimate_delay 1), with the whole run's saturation counts;
    # the loop is still open at 400, before any solvent choice (test_nodes checks counts)
    assert result['saturated_steps'] == 0 and result['solvent_choices'] == 0
    assert report['refit']['converged']
    assert (tmp_path / 'report.png').stat().st_size > 10000


def test_replay_into_a_fresh_identifier_gives_the_same_estimates(demo_run):
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step
    out, namespace, _ = demo_run
    fresh = '/r' + uuid.uuid4().hex[:6]
    recorded = {stamp_step(m.message.header.stamp, 0.05): np.array(m.message.position)
                for m in read_messages(str(out / 'run.mcap'), [f'{namespace}/parameters'])}
    rclpy.init()
    node = rclpy.create_node('replay_checker')
    estimates = {}
    node.create_subscription(JointState, f'{fresh}/parameters', lambda m: estimates.__setitem__(
        stamp_step(m.header.stamp, 0.05), np.array(m.position)), LOOP_QOS)
    # in simulation mode, as in the demo, the batch fits run in line, so every estimate is
    # the recorded one (in real time the recursion goes on while a fit runs, and a fit
    # put off but gone on from, see RecursiveArmax's warmup, would come in later)
    identifier = subprocess.Popen([executable('ml_identifier'), '--ros-args', '--params-file',
                                   config_path('two_link_robot'), '-p', 'use_sim_time:=true',
                                   '-r', f'__ns:={fresh}',
                                   '-r', f'y:={namespace}/y',
                                   '-r', f'u_applied:={namespace}/u_applied'])
    replay = subprocess.Popen([executable('mcap_replay'), '--ros-args', '-p',
                               f'path:={out / "run.mcap"}', '-p', 'rate:=0.0', '-p',
                               f'topics:=["{namespace}/y", "{namespace}/u_applied"]', '-p',
                               'publish_clock:=false', '-r', f'__ns:={fresh}'])
    try:
        deadline = time.monotonic() + 60
        while len(estimates) < 400 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        stop_processes([replay, identifier])
        node.destroy_node()
        rclpy.try_shutdown()
    assert len(estimates) == 400
    for step in range(400):
        np.testing.assert_array_equal(estimates[step], recorded[step])


def test_sigkill_loses_at_most_the_last_flush_interval(tmp_path):
    from sensor_msgs.msg import JointState

    from blockroots_ros.demo import executable
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step, vector_message
    namespace = '/k' + uuid.uuid4().hex[:6]
    path = tmp_path / 'killed.mcap'
    interval = 0.2
    logger = subprocess.Popen([executable('mcap_logger'), '--ros-args', '-r',
                               f'__ns:={namespace}', '-p', f'path:={path}', '-p',
                               f'flush_interval:={interval}', '-p', 'topics:=["y"]'])
    rclpy.init()
    node = rclpy.create_node('kill_publisher')
    publisher = node.create_publisher(JointState, f'{namespace}/y', LOOP_QOS)
    sent = []
    try:
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        for k in range(600):
            publisher.publish(vector_message(k, 0.05, ['a'], [float(k)]))
            sent.append(time.monotonic())
            time.sleep(0.005)
        killed_at = time.monotonic()
        os.kill(logger.pid, signal.SIGKILL)
        logger.wait(timeout=10)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    with pytest.raises(McapFileError, match='recover'):
        summary(str(path))
    counts = recover(str(path), str(tmp_path / 'recovered.mcap')).counts
    kept = [stamp_step(m.message.header.stamp, 0.05) for m in
            read_messages(str(tmp_path / 'recovered.mcap'))]
    before_last_flush = sum(1 for moment in sent if moment < killed_at - interval - 0.1)
    print(f'sent {len(sent)}, recovered {len(kept)}, due by the last flush {before_last_flush}')
    assert kept == list(range(len(kept)))  # in order, nothing missing inside
    assert len(kept) >= before_last_flush
    assert counts[f'{namespace}/y'] == len(kept)


def test_a_file_from_another_writer_is_read_or_refused_clearly(tmp_path):
    from mcap_ros2.writer import Writer as Ros2Writer
    from sensor_msgs.msg import JointState  # noqa: F401

    from blockroots_ros.mcap_io import message_definition
    path = tmp_path / 'foreign.mcap'
    with open(path, 'wb') as stream:
        writer = Ros2Writer(stream)
        joint = writer.register_msgdef('sensor_msgs/msg/JointState',
                                       message_definition('sensor_msgs/msg/JointState'))
        weird = writer.register_msgdef('custom_pkg/msg/Weird', 'int32 a\n')
        for k in range(5):
            writer.write_message('y', joint, {'header': {'stamp': {'sec': k, 'nanosec': 0},
                                                         'frame_id': ''},
                                              'name': ['a'], 'position': [float(k)],
                                              'velocity': [], 'effort': []}, log_time=k)
            writer.write_message('weird', weird, {'a': k}, log_time=k)
        writer.finish()
    facts = summary(str(path))
    assert facts['y']['count'] == 5 and facts['weird']['type'] == 'custom_pkg/msg/Weird'
    values = [m.message.position[0] for m in read_messages(str(path), ['y'])]
    assert values == [0.0, 1.0, 2.0, 3.0, 4.0]
    with pytest.raises(McapFileError, match='custom_pkg/msg/Weird is not installed'):
        list(read_messages(str(path), ['weird']))


def test_truncated_and_corrupt_files_give_clear_errors(tmp_path):
    good = tmp_path / 'good.mcap'
    write_counting_log(good, 300, flush_every=50)
    assert summary(str(good))['y']['count'] == 300
    truncated = tmp_path / 'truncated.mcap'
    data = good.read_bytes()
    truncated.write_bytes(data[:len(data) // 2])
    with pytest.raises(McapFileError, match='recover'):
        summary(str(truncated))
    with pytest.raises(McapFileError, match='truncated or corrupt'):
        list(read_messages(str(truncated)))
    rescued = recover(str(truncated), str(tmp_path / 'rescued.mcap'))
    assert 0 < rescued.counts['y'] < 300
    assert 0 < rescued.damaged_at <= len(data) // 2 and rescued.damage
    assert rescued.orphan_messages == 0
    assert summary(str(tmp_path / 'rescued.mcap'))['y']['count'] == rescued.counts['y']
    # a complete file reads to its end
    whole = recover(str(good), str(tmp_path / 'whole.mcap'))
    assert whole.counts == {'y': 300} and whole.damaged_at is None and whole.damage == ''
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(os.urandom(5000))
    with pytest.raises(McapFileError):
        summary(str(garbage))
    with pytest.raises(McapFileError, match='nothing readable'):
        recover(str(garbage), str(tmp_path / 'nothing.mcap'))
    with pytest.raises(McapFileError, match='cannot open'):
        summary(str(tmp_path / 'missing.mcap'))
    # the damaged file is the only copy: never written over, also through a link
    original = truncated.read_bytes()
    link = tmp_path / 'link.mcap'
    link.symlink_to(truncated)
    for target in (truncated, link):
        with pytest.raises(McapFileError, match='is the file to recover; write the rescued '
                                                'copy to another file'):
            recover(str(truncated), str(target))
    assert truncated.read_bytes() == original
    # nor is an earlier rescue, or any other file, unless asked to
    earlier = (tmp_path / 'rescued.mcap').read_bytes()
    with pytest.raises(McapFileError, match='rescued.mcap exists; give another path, or '
                                            'overwrite it on purpose'):
        recover(str(truncated), str(tmp_path / 'rescued.mcap'))
    assert (tmp_path / 'rescued.mcap').read_bytes() == earlier
    again = recover(str(truncated), str(tmp_path / 'rescued.mcap'), overwrite=True)
    assert again.counts == rescued.counts
    with pytest.raises(McapFileError, match='cannot write .*no_folder/rescued.mcap'):
        recover(str(truncated), str(tmp_path / 'no_folder' / 'rescued.mcap'))


def test_command_line(tmp_path):
    import sys
    result = subprocess.run([sys.executable, '-m', 'blockroots_ros.mcap_io', 'info',
                             str(tmp_path / 'missing.mcap')], capture_output=True, text=True)
    assert result.returncode == 1 and 'cannot open' in result.stderr


def test_command_line_recover_reports_the_damage_and_keeps_an_existing_target(tmp_path):
    import sys
    good = tmp_path / 'good.mcap'
    write_counting_log(good, 200)
    damaged = tmp_path / 'damaged.mcap'
    damaged.write_bytes(good.read_bytes()[:good.stat().st_size * 2 // 3])
    command = [sys.executable, '-m', 'blockroots_ros.mcap_io', 'recover', str(damaged),
               str(tmp_path / 'out.mcap')]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert 'is damaged from byte' in result.stdout and 'wrote' in result.stdout
    written = (tmp_path / 'out.mcap').read_bytes()
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 1 and 'out.mcap exists' in result.stderr
    assert (tmp_path / 'out.mcap').read_bytes() == written
    result = subprocess.run(command + ['--overwrite'], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_report_refuses_a_parameter_file_of_another_sample_time(demo_run, tmp_path, capsys):
    """The robot's log (T = 0.05 s) read with Example 2's file (T = 1 s) is not misread."""
    from blockroots_ros.report import main
    out, _, _ = demo_run
    assert main([str(out / 'run.mcap'), '--out', str(tmp_path), '--params-file',
                 config_path('armax_example')]) == 1
    assert 'stamped 0.05 s apart, not at multiples of T = 1 s' in capsys.readouterr().err


def test_report_refuses_the_parameter_file_of_another_plant(demo_run, tmp_path, capsys):
    """The jet's file has the robot's T, but the log's /diagnostics name the robot."""
    from blockroots_ros.report import main
    out, _, _ = demo_run
    assert main([str(out / 'run.mcap'), '--out', str(tmp_path), '--params-file',
                 config_path('jet')]) == 1
    assert 'was recorded with the plant two_link_robot (its /diagnostics), not jet' in \
        capsys.readouterr().err
    assert not (tmp_path / 'summary.json').exists()


@pytest.mark.parametrize('command', ['report', 'demo'])
def test_an_out_folder_that_cannot_be_made_ends_the_command_first(command, tmp_path, capsys):
    import importlib
    main = importlib.import_module(f'blockroots_ros.{command}').main
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    arguments = ['--out', str(blocker / 'run')]
    if command == 'report':
        arguments.insert(0, str(tmp_path / 'missing.mcap'))  # not read: the folder comes first
    with pytest.raises(SystemExit) as exit_info:
        main(arguments)
    assert exit_info.value.code == 2
    assert f'--out {blocker / "run"}: cannot create the folder: Not a directory' in \
        capsys.readouterr().err


def test_report_of_a_log_without_outputs_names_what_it_holds(tmp_path):
    from rclpy.serialization import serialize_message

    from blockroots_ros.nodes.common import vector_message
    from blockroots_ros.report import record_from_mcap
    path = tmp_path / 'inputs_only.mcap'
    log = McapLog(str(path))
    log.add_channel('/loop/u', 'sensor_msgs/msg/JointState')
    for k in range(10):
        log.write('/loop/u', serialize_message(vector_message(k, 0.05, ['a'], [float(k)],
                                                                'effort')), k, k)
    log.close()
    with pytest.raises(McapFileError, match='holds no y messages, only /loop/u'):
        record_from_mcap(str(path))


def test_a_recording_is_never_written_over_unless_asked(tmp_path):
    from rclpy.serialization import serialize_message

    from blockroots_ros.demo import executable
    from blockroots_ros.nodes.common import vector_message
    path = tmp_path / 'first.mcap'
    log = McapLog(str(path))
    log.add_channel('y', 'sensor_msgs/msg/JointState')
    log.write('y', serialize_message(vector_message(0, 0.05, ['a'], [1.0])), 0, 0)
    log.close()
    recorded = path.read_bytes()
    with pytest.raises(McapFileError, match=r'first.mcap exists; give another path, or '
                                            r'overwrite it on purpose'):
        McapLog(str(path))
    result = subprocess.run([executable('mcap_logger'), '--ros-args', '-r',
                             f'__ns:=/o{uuid.uuid4().hex[:6]}', '-p', f'path:={path}'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0 and 'first.mcap exists' in result.stdout + result.stderr
    assert path.read_bytes() == recorded
    McapLog(str(path), overwrite=True).close()  # asked for: an empty recording
    assert summary(str(path)) == {}
    with pytest.raises(McapFileError, match='cannot write .*first.mcap/inner.mcap'):
        McapLog(str(path / 'inner.mcap'))


def test_the_logger_refuses_a_topic_list_that_names_nothing(tmp_path):
    from rclpy.parameter import Parameter

    from blockroots_ros.core.exceptions import ConfigError
    from blockroots_ros.nodes.mcap_logger import McapLoggerNode
    path = tmp_path / 'nothing.mcap'
    rclpy.init()
    try:
        with pytest.raises(ConfigError, match="topics names no topic; give topic names, or "
                                              "'\\*' for all"):
            McapLoggerNode(namespace='/e' + uuid.uuid4().hex[:6], parameter_overrides=[
                Parameter('path', value=str(path)), Parameter('topics', value=['', ''])])
    finally:
        rclpy.try_shutdown()
    assert not path.exists()  # refused before the file was made


def replay_to_a_reader(namespace, path, **parameters):
    """A replay node of ``path`` and a reader of its ``y`` on one executor.

    Returns ``replay, reader, executor, received``, the last the positions read.
    """
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from blockroots_ros.nodes.common import LOOP_QOS, make_executor
    from blockroots_ros.nodes.mcap_replay import McapReplayNode
    replay = McapReplayNode(namespace=namespace, parameter_overrides=[
        Parameter('path', value=str(path))] + [Parameter(name, value=value)
                                               for name, value in parameters.items()])
    reader = rclpy.create_node('replay_reader', namespace=namespace)
    received = []
    reader.create_subscription(JointState, 'y', lambda m: received.append(m.position[0]),
                               LOOP_QOS)
    executor = make_executor('single')
    executor.add_node(replay)
    executor.add_node(reader)
    return replay, reader, executor, received


def test_replay_plays_each_message_once_and_refuses_an_offset_past_the_end(tmp_path):
    from rclpy.parameter import Parameter

    from blockroots_ros.nodes.mcap_replay import McapReplayNode
    path = tmp_path / 'counting.mcap'
    write_counting_log(path, 50)  # log times 0..49 ns
    namespace = '/p' + uuid.uuid4().hex[:6]
    rclpy.init()
    try:
        with pytest.raises(McapFileError, match=r'start_offset 1 s is past the last message of '
                                                r'.*counting.mcap, 4.9e-08 s after its first'):
            McapReplayNode(namespace=namespace, parameter_overrides=[
                Parameter('path', value=str(path)), Parameter('start_offset', value=1.0)])
        replay, reader, executor, received = replay_to_a_reader(namespace, path, rate=0.0)
        deadline = time.monotonic() + 20
        while not (replay.finished and len(received) == 50) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):  # nothing more comes
            executor.spin_once(timeout_sec=0.01)
        executor.shutdown()
        replay.destroy_node()
        reader.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert replay.finished and replay.published == 50
    assert received == [float(k) for k in range(50)]


@pytest.mark.parametrize('rate', [0.5, 2.0])
def test_playback_clock_goes_on_from_where_it_is_after_a_change_or_a_pause(rate):
    from blockroots_ros.nodes.mcap_replay import PlaybackClock
    clock = PlaybackClock(rate)
    clock.restart(10.0)
    np.testing.assert_allclose(clock.position(12.0), 2 * rate, rtol=1e-12)
    clock.change(12.0, reached=0.0, rate=3.0, paused=False)  # faster from 2 rate on
    np.testing.assert_allclose(clock.position(13.0), 2 * rate + 3.0, rtol=1e-12)
    clock.change(13.0, reached=0.0, rate=3.0, paused=True)
    assert clock.position(13.0) == clock.position(500.0) == pytest.approx(2 * rate + 3.0)
    clock.change(500.0, reached=0.0, rate=3.0, paused=False)  # the pause took no log time
    np.testing.assert_allclose(clock.position(501.0), 2 * rate + 6.0, rtol=1e-12)
    clock.restart(600.0)  # a new loop
    np.testing.assert_allclose(clock.position(601.0), 3.0, rtol=1e-12)


def test_playback_clock_at_rate_0_plays_everything_and_is_slowed_from_the_last_message():
    from blockroots_ros.nodes.mcap_replay import PlaybackClock
    clock = PlaybackClock(0.0)
    clock.restart(5.0)
    assert clock.position(5.0) == np.inf
    clock.change(6.0, reached=7.5, rate=1.0, paused=False)  # 7.5 s into the log played
    np.testing.assert_allclose(clock.position(8.0), 9.5, rtol=1e-12)
    clock.change(8.0, reached=9.0, rate=0.0, paused=True)  # paused at rate 0 stands still
    assert clock.position(100.0) == pytest.approx(9.5)
    clock.change(100.0, reached=9.0, rate=0.0, paused=False)
    assert clock.position(100.0) == np.inf
    started_paused = PlaybackClock(1.0, paused=True)
    started_paused.restart(0.0)
    assert started_paused.position(50.0) == 0.0


def test_replay_rate_and_pause_change_at_run_time_and_nothing_is_lost_or_repeated(tmp_path):
    """What ``ros2 param set /mcap_replay paused true`` or ``rate 1000`` does mid-play."""
    from rclpy.parameter import Parameter

    path = tmp_path / 'slow.mcap'
    write_counting_log(path, 50, spacing_ns=10 ** 10)  # one message every 10 s of log time
    namespace = '/q' + uuid.uuid4().hex[:6]
    rclpy.init()
    try:
        replay, reader, executor, received = replay_to_a_reader(namespace, path, paused=True)

        def spin(seconds, until=lambda: False):
            deadline = time.monotonic() + seconds
            while not until() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)

        def set_parameters(**values):
            results = replay.set_parameters([Parameter(name, value=value)
                                             for name, value in values.items()])
            return [result.successful for result in results]

        try:
            spin(1.0)
            started_paused = list(received)  # reader matched, nothing played
            assert set_parameters(paused=False) == [True]
            spin(10.0, lambda: received)
            spin(0.3)
            first = list(received)  # at rate 1 the next is 10 s away
            assert set_parameters(paused=True, rate=1000.0) == [True, True]
            spin(0.6)
            while_paused = list(received)  # 0.6 s at rate 1000 would be 600 s of log
            refused = set_parameters(rate=-1.0)
            assert set_parameters(paused=False) == [True]
            spin(20.0, lambda: replay.finished)
            spin(0.2)
        finally:
            executor.shutdown()
            replay.destroy_node()
            reader.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert started_paused == []
    assert first == [0.0] and while_paused == [0.0]
    assert refused == [False] and replay.playback.rate == 1000.0
    assert received == [float(k) for k in range(50)] and replay.published == 50
