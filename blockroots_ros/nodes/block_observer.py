"""``block_observer``: the adaptive block observer (eq. 39-40).

Takes ``y(k)`` and ``parameters(k)`` (``parameters(k-1)`` with ``estimate_delay``
1), publishes ``innovation`` = ``e_bar(k) = y(k) - C_o x_bar(k)`` (names ``e1 ..
ep``; zero for a lost ``y(k)``), ``state`` = ``x_bar(k)`` (names ``x1 .. xn``) and
``observer_gain`` = ``L_o = D_hat - A_hat`` (names ``L_o[i,j]``), then takes
``u_applied(k)``, the input the plant applied (see ``ml_identifier``), to predict
``x_bar(k+1)``. The controller needs the innovation for its
``protect_unstable`` saturation rule.
"""

from typing import Dict, List, Optional, Tuple

import numpy as np
from rclpy.node import Node

from ..config import DEFAULTS
from ..core.armax import ArmaxModel, theta_size
from ..core.self_tuning import AdaptiveBlockObserver, EstimatorStatus
from .common import (
    DropCounter,
    LoopPublisher,
    declare,
    declare_realtime_priority,
    loop_subscription,
    matrix_names,
    sample_step,
    take_vector,
    valid_message,
)
from .joint_state_wire import WireSample
from .ml_identifier import LATER_STATUS_NAMES, STATUS_NAMES, declare_shape, parameter_names

__all__ = ['BlockObserverNode', 'model_from_message', 'declare_estimate_delay', 'take_parameters',
           'main']


def declare_estimate_delay(node: Node) -> int:
    """Declare and read ``estimate_delay``: which ``parameters`` sample ``k`` uses."""
    declare(node, 'estimate_delay', DEFAULTS['estimate_delay'],
            'sample k observes and controls with parameters(k) (0) or parameters(k-1) '
            '(1: the identifier is off the path from y(k) to u(k)); the observer and the '
            'controller must agree', True, 0, 1)
    return node.get_parameter('estimate_delay').value


def take_parameters(node: Node, message: Optional[WireSample], into: Dict[int, tuple]) -> bool:
    """Store a decoded ``parameters`` message's model under the sample that uses it.

    That is its own sample index, or the next one with ``node.estimate_delay``
    1 (and sample 0 then also uses ``parameters(0)``, as
    :class:`SelfTuningController` does). A malformed message is counted.
    """
    step = sample_step(message, node.dt)
    parsed = None if step is None else model_from_message(message, node.p, node.m, node.order)
    if parsed is None:
        node._drop('parameters')
        return False
    if node.estimate_delay and step == 0:
        into[0] = parsed
    into[step + node.estimate_delay] = parsed
    return True


def model_from_message(message: WireSample, outputs: int, inputs: int, order: int
                       ) -> Optional[Tuple[ArmaxModel, EstimatorStatus, np.ndarray]]:
    """``(ArmaxModel, EstimatorStatus, correction)`` from decoded ``parameters``, or ``None``.

    The values are taken by name when the names are not exactly ours in our order;
    a status entry added since a log was written (``LATER_STATUS_NAMES``) may be
    missing, and reads NaN.
    """
    names = parameter_names(outputs, inputs, order)
    ordered = message.values
    if message.names != names:
        if len(message.names) != len(ordered):
            return None
        values = dict(zip(message.names, ordered))
        if not all(name in values or name in LATER_STATUS_NAMES for name in names):
            return None
        ordered = np.array([values.get(name, np.nan) for name in names])
    size = theta_size(outputs, inputs, order)
    theta = ordered[:size]
    if not valid_message(theta, size):
        return None
    model = ArmaxModel.from_theta(theta, outputs, inputs, order)
    status = dict(zip(STATUS_NAMES, ordered[size + outputs * outputs:]))
    correction_start = size + outputs * outputs + len(STATUS_NAMES)
    return (model, EstimatorStatus(bool(status['status/ready']),
                                   float(status['status/xi_estimate']),
                                   bool(status['status/unstable'])),
            np.array(ordered[correction_start:correction_start + outputs]))


class BlockObserverNode(Node):
    """Wraps :class:`AdaptiveBlockObserver`, sample by sample in order."""

    def __init__(self, **kwargs):
        super().__init__('block_observer', **kwargs)
        self.p, self.m, self.order, self.dt = declare_shape(self)
        declare_realtime_priority(self)
        self.estimate_delay = declare_estimate_delay(self)
        self._correction_ignored = False
        self.observer = AdaptiveBlockObserver(self.p, self.order)
        self.n = self.observer.n
        self.state_names = [f'x{i + 1}' for i in range(self.n)]
        self.gain_names = matrix_names('L_o', self.n, self.p)
        self.outputs: Dict[int, np.ndarray] = {}
        self.models: Dict[int, tuple] = {}
        self.inputs: Dict[int, np.ndarray] = {}
        self.next_correct = 0
        self.predicted_to = 0  # x_bar is the prediction for this step
        self._drop = DropCounter(self)
        self.innovation_publisher = LoopPublisher(
            self, 'innovation', [f'e{i + 1}' for i in range(self.p)], self.dt)
        self.state_publisher = LoopPublisher(self, 'state', self.state_names, self.dt)
        self.gain_publisher = LoopPublisher(self, 'observer_gain', self.gain_names, self.dt)
        loop_subscription(self, 'y', self.on_output)
        loop_subscription(self, 'u_applied', self.on_input, field='effort')
        loop_subscription(self, 'parameters', self.on_parameters)

    def on_output(self, message: Optional[WireSample]) -> None:
        """``y(k)``."""
        if take_vector(message, self.p, self.dt, self._drop, 'y', self.outputs):
            self._process()

    def on_parameters(self, message: Optional[WireSample]) -> None:
        """``parameters(k)``."""
        if take_parameters(self, message, self.models):
            self._process()

    def on_input(self, message: Optional[WireSample]) -> None:
        """``u_applied(k)``."""
        if take_vector(message, self.m, self.dt, self._drop, 'u_applied', self.inputs):
            self._process()

    def _process(self) -> None:
        while True:
            step = self.next_correct
            if self.predicted_to < step:
                if (step - 1) not in self.inputs:
                    return
                self.observer.predict(self.inputs.pop(step - 1))  # x_bar(step), eq. 40
                self.predicted_to = step
            if step not in self.outputs or step not in self.models:
                return
            model, _, correction = self.models.pop(step)
            if self.estimate_delay and np.any(correction != 0.0):
                # parameters(k-1) carry the correction of y(k-1), not of y(k)
                if not self._correction_ignored:
                    self.get_logger().warning('the identifier runs ANFIS, but with '
                                              'estimate_delay 1 its correction is ignored')
                    self._correction_ignored = True
                correction = np.zeros(self.p)
            # y minus the identifier's ANFIS correction (zero when it is off)
            x = self.observer.correct(self.outputs.pop(step) - correction, model)
            self.innovation_publisher.publish(step, self.observer.innovation)  # eq. 40
            self.state_publisher.publish(step, x)
            self.gain_publisher.publish(step, self.observer.form.L_o.ravel())
            self.next_correct = step + 1


def main(args: Optional[List[str]] = None) -> int:
    """Run the observer node."""
    from .common import run
    return run([BlockObserverNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
