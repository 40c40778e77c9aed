"""``ml_identifier``: recursive ML (or RELS) ARMAX estimation from ``y`` and ``u_applied``.

``u_applied(k)`` is the input the plant applied over sample ``k`` (the plant
simulator publishes it): in real time a ``u(k)`` that comes after the next tick is
applied a sample late, and learning from the controller's ``u`` would pair the
outputs with inputs the plant never had. With a plant that applies every ``u`` on
time, remap ``u_applied:=u``.

Publishes ``parameters`` for every sample: theta in eq. 42's order (names
``A1[1,1]`` ..), the innovation covariance (``noise_cov[i,j]``) and the
estimator's status (``status/ready``, ``status/xi_estimate``,
``status/skipped_samples``, ``status/unstable``: whether the estimate is a batch
fit whose open loop is unstable beyond its error bars, which the controller's
start-up rule needs; ``status/restarts``: the estimator's restarts so far, after
detected changes and on ``~/restart``).

Offers ``~/restart`` (``std_srvs/srv/Trigger``): the estimator restarts from its
current estimate with the next sample, as after a detected change of the plant
(:meth:`RecursiveArmax.request_restart`), for a change the operator knows of or
one that ``change_threshold`` misses or is off for.

In real time (``use_sim_time`` false) the warm-start fits run on a worker
thread, so that a fit (up to seconds) does not hold up ``parameters``; the
samples that come meanwhile are replayed from the fit once it is in
(:class:`RecursiveArmax`'s ``fit_executor``). In simulation mode they run in
line, which keeps a lockstep run identical to the offline engine.
"""

import functools
import time
from typing import Dict, List, Optional, Tuple

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_srvs.srv import Trigger

from ..config import DEFAULTS
from ..core.anfis_identifier import AnfisArmax
from ..core.exceptions import FalseAlarmWarning
from ..core.plant_change import check_change_threshold
from ..core.recursive_armax import RecursiveArmax
from ..core.estimator_status import EstimatorStatus, check_unstable_evidence
from ..core.validation import check_choice
from .common import (
    DaemonExecutor,
    DropCounter,
    LoopPublisher,
    ParameterGuard,
    declare,
    declare_realtime_priority,
    loop_subscription,
    matrix_names,
    sample_step,
    take_vector,
    theta_names,
    valid_message,
    warnings_to_log,
)
from .joint_state_wire import WireSample

__all__ = ['MlIdentifierNode', 'parameter_names', 'main']

STATUS_NAMES = ['status/ready', 'status/xi_estimate', 'status/skipped_samples', 'status/unstable',
                'status/restarts']
#: Status entries that ``parameters`` messages logged before they existed do not hold.
LATER_STATUS_NAMES = frozenset({'status/restarts'})


def correction_names(outputs: int) -> List[str]:
    """Names of the ANFIS correction entries (zero when ANFIS is off)."""
    return [f'correction[{i + 1}]' for i in range(outputs)]


@functools.lru_cache(maxsize=16)
def parameter_names(outputs: int, inputs: int, order: int) -> Tuple[str, ...]:
    """Names of the ``parameters`` message entries (cached: every message needs them)."""
    return tuple(theta_names(outputs, inputs, order) + matrix_names(
        'noise_cov', outputs, outputs) + STATUS_NAMES + correction_names(outputs))


def declare_shape(node: Node) -> tuple:
    """Declare and read ``outputs``, ``inputs``, ``order`` and ``sample_time``."""
    declare(node, 'outputs', DEFAULTS['outputs'], 'p, the number of outputs', True, 1, 64)
    declare(node, 'inputs', DEFAULTS['inputs'], 'm, the number of inputs', True, 1, 64)
    declare(node, 'order', DEFAULTS['order'], 'l, the order of the ARMAX model', True, 1, 64)
    declare(node, 'sample_time', DEFAULTS['sample_time'], 'sample time T, s', True, 1e-4, 60.0)
    return tuple(node.get_parameter(name).value for name in (
        'outputs', 'inputs', 'order', 'sample_time'))


class MlIdentifierNode(Node):
    """Wraps :class:`RecursiveArmax`: ``update(y(k), u(k-1))`` for each sample in order."""

    def __init__(self, **kwargs):
        super().__init__('ml_identifier', **kwargs)
        self.p, self.m, self.order, self.dt = declare_shape(self)
        declare_realtime_priority(self)
        declare(self, 'identifier_method', DEFAULTS['identifier_method'], "'rml' or 'rels'")
        declare(self, 'forgetting', DEFAULTS['forgetting'], 'forgetting factor lambda', False,
                0.5, 1.0)
        declare(self, 'warmup', -1, 'batch warm-start length; -1 automatic, 0 none', True, -1,
                10 ** 7)
        declare(self, 'anfis', DEFAULTS['anfis'], 'correct y by an online ANFIS before the '
                'identifier and the observer use it')
        declare(self, 'input_timeout', 1.0, 'seconds to wait for u(k-1) before using the '
                'latest input with y(k)', False, 0.0, 60.0)
        declare(self, 'startup_timeout', 10.0, 'seconds to wait for the first input, while '
                'the nodes still discover each other', False, 0.0, 600.0)
        declare(self, 'change_threshold', DEFAULTS['change_threshold'], 'restart the estimator '
                "when the mean of e' Lambda^-1 e over 20 samples exceeds this (about p while "
                'the model fits; it must exceed p); 0 is off', False, 0.0, 1e6)
        declare(self, 'restart_covariance', DEFAULTS['restart_covariance'],
                'P = restart_covariance I after such a restart', True, 1e-9, 1e9)
        declare(self, 'refit_samples', DEFAULTS['refit_samples'], 'after a restart, re-fit A '
                'and B by least squares on this many samples since the change (and again every '
                'half as many, until the new warm start); -1 automatic, 0 off', True, -1, 10 ** 7)
        declare(self, 'batch_checks', DEFAULTS['batch_checks'], 'after the warm start, check '
                'the estimate this many times against the batch ML fit of all the samples so '
                'far (at 2, 4, 8 ... times the warm-start length) and take the fit if the data '
                'reject the estimate; 0 is off', True, 0, 64)
        declare(self, 'batch_check_level', DEFAULTS['batch_check_level'], 'the chi-square '
                "level the batch checks' likelihood-ratio statistic must exceed for the fit "
                'to replace the estimate; 0 takes every likelier fit', False, 0.0, 0.999999)
        declare(self, 'unstable_evidence', DEFAULTS['unstable_evidence'], 'status/unstable '
                '(the controller then closes the loop without waiting for close_loop_xi) when '
                'a fitted estimate has a root of A this many standard deviations outside the '
                'unit circle', False, 1e-3, 1e3)
        warmup = self.get_parameter('warmup').value
        refit_samples = self.get_parameter('refit_samples').value
        with warnings_to_log(self, FalseAlarmWarning):
            self.estimator = RecursiveArmax(
                self.p, self.m, self.order, method=self.get_parameter('identifier_method').value,
                forgetting=self.get_parameter('forgetting').value,
                warmup=None if warmup < 0 else warmup, dt=self.dt,
                change_threshold=self.get_parameter('change_threshold').value or None,
                restart_covariance=self.get_parameter('restart_covariance').value,
                refit_samples=None if refit_samples < 0 else refit_samples,
                batch_checks=self.get_parameter('batch_checks').value,
                batch_check_level=self.get_parameter('batch_check_level').value,
                # real time: the warm-start fits (up to seconds) run off the loop
                fit_executor=None if self.get_parameter('use_sim_time').value else
                DaemonExecutor('warm_start_fit'))
        self.unstable_evidence = self.get_parameter('unstable_evidence').value
        self._restarts_reported = 0
        self._requested_restarts_reported = 0
        self._replacements_reported = 0
        self.identifier = AnfisArmax(self.estimator, enabled=self.get_parameter('anfis').value)
        self.names = parameter_names(self.p, self.m, self.order)
        self.next_step = 0
        self.pending: Dict[int, np.ndarray] = {}
        self.arrived: Dict[int, float] = {}
        self.late_inputs = 0
        self._busy_until = -np.inf
        self._input_seen = False
        self.inputs: Dict[int, np.ndarray] = {}
        self._drop = DropCounter(self)
        self.publisher = LoopPublisher(self, 'parameters', self.names, self.dt)
        loop_subscription(self, 'y', self.on_output)
        loop_subscription(self, 'u_applied', self.on_input, field='effort')
        self.create_service(Trigger, '~/restart', self.on_restart)
        # applies input_timeout while waiting; on the steady clock, since the timeout is in
        # wall seconds and simulated time stands still while the loop waits
        self.create_timer(0.05, self._process, clock=Clock(clock_type=ClockType.STEADY_TIME))

        def check_method(values):
            check_choice('identifier_method', values['identifier_method'], ('rml', 'rels'))

        def check_threshold(values):
            check_change_threshold(values['change_threshold'] or None, self.p)

        def apply(changed, _):
            if 'identifier_method' in changed:
                self.estimator.method = changed['identifier_method']
            if 'forgetting' in changed:
                self.estimator.forgetting = changed['forgetting']
            if 'change_threshold' in changed:
                with warnings_to_log(self, FalseAlarmWarning):
                    self.estimator.change_threshold = changed['change_threshold'] or None
            if 'anfis' in changed:
                self.identifier.enabled = bool(changed['anfis'])
            if 'batch_check_level' in changed:
                self.estimator.batch_check_level = changed['batch_check_level']
            if 'unstable_evidence' in changed:
                self.unstable_evidence = float(changed['unstable_evidence'])

        ParameterGuard(self, {'identifier_method': check_method, 'forgetting': lambda v: None,
                              'anfis': lambda v: None, 'change_threshold': check_threshold,
                              'batch_check_level': lambda v: None,
                              'unstable_evidence': lambda values: check_unstable_evidence(
                                  values['unstable_evidence'])}, apply)

    def on_output(self, message: Optional[WireSample]) -> None:
        """``y(k)``: queue it until ``u(k-1)`` is known."""
        step = sample_step(message, self.dt)
        if step is None or not valid_message(message.values, self.p):
            return self._drop('y')
        if step >= self.next_step:
            self.pending[step] = message.values
            self.arrived[step] = time.monotonic()
            self._process()

    def on_input(self, message: Optional[WireSample]) -> None:
        """``u_applied(k)``, what the plant applied: kept for the update with ``y(k+1)``."""
        if take_vector(message, self.m, self.dt, self._drop, 'u_applied', self.inputs):
            self._input_seen = True
            self._process()

    def on_restart(self, request: Trigger.Request, response: Trigger.Response
                   ) -> Trigger.Response:
        """``~/restart``: restart the estimator with the next finite sample it takes."""
        again = self.estimator.restart_requested
        self.estimator.request_restart()
        response.success = True
        response.message = (
            f'the estimator restarts from its current estimate with the first finite y(k), '
            f'k >= {self.next_step}' + (' (already requested)' if again else ''))
        self.get_logger().info(f'~/restart: {response.message}')
        return response

    def _process(self) -> None:
        timeout = self.get_parameter('input_timeout').value
        if not self._input_seen:  # u(0) needs the whole loop discovered: allow for that
            timeout = max(timeout, self.get_parameter('startup_timeout').value)
        while self.pending:
            step = min(self.pending)
            # time spent in our own updates (the warm-start fit can take a second) is not
            # waiting: inputs that came meanwhile are still queued for this node
            waited = time.monotonic() - max(self.arrived[step], self._busy_until)
            if step > self.next_step and waited < timeout:
                return  # a gap: y(next_step) may still come
            have_input = step == 0 or (step - 1) in self.inputs
            if not have_input and waited < timeout:
                return  # lockstep: y(k) is used with u(k-1), so wait for it
            previous = np.zeros(self.m) if step == 0 else self.inputs.get(step - 1)  # u(-1) = 0
            if previous is None:
                previous = self.inputs[max(self.inputs)] if self.inputs else np.zeros(self.m)
                if step > 0:
                    self.late_inputs += 1
                    self.get_logger().warning(
                        f'u({step - 1}) did not come within {timeout:g} s; used the latest '
                        f'input ({self.late_inputs} so far)', throttle_duration_sec=5.0)
            y = self.pending.pop(step)
            del self.arrived[step]
            model = self.identifier.update(y, previous)  # y(k), u(k-1)
            self._busy_until = time.monotonic()
            # a fit handed over late can replay several restarts in one update
            requested = self.estimator.requested_restarts - self._requested_restarts_reported
            detected = self.estimator.restarts - self._restarts_reported - requested
            self._requested_restarts_reported = self.estimator.requested_restarts
            self._restarts_reported = self.estimator.restarts
            if requested:
                self.get_logger().info(
                    f'y({step}): the estimator restarts from its current estimate, as '
                    f'~/restart asked ({self.estimator.restarts} restarts so far)')
            if detected:
                self.get_logger().warning(
                    f'y({step}) signals a change of the plant: the estimator restarts from its '
                    f'current estimate ({self.estimator.restarts} restarts so far)')
            if self.estimator.batch_replacements != self._replacements_reported:
                self._replacements_reported = self.estimator.batch_replacements
                self.get_logger().info(
                    f'y({step}): the batch check rejected the estimate (likelihood-ratio '
                    f'statistic {self.estimator.last_check_statistic:.3g}) and took the batch '
                    'fit of the samples so far')
            status = EstimatorStatus.of(self.estimator, self.unstable_evidence)
            values = np.concatenate([model.theta, model.noise_cov.ravel(), [
                float(status.ready), status.xi_estimate, self.estimator.skipped_samples,
                float(status.unstable), self.estimator.restarts],
                self.identifier.correction])
            self.publisher.publish(step, values)
            self.next_step = step + 1
            for old in [key for key in self.inputs if key < step - 1]:
                del self.inputs[old]


def main(args: Optional[List[str]] = None) -> int:
    """Run the identifier node."""
    from .common import run
    return run([MlIdentifierNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
