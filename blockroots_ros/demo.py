"""``make demo``: the four nodes as separate processes on the two-link robot, in lockstep.

It finds each executable as ``ros2 run`` does (the ament index, then
``lib/blockroots_ros/<exe>``), starts them with the plant's parameter file, a
namespace and ``use_sim_time``, records the run with ``mcap_logger`` to
``OUT/run.mcap``, and watches the loop from a monitor node: progress while it
runs, then ``OUT/summary.json`` (the offline summary's keys plus
``loop_rate_hz``, ``latency_ms_p50`` and ``latency_ms_p99``) and ``OUT/report.png``.
"""

import argparse
import os
import signal
import subprocess
import sys
import time
from typing import TYPE_CHECKING, Dict, List, Optional, Sequence

import numpy as np

from .launch_plan import LOOP_EXECUTABLES, loop_plan, ros_arguments

if TYPE_CHECKING:
    from rclpy.executors import Executor

    from .core.simulation import SimulationRecord
    from .nodes.mcap_logger import McapLoggerNode

__all__ = ['executable', 'LoopMonitor', 'start_nodes', 'stop_processes', 'main']


def executable(name: str) -> str:
    """``<prefix>/lib/blockroots_ros/<name>`` from the ament index, as ``ros2 run`` finds it."""
    from ament_index_python.packages import get_package_prefix
    path = os.path.join(get_package_prefix('blockroots_ros'), 'lib', 'blockroots_ros', name)
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'no executable {path}; build the package with colcon first')
    return path


def start_nodes(params_file: str, namespace: str, steps: int,
                extra: Optional[Dict[str, List[str]]] = None,
                names: Sequence[str] = LOOP_EXECUTABLES, log_dir: Optional[str] = None,
                y_subscribers: Optional[int] = 3, mode: str = 'lockstep',
                record: str = '') -> List[subprocess.Popen]:
    """Start the nodes of :func:`~blockroots_ros.launch_plan.loop_plan` as processes.

    Each gets the parameters the launch file would give it, then ``extra[name]``.
    The plant starts stepping once ``y`` has ``y_subscribers`` subscribers (by
    default the identifier, the observer and the demo's monitor; ``None``: the
    plan's own readers, as the launch file has it). With ``record`` the last
    process is an ``mcap_logger`` writing to that file.
    """
    processes = []
    for node in loop_plan(params_file, mode, steps, record, y_subscribers, names):
        arguments = [executable(node.executable)] + ros_arguments(node, namespace)
        arguments += (extra or {}).get(node.executable, [])
        output = subprocess.DEVNULL
        if log_dir is not None:
            output = open(os.path.join(log_dir, f'{node.executable}.log'), 'w',
                          encoding='utf-8')
        processes.append(subprocess.Popen(arguments, stdout=output, stderr=subprocess.STDOUT))
    return processes


def stop_processes(processes: List[subprocess.Popen], timeout: float = 5.0) -> List[int]:
    """SIGINT the processes one by one, in order; kill one that outlives ``timeout``.

    One at a time, upstream first: a reliable writer whose readers vanish all at
    once can wait for their acknowledgements when it is destroyed.
    """
    codes = []
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        try:
            codes.append(process.wait(timeout=timeout))
        except subprocess.TimeoutExpired:
            process.kill()
            codes.append(process.wait())
    return codes


class LoopMonitor:
    """A node that records ``y, r, u, parameters, gains`` and ``true_parameters``."""

    def __init__(self, node, steps: int, sample_time: float, outputs: int, inputs: int,
                 order: int, progress: bool = True, subscribe: bool = True,
                 plant_name: str = 'two_link_robot'):
        self.node = node
        self.plant_name = plant_name
        self.steps, self.dt = steps, sample_time
        self.p, self.m, self.order = outputs, inputs, order
        self.n = outputs * order
        self.y = np.full((steps, outputs), np.nan)
        self.r = np.full((steps, outputs), np.nan)
        self.u = np.full((steps, inputs), np.nan)
        self.theta: Dict[int, np.ndarray] = {}
        #: status/restarts of parameters(N-1), the identifier's count for the whole run
        self.identifier_restarts: Optional[float] = None
        self.gains: Dict[int, Dict[str, float]] = {}
        #: gains(N), which the controller sends when estimate_delay >= 1 (designed on
        #: parameters(N - estimate_delay)): its saturation counts are the whole run's
        self.gains_after_run: Optional[Dict[str, float]] = None
        self.truth: List = []  # (from_step, theta)
        self.y_time = np.full(steps, np.nan)
        self.u_time = np.full(steps, np.nan)
        self.progress = progress
        self._reported = 0
        #: the plant's latest /diagnostics values (``done`` is 'True' in its final report)
        self.plant_diagnostics: Dict[str, str] = {}
        self.counts = dict.fromkeys(('y', 'r', 'u', 'parameters', 'gains'), 0)
        self.callbacks = {'y': self._on_y, 'r': self._on_r, 'u': self._on_u,
                          'parameters': self._on_parameters, 'gains': self._on_gains,
                          'true_parameters': self._on_truth}
        if node is not None:
            self._plant_node = f'{node.get_namespace().rstrip("/")}/plant_simulator'
            if subscribe:
                self.subscribe()

    def subscribe(self) -> None:
        """Subscribe ``node`` to the loop's topics (the plant counts this ``y`` reader)."""
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from .nodes.common import LATCHED_QOS, LOOP_QOS
        for topic, callback in self.callbacks.items():
            self.node.create_subscription(
                JointState, topic, callback,
                LATCHED_QOS if topic == 'true_parameters' else LOOP_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)

    def _on_diagnostics(self, message) -> None:
        from .nodes.plant_simulator import loop_report
        report = loop_report(message, self._plant_node)
        if report is not None:
            self.plant_diagnostics = report

    def _step(self, message) -> Optional[int]:
        from .nodes.common import stamp_step
        step = stamp_step(message.header.stamp, self.dt)
        return step if step is not None and 0 <= step < self.steps else None

    def _on_y(self, message) -> None:
        step = self._step(message)
        if step is not None:
            self.counts['y'] += 1
            self.y[step] = message.position
            self.y_time[step] = time.perf_counter()

    def _on_r(self, message) -> None:
        step = self._step(message)
        if step is not None:
            self.counts['r'] += 1
            self.r[step] = message.position

    def _on_u(self, message) -> None:
        step = self._step(message)
        if step is not None:
            self.counts['u'] += 1
            self.u[step] = message.effort
            self.u_time[step] = time.perf_counter()
            done = step + 1
            if self.progress and done * 10 // self.steps > self._reported:
                self._reported = done * 10 // self.steps
                latest = self.gains[max(self.gains)] if self.gains else {}
                closed = latest.get('status/closed_loop', 0.0)
                print(f'  step {done:>6}/{self.steps}  ({100 * done // self.steps:3d} %)  loop '
                      f'{"closed" if closed else "open  "}  xi {self._latest_xi(step):.2e}',
                      flush=True)

    def _on_parameters(self, message) -> None:
        from .nodes.common import named_values
        step = self._step(message)
        if step is not None:
            self.counts['parameters'] += 1
            self.theta[step] = np.array(message.position)
            if step == self.steps - 1:  # the last sample's count is the run's
                # (not in logs from before 2026-12-22)
                self.identifier_restarts = named_values(message).get('status/restarts')

    def _on_gains(self, message) -> None:
        from .nodes.common import named_values, stamp_step
        step = self._step(message)
        if step is not None:
            self.counts['gains'] += 1
            self.gains[step] = named_values(message)
        elif stamp_step(message.header.stamp, self.dt) == self.steps:
            self.gains_after_run = named_values(message)

    def _on_truth(self, message) -> None:
        from .nodes.common import stamp_step
        self.truth.append((stamp_step(message.header.stamp, self.dt), np.array(message.position)))
        self.truth.sort(key=lambda item: item[0])

    def true_theta(self, step: int) -> Optional[np.ndarray]:
        """The plant's true theta in force at ``step``."""
        current = None
        for start, theta in self.truth:
            if start <= step:
                current = theta
        return current

    def _latest_xi(self, step: int) -> float:
        """The xi of the newest estimate up to ``step`` (``parameters(k)`` can follow ``u(k)``)."""
        known = [key for key in self.theta if key <= step]
        return self._xi(max(known)) if known else float('nan')

    def _xi(self, step: int) -> float:
        from .core.armax import relative_parameter_error, theta_size
        truth = self.true_theta(step)
        if truth is None or step not in self.theta:
            return float('nan')
        size = theta_size(self.p, self.m, self.order)
        return relative_parameter_error(truth, self.theta[step][:size])

    @property
    def complete(self) -> bool:
        """Every step's ``u`` and gains have arrived."""
        return self.counts['u'] >= self.steps and self.counts['gains'] >= self.steps

    def record(self) -> 'SimulationRecord':
        """A :class:`SimulationRecord` of the run, for :func:`summarize`."""
        from .core.armax import ArmaxModel, theta_size
        from .core.self_tuning import REJECTION_REASONS
        from .core.simulation import SimulationRecord, loop_matrix, reference_dc_gain
        from .core.simulation import state_feedback_poles
        from .nodes.common import matrix_names
        size = theta_size(self.p, self.m, self.order)
        xi = np.array([self._xi(k) for k in range(self.steps)])
        k_names = matrix_names('K_FB', self.m, self.n)
        closed = np.array([bool(self.gains.get(k, {}).get('status/closed_loop', 0.0))
                           for k in range(self.steps)])
        pole_steps, poles = [], []
        for k in list(range(0, self.steps, 10)) + [self.steps - 1]:
            gains = self.gains.get(k, {})
            truth = self.true_theta(k)
            pole_steps.append(k)
            if not gains.get('status/closed_loop') or truth is None:
                poles.append(np.full(self.n, np.nan + 0j))
                continue
            K = np.array([gains[name] for name in k_names]).reshape(self.m, self.n)
            poles.append(state_feedback_poles(
                ArmaxModel.from_theta(truth, self.p, self.m, self.order), K))
        last = self.gains.get(self.steps - 1, {})
        closed_steps = np.flatnonzero(closed)
        record = SimulationRecord(
            plant=self.plant_name, dt=self.dt, desired_poles=np.array([]), y=self.y, u=self.u,
            r=self.r, xi=xi, closed=closed, pole_steps=np.array(pole_steps),
            achieved_poles=np.array(poles), gain_updates=int(last.get('status/gain_updates', 0)),
            rejected_designs={reason: int(last.get(f'rejected/{reason}', 0))
                              for reason in REJECTION_REASONS},
            closed_at=int(closed_steps[0]) if closed_steps.size else None)
        for counter in ('feedforward_updates', 'solvent_choices', 'solvent_searches'):
            if f'status/{counter}' in last:  # the controller's counts after adapting step N-1
                record.final[counter] = int(last[f'status/{counter}'])
        for counter in ('saturated_steps', 'protected_steps'):  # those of steps 0 to N-1
            if self.gains_after_run and f'status/{counter}' in self.gains_after_run:
                record.final[counter] = int(self.gains_after_run[f'status/{counter}'])
        if self.identifier_restarts is not None:  # the identifier's, after y(N-1)
            record.final['identifier_restarts'] = int(self.identifier_restarts)
        if last.get('status/closed_loop') and self.true_theta(self.steps - 1) is not None:
            plant = ArmaxModel.from_theta(self.true_theta(self.steps - 1), self.p, self.m,
                                          self.order).innovations_form()
            model = ArmaxModel.from_theta(self.theta[self.steps - 1][:size], self.p, self.m,
                                          self.order).innovations_form()
            K = np.array([last[name] for name in k_names]).reshape(self.m, self.n)
            loop = loop_matrix(plant.A_o, plant.B_o, plant.C_o, model, K)
            radius = float(np.abs(np.linalg.eigvals(loop)).max())
            record.final.update(loop_spectral_radius=radius, gain_norm=float(np.linalg.norm(K)))
            if radius < 1.0:
                F = np.array([last[name] for name in matrix_names('K_FF', self.m, self.p)])
                record.final['reference_dc_gain'] = reference_dc_gain(
                    plant.A_o, plant.B_o, plant.C_o, model, K, F.reshape(self.m, self.p))
        return record

    def timing(self) -> Dict[str, float]:
        """Loop rate and per-step latency (``y(k)`` to ``u(k)`` at the monitor)."""
        latency = (self.u_time - self.y_time) * 1e3
        latency = latency[np.isfinite(latency)]
        span = np.nanmax(self.u_time) - np.nanmin(self.y_time)
        return {'loop_rate_hz': float(self.steps / span) if span > 0 else float('nan'),
                'latency_ms_p50': float(np.percentile(latency, 50)) if latency.size else None,
                'latency_ms_p99': float(np.percentile(latency, 99)) if latency.size else None}


def loop_timing(monitor: 'LoopMonitor') -> Dict[str, float]:
    """``loop_rate_hz`` and ``latency_ms_p50/p99``, from the plant's own clock if it reported.

    The plant times each step from publishing ``y(k)`` to receiving ``u(k)``
    (``/diagnostics``); the monitor's receive times also hold its own delays when
    it falls behind, so its figures are kept as ``monitor_*``.
    """
    seen = monitor.timing()
    timing = {f'monitor_{key}': value for key, value in seen.items()}
    health = monitor.plant_diagnostics
    try:
        timing.update(loop_rate_hz=float(health['step_rate_hz']),
                      latency_ms_p50=float(health['round_trip_ms_p50']),
                      latency_ms_p99=float(health['round_trip_ms_p99']))
    except (KeyError, ValueError):
        timing.update(seen)  # no report from the plant: the monitor's view
    return timing


def logger_missing(recorder: 'McapLoggerNode', namespace: str, received: Dict[str, int]
                   ) -> Dict[str, int]:
    """Per topic, how many fewer messages ``recorder`` has logged than ``received``."""
    missing = {}
    for topic, count in received.items():
        logged = recorder.log.counts.get(f'{namespace.rstrip("/")}/{topic}', 0)
        if logged < count:
            missing[topic] = count - logged
    return missing


def wait_until_recording(executor: 'Executor', recorder: 'McapLoggerNode',
                         topics: Sequence[str], timeout: float, log_dir: str) -> None:
    """Spin ``executor`` until ``recorder`` (an ``McapLoggerNode``) records every topic.

    Raises
    ------
    RuntimeError
        After ``timeout`` seconds, naming the topics still not found.
    """
    deadline = time.monotonic() + timeout
    missing = recorder.not_recording(topics)
    while missing and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        missing = recorder.not_recording(topics)
    if missing:
        raise RuntimeError(f'after {timeout:g} s the MCAP logger has found no publisher of '
                           f'{", ".join(missing)}; check ROS_DOMAIN_ID and discovery (logs in '
                           f'{log_dir})')


def run_demo(steps: int, out: str, params_file: Optional[str] = None,
             namespace: str = '/blockroots', seed: Optional[int] = None,
             timeout: float = 3600.0, progress: bool = True,
             stall_timeout: float = 15.0, discovery_timeout: float = 60.0) -> Dict:
    """Run the 4-process demo; write and return the summary."""
    import rclpy

    from .config import DEFAULTS, build_plant, check_loop_parameters, config_path
    from .config import desired_roots, load_parameters
    from .core.simulation import summarize
    from .plots import write_run

    params_file = params_file or config_path('two_link_robot')
    parameters = load_parameters(params_file)
    extra = {}
    if seed is not None:
        parameters['seed'] = seed
        extra = {name: ['-p', f'seed:={seed}'] for name in LOOP_EXECUTABLES}
    plant = build_plant(parameters)  # the monitor reads the loop as the nodes do
    check_loop_parameters(parameters, plant)
    os.makedirs(out, exist_ok=True)
    rclpy.init()
    node = rclpy.create_node('demo_monitor', namespace=namespace)
    # the monitor's y reader is the plant's last one (y_subscribers below), so the loop
    # cannot start before the monitor subscribes, which it does once the logger records
    # every loop topic: nothing is published before the logger can see it
    monitor = LoopMonitor(node, steps, plant.dt, plant.p, plant.m, int(parameters['order']),
                          progress, subscribe=False, plant_name=plant.name)
    mcap_path = os.path.join(out, 'run.mcap')
    from rclpy.parameter import Parameter

    from .nodes.common import make_executor
    from .nodes.mcap_logger import LOOP_TOPICS, McapLoggerNode
    # the logger runs in this process, beside the monitor: one DDS participant fewer
    recorder = McapLoggerNode(namespace=namespace, parameter_overrides=[
        Parameter('path', value=os.path.abspath(mcap_path)),
        Parameter('overwrite', value=True)])  # OUT holds the last run of the demo
    executor = make_executor()
    executor.add_node(node)
    executor.add_node(recorder)
    processes = start_nodes(params_file, namespace, steps, extra, log_dir=out, y_subscribers=4)
    print(f'started {", ".join(LOOP_EXECUTABLES)} as separate processes in {namespace} '
          f'(ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}); {steps} lockstep steps',
          flush=True)
    deadline = time.monotonic() + timeout
    try:
        wait_until_recording(executor, recorder, LOOP_TOPICS, discovery_timeout, out)
        monitor.subscribe()
        last_count, last_progress = -1, time.monotonic()
        while not monitor.complete and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            if any(process.poll() is not None for process in processes):
                raise RuntimeError('a node exited early; see the logs in ' + out)
            if monitor.counts['u'] != last_count:
                last_count, last_progress = monitor.counts['u'], time.monotonic()
            elif time.monotonic() - last_progress > stall_timeout:
                raise RuntimeError(f'the loop stalled at {last_count} of {steps} steps; '
                                   f'message counts {monitor.counts}; logs in {out}')
        # gains(N) holds the whole run's saturation counts; none comes without a delay
        expect_gains_after_run = int(parameters.get('estimate_delay',
                                                    DEFAULTS['estimate_delay'])) > 0
        for _ in range(40):  # the plant's final /diagnostics and anything still in flight
            executor.spin_once(timeout_sec=0.05)
            if monitor.plant_diagnostics.get('done') == 'True' and (
                    monitor.gains_after_run is not None or not expect_gains_after_run):
                break
        # the logger looks for topics every discovery_period, so it may have matched one
        # after the run began: it catches up from the writers' transient-local history,
        # which is gone once they stop
        # the observer's topics go by the monitor: one message per sample each
        received = dict(monitor.counts, state=monitor.counts['u'],
                        innovation=monitor.counts['u'], observer_gain=monitor.counts['u'],
                        u_applied=monitor.counts['u'])  # lockstep: the plant applies each u
        missing = logger_missing(recorder, namespace, received)
        catch_up_until = time.monotonic() + 10.0
        while missing and time.monotonic() < catch_up_until:
            executor.spin_once(timeout_sec=0.05)
            missing = logger_missing(recorder, namespace, received)
        if missing:
            print(f'warning: the MCAP log lacks messages the monitor received: {missing}',
                  file=sys.stderr)
    finally:
        codes = stop_processes(processes)
        for _ in range(20):  # the logger last: anything still in flight
            executor.spin_once(timeout_sec=0.01)
        executor.shutdown()
        recorder.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
    if not monitor.complete:
        raise RuntimeError(f'the loop did not finish {steps} steps in {timeout:g} s')
    record = monitor.record()
    record.desired_poles = desired_roots(parameters, plant.m, int(parameters['order'])).eigenvalues
    summary = summarize(record, {'seed': int(parameters['seed']), 'processes': 4,
                                 'exit_codes': codes, 'message_counts': monitor.counts,
                                 'plant_diagnostics': monitor.plant_diagnostics,
                                 'mcap': mcap_path, **loop_timing(monitor)})
    write_run(record, summary, out, f'{plant.name}: 4 ROS 2 processes in lockstep')
    np.savez_compressed(os.path.join(out, 'signals.npz'), y=record.y, u=record.u, r=record.r,
                        xi=record.xi)
    return summary


def main(args: Optional[List[str]] = None) -> int:
    """Command-line entry point of ``make demo``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--out', default='runs/latest')
    parser.add_argument('--params-file', default=None, help='the parameter file (default: '
                        'the shipped one of --plant)')
    parser.add_argument('--plant', default='two_link_robot',
                        help='a shipped config: two_link_robot, jet, armax_example, '
                        'two_link_arm or quadruple_tank')
    parser.add_argument('--seed', type=int, default=None)
    options = parser.parse_args(args)
    from .plots import make_out_folder
    make_out_folder(parser, options.out)  # before the nodes start
    from .ros_env import ensure_local_ros_env
    ensure_local_ros_env()
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        print('note: ROS_AUTOMATIC_DISCOVERY_RANGE is not LOCALHOST; discovery may leave this '
              'machine', file=sys.stderr)
    try:
        params_file = options.params_file
        if params_file is None:
            from .config import config_path
            params_file = config_path(options.plant)
            if not os.path.isfile(params_file):
                raise FileNotFoundError(f'no shipped config for --plant {options.plant} '
                                        f'({params_file})')
        summary = run_demo(options.steps, options.out, params_file, seed=options.seed)
    except (RuntimeError, FileNotFoundError, ValueError) as error:  # ValueError: ConfigError
        print(f'error: {error}', file=sys.stderr)
        return 1
    keys = ('xi_1000', 'xi_final', 'tracking_rms', 'steady_state_error', 'static_error',
            'stable', 'gain_updates', 'closed_at', 'loop_rate_hz', 'latency_ms_p50',
            'latency_ms_p99')
    for key in keys:
        print(f'{key:>20}: {summary.get(key)}')
    print(f'wrote {options.out}/summary.json and {options.out}/report.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
