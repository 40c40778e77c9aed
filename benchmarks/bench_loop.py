"""Lockstep loop rate and step latency of the 4-process loop beside a bare 4-hop echo chain.

Run with ``make bench`` or ``python benchmarks/bench_loop.py``. In one run it measures

1. a bare rclpy echo chain: this process publishes a JointState, three relay
   processes pass it on, and it comes back here (4 hops, the same QoS and
   message type as the loop), one message at a time;
2. the 4-process self-tuning loop on the two-link robot in lockstep: the
   time per step (between successive ``y(k)`` at a monitor) and ``y(k) -> u(k)``,
   once bare (a probe on ``y`` and ``u`` only) and once as ``make demo`` runs it
   (with the full monitor and the MCAP logger in the demo process);
3. real-time mode: the jet sampled at 100 Hz for ``--realtime-seconds`` (60 by
   default), counting missed deadlines and the jitter of the sample period.
"""

import argparse
import os
import subprocess
import sys
import time
import uuid

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def echo_chain(samples: int):
    import rclpy
    from sensor_msgs.msg import JointState

    from blockroots_ros.nodes.common import LOOP_QOS, vector_message
    namespace = '/echo' + uuid.uuid4().hex[:6]
    topics = [f'{namespace}/hop{i}' for i in range(4)]
    relays = [subprocess.Popen([sys.executable, os.path.join(HERE, 'echo_relay.py'), topics[i],
                                topics[i + 1] if i < 3 else f'{namespace}/back', f'relay{i}'])
              for i in range(1, 4)]
    rclpy.init()
    node = rclpy.create_node('echo_source')
    publisher = node.create_publisher(JointState, topics[1], LOOP_QOS)
    received = []
    node.create_subscription(JointState, f'{namespace}/back', received.append, LOOP_QOS)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() == 0 or node.count_publishers(
            f'{namespace}/back') == 0:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise RuntimeError('echo chain did not connect')
    time.sleep(1.0)  # let every hop match
    durations = []
    for k in range(samples + 50):
        start = time.perf_counter()
        publisher.publish(vector_message(k, 0.05, ['a', 'b'], [float(k), 0.0]))
        while len(received) <= k:
            rclpy.spin_once(node, timeout_sec=1.0)
        if k >= 50:
            durations.append(time.perf_counter() - start)
    node.destroy_node()
    rclpy.try_shutdown()
    from blockroots_ros.demo import stop_processes
    stop_processes(relays)
    return np.array(durations) * 1e3


def lockstep_loop(steps: int):
    import tempfile

    from blockroots_ros.demo import run_demo
    with tempfile.TemporaryDirectory() as out:
        summary = run_demo(steps, out, namespace='/bench' + uuid.uuid4().hex[:6], progress=False)
        signals = np.load(os.path.join(out, 'signals.npz'))
        del signals
    return summary


def bare_loop(steps: int):
    """The four nodes alone, watched only on ``y`` and ``u`` (no logger, no full monitor)."""
    import rclpy
    from sensor_msgs.msg import JointState

    from blockroots_ros.config import config_path
    from blockroots_ros.demo import start_nodes, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS, stamp_step
    namespace = '/bare' + uuid.uuid4().hex[:6]
    rclpy.init()
    node = rclpy.create_node('bare_probe')
    y_time, u_time = {}, {}
    node.create_subscription(JointState, f'{namespace}/y', lambda m: y_time.setdefault(
        stamp_step(m.header.stamp, 0.05), time.perf_counter()), LOOP_QOS)
    node.create_subscription(JointState, f'{namespace}/u', lambda m: u_time.setdefault(
        stamp_step(m.header.stamp, 0.05), time.perf_counter()), LOOP_QOS)
    processes = start_nodes(config_path('two_link_robot'), namespace, steps, y_subscribers=3)
    deadline = time.monotonic() + 600
    while len(u_time) < steps and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    stop_processes(processes)
    node.destroy_node()
    rclpy.try_shutdown()
    common = sorted(set(y_time) & set(u_time))
    latency = np.array([u_time[k] - y_time[k] for k in common]) * 1e3
    starts = np.array([y_time[k] for k in sorted(y_time)])
    return np.diff(starts) * 1e3, latency


def realtime(seconds: float):
    import rclpy
    from sensor_msgs.msg import JointState

    from blockroots_ros.config import config_path
    from blockroots_ros.demo import start_nodes, stop_processes
    from blockroots_ros.nodes.common import LOOP_QOS
    namespace = '/rt' + uuid.uuid4().hex[:6]
    extra = {'plant_simulator': ['-p', 'mode:=realtime', '-p', 'sample_time:=0.01']}
    extra.update({name: ['-p', 'sample_time:=0.01', '-p', 'use_sim_time:=false']
                  for name in ('ml_identifier', 'block_observer', 'block_root_controller')})
    processes = start_nodes(config_path('jet'), namespace, int(seconds * 100), extra,
                            y_subscribers=2)
    rclpy.init()
    node = rclpy.create_node('rt_monitor')
    arrivals = []
    node.create_subscription(JointState, f'{namespace}/y',
                             lambda _: arrivals.append(time.perf_counter()), LOOP_QOS)
    end = time.monotonic() + seconds + 15
    while time.monotonic() < end and len(arrivals) < seconds * 100:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    stop_processes(processes)
    log = ''
    periods = np.diff(np.array(arrivals)) * 1e3
    return periods, log


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=2000)
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--realtime-seconds', type=float, default=60.0)
    options = parser.parse_args()
    from blockroots_ros.ros_env import ensure_local_ros_env
    ensure_local_ros_env()
    chain = echo_chain(options.samples)
    periods, latency = bare_loop(options.steps)
    loop = lockstep_loop(options.steps)
    step_ms = 1e3 / loop['loop_rate_hz']
    print(f'bare 4-hop echo chain ({options.samples} round trips): median '
          f'{np.median(chain):.2f} ms, p99 {np.percentile(chain, 99):.2f} ms')
    print(f'4-process lockstep loop ({options.steps} steps): {loop["loop_rate_hz"]:.0f} steps/s '
          f'= {step_ms:.2f} ms per step; y(k) -> u(k) median {loop["latency_ms_p50"]:.2f} ms, '
          f'p99 {loop["latency_ms_p99"]:.2f} ms')
    print(f'ratio: mean loop step / median echo round trip = {step_ms / np.median(chain):.2f}; '
          f'median y->u / median echo = {loop["latency_ms_p50"] / np.median(chain):.2f} '
          '(target <= 1.5)')
    print(f'bare loop (the 4 nodes, probed on y and u only; {options.steps} steps): step '
          f'median {np.median(periods):.2f} ms, p99 {np.percentile(periods, 99):.2f} ms; '
          f'y -> u median {np.median(latency):.2f} ms; ratio step / echo = '
          f'{np.median(periods) / np.median(chain):.2f}')
    if options.realtime_seconds > 0:
        periods, _ = realtime(options.realtime_seconds)
        late = int(np.sum(periods > 15.0))
        print(f'real time, jet at 100 Hz for {options.realtime_seconds:g} s: {periods.size + 1} '
              f'samples, period median {np.median(periods):.3f} ms, jitter p99 '
              f'{np.percentile(np.abs(periods - 10.0), 99):.3f} ms, {late} periods over 15 ms')


if __name__ == '__main__':
    main()
