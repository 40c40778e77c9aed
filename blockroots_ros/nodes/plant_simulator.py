"""``plant_simulator``: runs a core plant, publishes ``y`` and ``r``, takes ``u``.

Lockstep (``mode: lockstep``): publishes ``y(k)``, ``/clock`` = ``k T`` and ``r(k)``,
then waits for ``u(k)`` (matched by stamp) before stepping; after
``lockstep_timeout`` seconds (``startup_timeout`` for ``u(0)``, while the nodes
still discover each other) it holds the last input, steps anyway and counts a
timeout. Real time (``mode: realtime``): steps on a steady wall-clock timer of
period ``T`` once the loop is connected, applying the latest ``u``. Sample ``j`` is
released at ``t0 + j T`` on the timer's grid and is due by the next release (an
implicit deadline): a period in which no step runs, or whose step publishes
``y`` after the next release, is a missed deadline; a step that starts more than
``T/2`` into its period is counted as late. Either way it reports the loop's health (step rate,
jitter, ``y -> u`` round trips, timeouts, missed deadlines) on ``/diagnostics``.
"""

import collections
import os
import time
from typing import Dict, Iterable, List, Optional, Tuple

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ..config import DEFAULTS, build_plant, build_reference, check_loop_parameters
from ..core.plants import PLANT_NAMES
from ..core.validation import SNR_RANGE_DB, check_choice
from .common import (
    DropCounter,
    LATCHED_QOS,
    LOOP_QOS,
    LoopPublisher,
    ParameterGuard,
    declare,
    declare_realtime_priority,
    finite_numbers,
    loop_subscription,
    process_threads,
    sample_step,
    step_stamp,
    theta_names,
    valid_message,
    vector_message,
)
from .joint_state_wire import WireSample
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node

__all__ = ['PlantSimulatorNode', 'STATISTICS_WINDOW', 'loop_status_name', 'loop_report',
           'format_windows', 'parse_windows', 'main']

#: Samples kept for the loop statistics on ``/diagnostics``.
STATISTICS_WINDOW = 10000
#: Missed-deadline events whose wall-clock windows ``/diagnostics`` reports.
MISS_WINDOWS_KEPT = 100


class PlantSimulatorNode(Node):
    """The plant: a core :class:`StateSpacePlant` behind ``y``, ``r`` and ``u``."""

    def __init__(self, **kwargs):
        super().__init__('plant_simulator', **kwargs)
        declare(self, 'plant', DEFAULTS['plant'],
                f'{", ".join(PLANT_NAMES)} or a plant YAML file', read_only=True)
        declare(self, 'seed', DEFAULTS['seed'], 'noise and uncertainty seed', True, 0, 2 ** 31)
        declare(self, 'snr_db', DEFAULTS['snr_db'],
                'noise SNR per output against unit white inputs, dB', False, *SNR_RANGE_DB)
        declare(self, 'uncertainty', DEFAULTS['uncertainty'],
                'robot model uncertainty |dH|/|H|', True, 0.0, 0.49)
        declare(self, 'sample_time', DEFAULTS['sample_time'], 'sample time T, s: the jet is '
                "sampled at it; any other plant's own T must equal it", True, 1e-4, 60.0)
        for name, meaning in (('outputs', 'p, the outputs'), ('inputs', 'm, the inputs'),
                              ('order', 'l, the order of its ARMAX model')):
            declare(self, name, DEFAULTS[name], f"{meaning}: the plant's, which the other "
                    'nodes are given too (checked here)', True, 1, 64)
        declare(self, 'schedule', DEFAULTS['schedule'],
                "plant switches such as 'unstable@1500'", read_only=True)
        declare(self, 'mode', 'lockstep', "'lockstep' (simulated time) or 'realtime'", True)
        declare(self, 'steps', 0, 'stop after this many samples; 0 runs forever', True, 0,
                10 ** 9)
        # longer than a step that carries the identifier's warm-start fit (about 1 s here
        # on the robot), so that the fit never costs the loop a sample
        declare(self, 'lockstep_timeout', 5.0, 'seconds to wait for u(k) in lockstep', False,
                0.001, 60.0)
        declare(self, 'startup_timeout', 10.0, 'seconds to wait for u(0) in lockstep, while '
                'the nodes still discover each other', False, 0.001, 600.0)
        declare(self, 'wait_for_subscribers', 2,
                'the loop starts once y has this many subscribers (real time: and u a '
                'publisher)', True, 0, 100)
        declare(self, 'reference_amplitude', DEFAULTS['reference_amplitude'],
                'square-wave reference amplitude per output')
        declare(self, 'reference_period', DEFAULTS['reference_period'],
                'square-wave period, samples', False, 2, 10 ** 7)
        declare(self, 'reference_start', DEFAULTS['reference_start'],
                'references are zero before this sample', True, 0, 10 ** 9)
        declare(self, 'publish_reference', True, 'publish r (false: another node does)', True)
        declare(self, 'nice', 0, 'nice value of this process (-20 .. 19); below 0 needs '
                'CAP_SYS_NICE, as real time on a busy machine may', True, -20, 19)
        declare(self, 'diagnostics_period', 1.0, 'seconds between /diagnostics reports; 0 none',
                True, 0.0, 3600.0)
        values = {name: self.get_parameter(name).value for name in (
            'plant', 'seed', 'snr_db', 'uncertainty', 'sample_time', 'schedule',
            'reference_amplitude', 'reference_period', 'reference_start', 'outputs', 'inputs',
            'order')}
        self.plant = build_plant(values)  # a ConfigError stops main() with its message
        check_loop_parameters(values, self.plant)
        set_nice(self, self.get_parameter('nice').value)
        declare_realtime_priority(self)
        self.mode = check_choice('mode', self.get_parameter('mode').value,
                                 ('lockstep', 'realtime'))
        self.dt = self.plant.dt
        self.total_steps = self.get_parameter('steps').value
        never = [step for step in self.plant.switch_steps() if step >= self.total_steps]
        if self.total_steps and never:
            self.get_logger().warning(f'plant switches at steps {never} come after the last '
                                      f'sample ({self.total_steps - 1}); they never happen')
        self.snr_db = self.get_parameter('snr_db').value
        self._reference_parameters = dict(values)
        self._reference = None
        self.timeouts = 0
        self.stale_inputs = 0
        self.held_inputs = 0  # real time: ticks that applied an input older than u(k)
        self._input_step = -1
        self._drop = DropCounter(self)
        self.missed_deadlines = 0
        self._publish_ms = (0.0, 0.0)
        #: wall-clock (start, end) of the latest missed-deadline events, for matching them
        #: against other records of the machine's time (``missed_deadline_windows``)
        self.miss_windows = collections.deque(maxlen=MISS_WINDOWS_KEPT)
        self.late_steps = 0
        self.k = 0
        self.u = np.zeros(self.plant.m)
        self.done = False
        self._waiting_since: Optional[float] = None
        self._started = False
        self.y_publisher = LoopPublisher(self, 'y', self.plant.output_names, self.dt)
        # the input the plant applied over [k, k + 1): u(k), or the last one held when u(k)
        # came late (real time) or not at all (a lockstep timeout); the identifier and the
        # observer learn from this, not from the controller's u
        self.applied_publisher = LoopPublisher(self, 'u_applied', self.plant.input_names,
                                               self.dt, field='effort')
        self.r_publisher = LoopPublisher(self, 'r', self.plant.output_names, self.dt) if \
            self.get_parameter('publish_reference').value else None
        self.truth_publisher = self.create_publisher(JointState, 'true_parameters', LATCHED_QOS)
        # transient-local like the loop topics, so that a recorder matched late keeps /clock
        self.clock_publisher = self.create_publisher(Clock, '/clock', LOOP_QOS) \
            if self.mode == 'lockstep' else None
        self._input_topic = loop_subscription(self, 'u', self.on_input,
                                              field='effort').topic_name
        self._regime = None
        ParameterGuard(self, {
            'snr_db': lambda v: None,
            'reference_amplitude': lambda v: finite_numbers('reference_amplitude',
                                                            v['reference_amplitude'],
                                                            self.plant.p),
            'reference_period': lambda v: None,
        }, self._apply_parameters)
        self._steady = RosClock(clock_type=ClockType.STEADY_TIME)
        # the last STATISTICS_WINDOW sample times and y(k) -> u(k) round trips, wall seconds
        self._sample_times = collections.deque(maxlen=STATISTICS_WINDOW)
        self._round_trips = collections.deque(maxlen=STATISTICS_WINDOW)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        period = self.get_parameter('diagnostics_period').value
        if period > 0:
            self.create_timer(period, self.publish_diagnostics, clock=self._steady)
        if self.mode == 'lockstep':
            self.create_timer(0.01, self._lockstep_tick, clock=self._steady)
        else:
            self._grid_start, self._last_slot, self._previous_tick = 0.0, 0, 0.0
            self._realtime_timer = self.create_timer(self.dt, self._realtime_tick,
                                                     clock=self._steady)
        self.get_logger().info(
            f'{self.plant.name}: n={self.plant.n} m={self.plant.m} p={self.plant.p} '
            f'T={self.dt:g}s, {self.mode}, {self.total_steps or "unlimited"} steps')

    # ---------------------------------------------------------------- parameters
    def _apply_parameters(self, changed, proposed) -> None:
        if 'snr_db' in changed:
            factor = 10.0 ** (-(changed['snr_db'] - self.snr_db) / 20.0)
            self.plant.set_noise_scale(factor)
            self.snr_db = changed['snr_db']
        if 'reference_amplitude' in changed or 'reference_period' in changed:
            self._reference_parameters.update(
                reference_amplitude=list(proposed['reference_amplitude']),
                reference_period=proposed['reference_period'])
            self._reference = None

    def reference(self, step: int) -> np.ndarray:
        """``r(step)`` of the square-wave references."""
        if self._reference is None or step >= self._reference.shape[0]:
            self._reference = build_reference(self._reference_parameters,
                                              max(step + 1, 2 * step, 1000), self.plant.p)
        return self._reference[step]

    # ---------------------------------------------------------------- publishing
    def _publish_sample(self) -> None:
        if self.total_steps and self.k >= self.total_steps:
            if not self.done:
                self.done = True
                self.get_logger().info(
                    f'done: {self.k} samples, {self.timeouts} timeouts, '
                    f'{self.missed_deadlines} missed deadlines')
                self.publish_diagnostics()
            return
        regime = self.plant.regime
        if regime is not self._regime:
            self._regime = regime
            model = self.plant.innovations_model()
            self.truth_publisher.publish(vector_message(
                self.k, self.dt, theta_names(self.plant.p, self.plant.m, self.plant.order),
                model.theta))
        # y first: it starts the loop's critical path; the nodes take time from the stamps
        start = time.monotonic()
        self.y_publisher.publish(self.k, self.plant.output())
        y_out = time.monotonic()
        if self.clock_publisher is not None:
            self.clock_publisher.publish(Clock(clock=step_stamp(self.k, self.dt)))
        if self.r_publisher is not None:
            self.r_publisher.publish(self.k, self.reference(self.k))
        self._waiting_since = time.monotonic()  # y(k) is out: the wait for u(k) starts
        # how long publishing took, for the report of a step that overran its deadline
        self._publish_ms = ((y_out - start) * 1e3, (self._waiting_since - y_out) * 1e3)
        self._sample_times.append(self._waiting_since)

    def _advance(self, u: np.ndarray) -> None:
        self.u = u
        self.applied_publisher.publish(self.k, u)  # before y(k + 1), which the nodes pair it with
        self.plant.step(u)
        self.k += 1
        if self.total_steps and self.k % max(1, self.total_steps // 10) == 0:
            self.get_logger().info(f'step {self.k}/{self.total_steps}')
        self._publish_sample()

    # ---------------------------------------------------------------- lockstep
    def _lockstep_tick(self) -> None:
        if self.done:
            return
        if not self._started:
            if self.y_publisher.get_subscription_count() >= \
                    self.get_parameter('wait_for_subscribers').value:
                self._started = True
                self._publish_sample()
            return
        timeout = self.get_parameter('lockstep_timeout').value
        if self.k == 0:  # u(0) needs the whole loop discovered: allow for that
            timeout = max(timeout, self.get_parameter('startup_timeout').value)
        if self._waiting_since is not None and \
                time.monotonic() - self._waiting_since > timeout:
            self.timeouts += 1
            self.get_logger().warning(f'no u({self.k}) within {timeout:g} s; holding the '
                                      f'last input ({self.timeouts} timeouts)',
                                      throttle_duration_sec=5.0)
            self._advance(self.u)

    def on_input(self, message: Optional[WireSample]) -> None:
        """``u(k)``: step the plant (lockstep) or hold it for the next tick (real time)."""
        if message is None or not valid_message(message.values, self.plant.m):
            self._drop('u', f'need {self.plant.m} finite efforts')
            return
        step = sample_step(message, self.dt)
        u = message.values
        if self.mode == 'realtime':
            if step >= self._input_step:
                self.u, self._input_step = u, step
            return
        if self.done or step != self.k:
            self.stale_inputs += 1
            return
        if self._waiting_since is not None:  # y(k) published -> u(k) received
            self._round_trips.append(time.monotonic() - self._waiting_since)
        self._advance(u)

    # ---------------------------------------------------------------- real time
    def _loop_connected(self) -> bool:
        """Real time starts once ``y`` has its subscribers and ``u`` a publisher.

        There is no start-up timeout in real time: a controller still being
        discovered would miss the first deadlines, and matching a late process
        can hold up this node's first publishes.
        """
        wanted = self.get_parameter('wait_for_subscribers').value
        return wanted == 0 or (self.y_publisher.get_subscription_count() >= wanted
                               and self.count_publishers(self._input_topic) >= 1)

    def _realtime_tick(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if not self._started:
            if not self._loop_connected():
                return
            self._started = True
            # the deadlines lie on the timer's own grid t0 + j T: t0 is this tick's release
            # (now read first, so that t0 is never after the release)
            until_next = self._realtime_timer.time_until_next_call()
            self._grid_start = now + until_next * 1e-9 - self.dt
            self._last_slot, self._previous_tick = 0, now
            self._publish_sample()
            return
        # the period [t0 + j T, t0 + (j + 1) T) this step runs in: its deadline is the next
        # release (an implicit deadline), so a period with no step is a missed deadline
        slot = int((now - self._grid_start) // self.dt)
        if now - (self._grid_start + slot * self.dt) > self.dt / 2:
            self.late_steps += 1
        skipped = max(0, slot - self._last_slot - 1)
        if skipped:
            self._miss(skipped, f'{(now - self._previous_tick) * 1e3:.1f} ms since the last '
                       'step', self._previous_tick, now)
        self._last_slot = max(self._last_slot, slot)
        self._previous_tick = now
        if self._input_step != self.k:  # u(k) has not come: the last input is held
            self.held_inputs += 1
        self._advance(self.u)
        finished = time.monotonic()
        overrun = finished - (self._grid_start + (slot + 1) * self.dt)
        if overrun >= 0:  # y(k) went out after the next release
            self._miss(1, f'the step finished {overrun * 1e3:.1f} ms after its deadline '
                       f'(publishing y took {self._publish_ms[0]:.1f} ms, then r '
                       f'{self._publish_ms[1]:.1f} ms)', now, finished)

    def _miss(self, count: int, why: str, start: float, end: float) -> None:
        """Count ``count`` missed deadlines in the monotonic interval ``[start, end]``."""
        self.missed_deadlines += count
        wall_offset = time.time() - time.monotonic()
        self.miss_windows.append((start + wall_offset, end + wall_offset))
        self.get_logger().warning(f'missed {count} deadline(s) at step {self.k}: {why} '
                                  f'({self.missed_deadlines} so far)', throttle_duration_sec=5.0)

    # ---------------------------------------------------------------- diagnostics
    def statistics(self) -> Dict[str, float]:
        """Loop health over the last :data:`STATISTICS_WINDOW` samples (times in ms).

        ``period_ms_*`` are the intervals between published samples (real time:
        the jitter about ``T``); ``round_trip_ms_*`` are lockstep's ``y(k)``
        published to ``u(k)`` received; ``step_rate_hz`` is samples per wall
        second since the first one.
        """
        values = {'step': float(self.k), 'timeouts': float(self.timeouts),
                  'missed_deadlines': float(self.missed_deadlines),
                  'late_steps': float(self.late_steps),
                  'stale_inputs': float(self.stale_inputs),
                  'held_inputs': float(self.held_inputs),
                  'dropped_messages': float(self._drop.total)}
        times = np.array(self._sample_times)
        if times.size > 1:
            periods = np.diff(times) * 1e3
            values.update(period_ms_median=float(np.median(periods)),
                          period_ms_max=float(periods.max()),
                          jitter_ms_p99=float(np.percentile(np.abs(periods - self.dt * 1e3),
                                                            99)),
                          step_rate_hz=float((len(self._sample_times) - 1)
                                             / (times[-1] - times[0])))
        if self._round_trips:
            trips = np.array(self._round_trips) * 1e3
            values.update(round_trip_ms_p50=float(np.median(trips)),
                          round_trip_ms_p99=float(np.percentile(trips, 99)))
        return values

    def publish_diagnostics(self) -> None:
        """One ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` with :meth:`statistics`."""
        values = self.statistics()
        late = values['timeouts'] + values['missed_deadlines']
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if late else DiagnosticStatus.OK,
            name=loop_status_name(self.get_fully_qualified_name()),
            message=(f'{int(values["timeouts"])} timeouts, {int(values["missed_deadlines"])} '
                     'missed deadlines') if late else 'on time',
            hardware_id=self.plant.name,
            values=[KeyValue(key='mode', value=self.mode),
                    KeyValue(key='done', value=str(self.done)),
                    KeyValue(key='missed_deadline_windows',
                             value=format_windows(self.miss_windows))]
            + [KeyValue(key=key, value=f'{value:.6g}') for key, value in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_publisher.publish(array)


def set_nice(node: Node, value: int) -> None:
    """Give every thread of this process (and the threads it starts later) ``value``.

    Linux keeps a nice value per thread, so the middleware's threads, already
    running, are set one by one. Without the privilege for a negative value the
    node warns and keeps running at its old priority.
    """
    if value == 0:
        return
    try:
        for thread in process_threads():
            os.setpriority(os.PRIO_PROCESS, thread, value)
    except (PermissionError, ProcessLookupError) as error:
        node.get_logger().warning(f'could not set nice {value}: {error}')


def format_windows(windows: Iterable[Tuple[float, float]]) -> str:
    """``(start, end)`` time windows as ``'start:end start:end'`` (seconds, ms resolution)."""
    return ' '.join(f'{start:.3f}:{end:.3f}' for start, end in windows)


def parse_windows(text: str) -> List[Tuple[float, float]]:
    """The windows of :func:`format_windows` text."""
    return [tuple(float(time_) for time_ in window.split(':')) for window in text.split()]


def loop_status_name(plant_node: str) -> str:
    """The name of the plant's status on ``/diagnostics``, from its fully qualified name."""
    return f'{plant_node}: loop'


def loop_report(message: DiagnosticArray, plant_node: str) -> Optional[Dict[str, str]]:
    """The values of the loop status of ``plant_node`` in a ``/diagnostics`` message.

    ``plant_node`` is the plant's fully qualified node name (``/ns/plant_simulator``);
    ``None`` if the message holds no status of that plant.
    """
    name = loop_status_name(plant_node)
    for status in message.status:
        if status.name == name:
            return {item.key: item.value for item in status.values}
    return None


def main(args: Optional[List[str]] = None) -> int:
    """Run the plant simulator node."""
    from .common import run
    return run([PlantSimulatorNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
