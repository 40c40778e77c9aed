"""Lockstep loop rate and step latency of the 4-process loop beside a bare 4-hop echo chain.

Run with ``make bench`` or ``python benchmarks/bench_loop.py``. In one run it measures

1. a bare rclpy echo chain: this process publishes a JointState, three relay
   processes pass it on, and it comes back here (4 hops, the same QoS and
   message type as the loop), one message at a time; once with plain rclpy's
   SingleThreadedExecutor and once with the EventsExecutor our nodes use;
2. the 4-process self-tuning loop on the two-link robot in lockstep: the time
   per step and ``y(k) -> u(k)``, bare (the four nodes alone, timed by the plant,
   which reports on ``/diagnostics``). Steps 1 and 2 alternate for ``--rounds``
   rounds, so that a change in the machine's load falls on both sides of the
   ratio, which is of the medians over the rounds (each round's is printed too);
3. the loop once as ``make demo`` runs it (with the full monitor and the MCAP
   logger in the demo process);
4. real-time mode: the jet sampled at 100 Hz for ``--realtime-seconds`` (60 by
   default), with the plant at ``--realtime-nice`` (-10), or in the
   ``SCHED_FIFO`` class at ``--realtime-priority`` (50; 0 for none; the other
   three nodes at ``--realtime-loop-priority``, 0 by default), on a machine
   that ``--realtime-load N`` fills with N processes that only spin: the plant's missed
   deadlines, late steps and the jitter of its sample period. Beside it a
   process that only sleeps 1 ms at a time, at the same priority, records when it
   wakes more than 10 ms late; a missed deadline in one of those windows is a
   stall of the whole machine (the hypervisor or the host), which no scheduling
   inside this VM can prevent.
"""

import argparse
import os
import subprocess
import sys
import time
import uuid

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def echo_chain(samples: int, executor_kind: str):
    """Round trips through three relay processes, all spinning ``executor_kind``."""
    import rclpy
    from sensor_msgs.msg import JointState

    from blockroots_ros.nodes.common import LOOP_QOS, make_executor, vector_message
    namespace = '/echo' + uuid.uuid4().hex[:6]
    topics = [f'{namespace}/hop{i}' for i in range(4)]
    relays = [subprocess.Popen([sys.executable, os.path.join(HERE, 'echo_relay.py'), topics[i],
                                topics[i + 1] if i < 3 else f'{namespace}/back', f'relay{i}',
                                executor_kind])
              for i in range(1, 4)]
    rclpy.init()
    node = rclpy.create_node('echo_source')
    executor = make_executor(executor_kind)
    executor.add_node(node)
    publisher = node.create_publisher(JointState, topics[1], LOOP_QOS)
    received = []
    node.create_subscription(JointState, f'{namespace}/back', received.append, LOOP_QOS)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() == 0 or node.count_publishers(
            f'{namespace}/back') == 0:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise RuntimeError('echo chain did not connect')
    time.sleep(1.0)  # let every hop match
    durations = []
    relay_cpu = [cpu_seconds(relay.pid) for relay in relays]
    for k in range(samples + 50):
        start = time.perf_counter()
        publisher.publish(vector_message(k, 0.05, ['a', 'b'], [float(k), 0.0]))
        while len(received) <= k:
            executor.spin_once(timeout_sec=1.0)
        if k >= 50:
            durations.append(time.perf_counter() - start)
    relay_cpu = [(cpu_seconds(relay.pid) - before) / (samples + 50)
                 for relay, before in zip(relays, relay_cpu)]
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    from blockroots_ros.demo import stop_processes
    stop_processes(relays)
    return np.array(durations) * 1e3, float(np.mean(relay_cpu)) * 1e3


def lockstep_loop(steps: int):
    import tempfile

    from blockroots_ros.demo import run_demo
    with tempfile.TemporaryDirectory() as out:
        return run_demo(steps, out, namespace='/bench' + uuid.uuid4().hex[:6], progress=False)


def plant_diagnostics(namespace: str, start, timeout: float,
                      cpu_from_step: int = 1000) -> dict:
    """Start the processes (``start()`` returns them), wait for the plant's final
    ``/diagnostics`` report, stop them, and return the report's values as floats.

    The listener is up before ``start()``, so that matching it cannot stall the
    plant's first steps.

    With them, ``cpu_ms_per_step/<executable>``: each process's CPU per sample from
    the first report at or after ``cpu_from_step`` to the end.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from blockroots_ros.demo import stop_processes
    from blockroots_ros.nodes.common import make_executor
    from blockroots_ros.nodes.plant_simulator import loop_report, parse_windows
    rclpy.init()
    node = rclpy.create_node('bench_diagnostics')
    executor = make_executor()
    executor.add_node(node)
    final, baseline = {}, {}

    def on_diagnostics(message):
        values = loop_report(message, f'{namespace}/plant_simulator')
        if values is None:
            return
        if not baseline and float(values['step']) >= cpu_from_step:
            baseline.update(step=float(values['step']),
                            cpu=[cpu_seconds(process.pid) for process in processes])
        if values.get('done') == 'True':
            final.update(values)
            steps = float(values['step']) - baseline.get('step', values['step'])
            if steps > 0:  # none when the run ends at cpu_from_step (a short --steps)
                for process, before in zip(processes, baseline['cpu']):
                    name = os.path.basename(process.args[0])
                    final[f'cpu_ms_per_step/{name}'] = \
                        (cpu_seconds(process.pid) - before) / steps * 1e3

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    processes = start()
    deadline = time.monotonic() + timeout
    while not final and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    stop_processes(processes)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    if not final:
        raise RuntimeError(f'no final diagnostics from {namespace}/plant_simulator')
    report = {key: float(value) for key, value in final.items()
              if key not in ('mode', 'done', 'missed_deadline_windows')}
    report['missed_deadline_windows'] = parse_windows(final.get('missed_deadline_windows', ''))
    return report


def bare_loop(steps: int) -> dict:
    """The four nodes alone; the plant's own /diagnostics give the step times."""
    from blockroots_ros.config import config_path
    from blockroots_ros.demo import start_nodes
    namespace = '/bare' + uuid.uuid4().hex[:6]
    return plant_diagnostics(namespace, lambda: start_nodes(
        config_path('two_link_robot'), namespace, steps, y_subscribers=2), 600)


#: A process that only sleeps 1 ms at a time and records every wake-up later than
#: ``threshold`` seconds: when it and the plant stall at the same moment, the machine
#: stalled (the hypervisor or the host), not the loop.
STALL_WATCHER = """
import os, sys, time
nice, priority = int(sys.argv[1]), int(sys.argv[4])
threshold, seconds = float(sys.argv[2]), float(sys.argv[3])
try:
    os.setpriority(os.PRIO_PROCESS, 0, nice)
    if priority:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
except OSError:
    pass
last, end = time.monotonic(), time.monotonic() + seconds
while last < end:
    time.sleep(0.001)
    now = time.monotonic()
    if now - last > threshold:  # printed at once: the watcher is killed when the run ends
        offset = time.time() - now
        print(f'{last + offset:.3f}:{now + offset:.3f}', flush=True)
    last = now
"""


def start_stall_watcher(seconds: float, nice: int, threshold: float,
                        priority: int = 0) -> subprocess.Popen:
    """Start :data:`STALL_WATCHER` for ``seconds`` at ``nice`` (``SCHED_FIFO`` ``priority``)."""
    return subprocess.Popen([sys.executable, '-c', STALL_WATCHER, str(nice), str(threshold),
                             str(seconds), str(priority)], stdout=subprocess.PIPE, text=True)


def stall_windows(watcher: subprocess.Popen) -> list:
    """Stop the watcher; the ``(start, end)`` wall-clock windows it slept too long in."""
    watcher.kill()
    output, _ = watcher.communicate(timeout=60)
    from blockroots_ros.nodes.plant_simulator import parse_windows
    return parse_windows(output)


def overlapping(windows: list, others: list, slack: float = 0.005) -> int:
    """How many of ``windows`` overlap one of ``others`` (within ``slack`` seconds)."""
    return sum(any(start <= other_end + slack and other_start <= end + slack
                   for other_start, other_end in others) for start, end in windows)


def realtime(seconds: float, nice: int = 0, solvent_choice: str = 'robust',
             priority: int = 0, loop_priority: int = 0) -> dict:
    """The jet in real time at 100 Hz; the plant's /diagnostics report its deadlines."""
    from blockroots_ros.config import config_path
    from blockroots_ros.demo import start_nodes
    namespace = '/rt' + uuid.uuid4().hex[:6]
    extra = {'plant_simulator': ['-p', 'sample_time:=0.01', '-p', f'nice:={nice}', '-p',
                                 f'realtime_priority:={priority}']}
    extra.update({name: ['-p', 'sample_time:=0.01', '-p', f'realtime_priority:={loop_priority}']
                  for name in ('ml_identifier', 'block_observer', 'block_root_controller')})
    # the config's smallest-gain solvents take seconds of CPU per choice (on a worker
    # thread), on one of the two cores the plant needs: by default this times the loop
    # with the fast robust choice
    extra['block_root_controller'] += ['-p', f'solvent_choice:={solvent_choice}']
    return plant_diagnostics(namespace, lambda: start_nodes(
        config_path('jet'), namespace, int(seconds * 100), extra, y_subscribers=2,
        mode='realtime'),
        seconds + 30)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (``/proc/<pid>/stat``)."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as stat:
        fields = stat.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def steal_ticks() -> int:
    """The machine's CPU ticks stolen by the hypervisor so far (``/proc/stat``), or 0."""
    try:
        with open('/proc/stat', encoding='ascii') as stat:
            fields = stat.readline().split()
        return int(fields[8])
    except (OSError, IndexError, ValueError):
        return 0


def lockstep_against_echo_chains(options) -> None:
    """The echo chains, the bare lockstep loop and the demo loop, and their ratios."""
    kinds = {'single': 'SingleThreadedExecutor, plain rclpy',
             'events': 'EventsExecutor, as our nodes'}
    chains = {kind: [] for kind in kinds}
    relay_cpu = {kind: [] for kind in kinds}
    bares = []
    # interleaved, so that a change in the machine's load falls on both sides of the ratio
    for round_ in range(options.rounds):
        for kind in kinds:
            trips, cpu = echo_chain(options.samples, kind)
            chains[kind].append(np.median(trips))
            relay_cpu[kind].append(cpu)
        bares.append(bare_loop(options.steps))
        print(f'round {round_ + 1}: echo chain median {chains["single"][-1]:.2f} ms (single), '
              f'{chains["events"][-1]:.2f} ms (events); bare loop step median '
              f'{bares[-1]["period_ms_median"]:.2f} ms, ratio to the single chain '
              f'{bares[-1]["period_ms_median"] / chains["single"][-1]:.2f}', flush=True)
    loop = lockstep_loop(options.steps)
    demo_step = 1e3 / loop['loop_rate_hz']

    def over_rounds(key):
        return float(np.median([bare[key] for bare in bares]))

    step = over_rounds('period_ms_median')
    round_steps = ', '.join(f'{bare["period_ms_median"]:.2f}' for bare in bares)
    for kind, label in kinds.items():
        print(f'bare 4-hop echo chain, {label} ({options.rounds} x {options.samples} round '
              f'trips): median {np.median(chains[kind]):.2f} ms (rounds '
              f'{", ".join(f"{value:.2f}" for value in chains[kind])}); '
              f'{np.median(relay_cpu[kind]):.2f} ms of CPU per message in a relay')
    print(f'bare loop (the 4 nodes alone, timed by the plant; {options.rounds} x {options.steps}'
          f' steps): step median {step:.2f} ms (rounds '
          f'{round_steps}), '
          f'mean {1e3 / over_rounds("step_rate_hz"):.2f} ms; y(k) published -> u(k) received '
          f'median {over_rounds("round_trip_ms_p50"):.2f} ms, p99 '
          f'{over_rounds("round_trip_ms_p99"):.2f} ms; '
          f'{sum(bare["timeouts"] for bare in bares):.0f} timeouts')
    names = [key.split('/')[1] for key in bares[0] if key.startswith('cpu_ms_per_step/')]
    cpu = {name: over_rounds(f'cpu_ms_per_step/{name}') for name in names}
    print('  CPU per step from step 1000 on (median over the rounds): ' + ', '.join(
        f'{name} {value:.2f} ms' for name, value in cpu.items())
        + f'; {sum(cpu.values()):.2f} ms in all, on {os.cpu_count()} cores')
    print(f'demo loop (with the full monitor and the MCAP logger; {options.steps} steps): '
          f'{loop["loop_rate_hz"]:.0f} steps/s = {demo_step:.2f} ms per step; y -> u median '
          f'{loop["latency_ms_p50"]:.2f} ms, p99 {loop["latency_ms_p99"]:.2f} ms')
    for kind in kinds:
        echo = float(np.median(chains[kind]))
        per_round = [bare['period_ms_median'] / chain for bare, chain in zip(bares, chains[kind])]
        print(f'ratio to the {kind} echo chain (target <= 1.5): bare step median {step / echo:.2f}'
              f' (rounds {", ".join(f"{value:.2f}" for value in per_round)}), demo step mean '
              f'{demo_step / echo:.2f}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=2000,
                        help='echo round trips per chain and round')
    parser.add_argument('--steps', type=int, default=3000, help='loop steps per run')
    parser.add_argument('--rounds', type=int, default=3,
                        help='interleaved rounds of the two echo chains and the bare loop; '
                        'the ratio is of the medians over the rounds')
    parser.add_argument('--realtime-seconds', type=float, default=60.0)
    parser.add_argument('--realtime-solvents', default='robust',
                        choices=('robust', 'gain', 'balanced', 'unit'),
                        help="the controller's solvent_choice in real time (the jet config "
                        "asks for 'gain')")
    parser.add_argument('--realtime-only', action='store_true',
                        help='skip the echo chains and the lockstep loop')
    parser.add_argument('--realtime-nice', type=int, default=-10,
                        help="the plant's nice value in real time (negative: needs "
                        'CAP_SYS_NICE; the plant warns and runs at 0 without it)')
    parser.add_argument('--realtime-priority', type=int, default=50,
                        help="the plant's SCHED_FIFO priority in real time (1-99; 0: the "
                        'normal scheduler; needs CAP_SYS_NICE)')
    parser.add_argument('--realtime-loop-priority', type=int, default=0,
                        help="the identifier's, observer's and controller's SCHED_FIFO "
                        'priority in real time (0: the normal scheduler)')
    parser.add_argument('--realtime-load', type=int, default=0,
                        help='processes that only spin (at nice 0) during the real-time run')
    options = parser.parse_args()
    from blockroots_ros.ros_env import ensure_local_ros_env
    ensure_local_ros_env()
    if not options.realtime_only:
        lockstep_against_echo_chains(options)
    if options.realtime_seconds > 0:
        steal_before = steal_ticks()
        watcher = start_stall_watcher(options.realtime_seconds + 60, options.realtime_nice,
                                      0.01, options.realtime_priority)
        spinners = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                    for _ in range(options.realtime_load)]
        try:
            timing = realtime(options.realtime_seconds, options.realtime_nice,
                              options.realtime_solvents, options.realtime_priority,
                              options.realtime_loop_priority)
        finally:
            for spinner in spinners:
                spinner.kill()
                spinner.wait()
        stalls = stall_windows(watcher)
        steal = (steal_ticks() - steal_before) / os.sysconf('SC_CLK_TCK')
        misses = timing['missed_deadline_windows']
        print(f'real time, jet at 100 Hz for {options.realtime_seconds:g} s (timed by the plant'
              f'): {timing["step"]:.0f} samples, period median '
              f'{timing["period_ms_median"]:.3f} ms, max {timing["period_ms_max"]:.2f} ms, '
              f'jitter p99 {timing["jitter_ms_p99"]:.3f} ms, '
              f'{timing["missed_deadlines"]:.0f} missed deadlines (periods with no step, or whose '
              f'y went out after the next release) in {len(misses)} events, '
              f'{timing["late_steps"]:.0f} steps more than T/2 into their period; plant at '
              f'nice {options.realtime_nice}, SCHED_FIFO priority {options.realtime_priority}'
              f' (0: none), the other nodes at {options.realtime_loop_priority}, '
              f'{options.realtime_load} spinning processes beside it; CPU time '
              f'stolen by the hypervisor meanwhile: '
              f'{steal:.2f} s; {timing["held_inputs"]:.0f} steps held the last input for want '
              f'of u(k) (controller solvent_choice {options.realtime_solvents})')
        print(f'  a process that only sleeps 1 ms at a time, at the same priority, woke more than '
              f'10 ms late {len(stalls)} times meanwhile; {overlapping(misses, stalls)} of the '
              f'{len(misses)} missed-deadline events fell in one of those machine stalls')


if __name__ == '__main__':
    main()
