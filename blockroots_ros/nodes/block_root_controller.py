"""``block_root_controller``: block-root feedback and feedforward (eq. 43-48).

Takes ``state(k)``, ``innovation(k)`` (the observer's ``e_bar(k)``, for the
``protect_unstable`` rule), ``parameters(k)`` and ``r(k)``; publishes ``u(k)`` (efforts)
and ``gains`` (``K_FB[i,j]``, ``K_FF[i,j]``, ``status/closed_loop``,
``status/gain_updates``, ``status/feedforward_updates`` (the steps on which ``K_FF`` was
computed again for a kept ``K_FB``), the rejected-design counts ``rejected/<reason>``,
``status/saturated_steps`` and ``status/protected_steps`` (the steps whose ``u`` was
beyond the limits, and those on which ``saturation: protect_unstable`` took the input
that holds the model's unstable modes back), and ``status/solvent_choices`` and
``status/solvent_searches`` (the solvent choices taken, and the full searches among
them); :func:`gain_names`). ``gains`` at step k holds the design sample k uses (made on
``parameters(k - estimate_delay)``) and the counts after it, taken before ``u(k)``: its
saturation counts are those of steps 0 to k-1.

In real time (``use_sim_time`` false) solvents are chosen on a worker thread, so
that a smallest-gain choice (about a second) does not hold up ``u``; the loop keeps its
solvents, or stays open, until the choice is in. In simulation mode they are
chosen in line, which keeps a lockstep run identical to the offline engine.
"""

from typing import Dict, List, Optional, Tuple

import numpy as np
from rclpy.node import Node

from ..config import DEFAULTS, desired_roots
from ..core.armax import ArmaxModel
from ..core.armax_warm_start import default_warmup
from ..core.block_root_controller import check_max_gain_norm
from ..core.self_tuning import (DESIGN_METHODS, REJECTION_REASONS, SATURATION_MODES,
                                 SOLVENT_OBJECTIVES, BlockRootController, EstimatorStatus)
from ..core.validation import check_amplitudes, check_choice
from .block_observer import declare_estimate_delay, take_parameters
from .common import (
    DaemonExecutor,
    DropCounter,
    LoopPublisher,
    ParameterGuard,
    declare,
    declare_realtime_priority,
    finite_numbers,
    loop_subscription,
    matrix_names,
    take_vector,
)
from .joint_state_wire import WireSample
from .ml_identifier import declare_shape

__all__ = ['BlockRootControllerNode', 'gain_names', 'main']

DESIGN_PARAMETERS = ('desired_poles_real', 'desired_poles_imag', 'desired_solvents',
                     'solvent_choice')
#: Runtime parameters that are the core controller's settings of the same name.
CONTROLLER_SETTINGS = ('design_method', 'saturation', 'dither', 'excitation',
                       'excitation_hold', 'close_loop_xi', 'max_gain_norm', 'rechoose_change',
                       'rechoose_interval', 'adaptation')


def gain_names(outputs: int, inputs: int, order: int) -> List[str]:
    """Names of the ``gains`` message entries, in order (the module notes say what they are)."""
    return (matrix_names('K_FB', inputs, order * outputs) + matrix_names('K_FF', inputs, outputs)
            + ['status/closed_loop', 'status/gain_updates', 'status/feedforward_updates']
            + [f'rejected/{reason}' for reason in REJECTION_REASONS]
            + ['status/saturated_steps', 'status/protected_steps',
               'status/solvent_choices', 'status/solvent_searches'])


class BlockRootControllerNode(Node):
    """Wraps :class:`BlockRootController`, sample by sample in order."""

    def __init__(self, **kwargs):
        super().__init__('block_root_controller', **kwargs)
        self.p, self.m, self.order, self.dt = declare_shape(self)
        declare_realtime_priority(self)
        self.estimate_delay = declare_estimate_delay(self)
        declare(self, 'desired_poles_real', DEFAULTS['desired_poles_real'],
                'real parts of the n = l m desired closed-loop poles, inside the unit circle')
        declare(self, 'desired_poles_imag', DEFAULTS['desired_poles_imag'],
                'imaginary parts; complex poles need their conjugates')
        declare(self, 'desired_solvents', DEFAULTS['desired_solvents'],
                'l m m numbers (row-major solvents) instead of poles; [0.0] for none')
        declare(self, 'solvent_choice', DEFAULTS['solvent_choice'],
                "latent vectors for given poles: 'robust', 'gain', 'balanced' or 'unit'")
        # one amplitude for every input, or a list of one per input (a double or a double array)
        declare(self, 'dither', DEFAULTS['dither'], 'closed-loop PRBS amplitude, >= 0: one '
                'number for every input or one per input', dynamic_typing=True)
        declare(self, 'excitation', DEFAULTS['excitation'], 'open-loop start-up PRBS '
                'amplitude, >= 0: one number for every input or one per input',
                dynamic_typing=True)
        declare(self, 'excitation_hold', DEFAULTS['excitation_hold'],
                'samples each open-loop PRBS level is held (clock period; 1 is white)', False,
                1, 10 ** 6)
        declare(self, 'u_min', DEFAULTS['u_min'], 'lower input limits', read_only=True)
        declare(self, 'u_max', DEFAULTS['u_max'], 'upper input limits', read_only=True)
        declare(self, 'design_method', DEFAULTS['design_method'],
                "'controllable' or 'paper' (eq. 45 literally; does not place the roots)")
        declare(self, 'close_loop_xi', DEFAULTS['close_loop_xi'],
                'close the loop once the estimator reports xi_hat below this (at once when it '
                'reports status/unstable)', False, 0.0, 10.0)
        declare(self, 'max_gain_norm', DEFAULTS['max_gain_norm'],
                'reject a design whose |K_FB| (Frobenius) exceeds this and keep the last good '
                'gains', False, 0.0, float('inf'))
        declare(self, 'rechoose_change', DEFAULTS['rechoose_change'],
                'choose the solvents again once the model has moved by this fraction of '
                '|theta| since the last choice (poles given without latent vectors; inf: '
                'only a tripled |K_FB| calls for a choice)', False, 0.0, float('inf'))
        declare(self, 'rechoose_interval', DEFAULTS['rechoose_interval'],
                'steps between solvent choices; a tripled |K_FB| on an estimate certain '
                'enough to close the loop on is answered at once', False, 1, 10 ** 6)
        declare(self, 'saturation', DEFAULTS['saturation'], "a closed-loop u beyond the "
                "limits: 'clip' each input, 'scale' the whole vector (keeps its direction), "
                "or 'protect_unstable' (scale unless that lets an unstable mode of the model "
                "grow; then the input that holds the unstable modes back)")
        declare(self, 'adaptation', DEFAULTS['adaptation'], 're-design K_FB and K_FF on the '
                'estimates; false holds the gains in force (and an open loop open) until it is '
                'true again')
        declare(self, 'seed', DEFAULTS['seed'], 'PRBS seed', True, 0, 2 ** 31)
        declare(self, 'warmup', -1, 'the identifier warm-up (start-up rule minimum); -1 auto',
                True, -1, 10 ** 7)
        values = {name: self.get_parameter(name).value for name in DESIGN_PARAMETERS}
        desired = desired_roots(values, self.m, self.order)  # ConfigError stops main()
        warmup = self.get_parameter('warmup').value
        # the identifier's warm-up (its parameter's range keeps it an integer >= -1)
        minimum = default_warmup(self.p, self.m, self.order) if warmup < 0 else warmup
        choice = self.get_parameter('solvent_choice').value
        self._solvent_worker = None if self.get_parameter('use_sim_time').value else \
            DaemonExecutor('solvent_choice')
        self.controller = BlockRootController(
            self.p, self.m, self.order, desired, dither=self.get_parameter('dither').value,
            excitation=self.get_parameter('excitation').value,
            excitation_hold=self.get_parameter('excitation_hold').value,
            u_min=finite_numbers('u_min', self.get_parameter('u_min').value, self.m),
            u_max=finite_numbers('u_max', self.get_parameter('u_max').value, self.m),
            design_method=self.get_parameter('design_method').value,
            close_loop_xi=self.get_parameter('close_loop_xi').value,
            max_gain_norm=self.get_parameter('max_gain_norm').value,
            rechoose_change=self.get_parameter('rechoose_change').value,
            rechoose_interval=self.get_parameter('rechoose_interval').value,
            min_open_loop_steps=minimum, seed=self.get_parameter('seed').value,
            solvent_objective='robust' if choice == 'unit' else choice,
            solvent_executor=self._solvent_worker,
            saturation=self.get_parameter('saturation').value,
            adaptation=self.get_parameter('adaptation').value)
        self.gain_names = gain_names(self.p, self.m, self.order)
        self.states: Dict[int, np.ndarray] = {}
        self.models: Dict[int, Tuple[ArmaxModel, EstimatorStatus, np.ndarray]] = {}
        self.references: Dict[int, np.ndarray] = {}
        self.innovations: Dict[int, np.ndarray] = {}
        self.next_step = 0
        self._unsent_gains: Optional[np.ndarray] = None
        self._drop = DropCounter(self)
        self.input_names = [f'u{i + 1}' for i in range(self.m)]
        self.u_publisher = LoopPublisher(self, 'u', self.input_names, self.dt, field='effort')
        self.gain_publisher = LoopPublisher(self, 'gains', self.gain_names, self.dt)
        loop_subscription(self, 'state', self.on_state)
        loop_subscription(self, 'innovation', self.on_innovation)
        loop_subscription(self, 'parameters', self.on_parameters)
        loop_subscription(self, 'r', self.on_reference)

        def check_design(values):
            desired_roots(values, self.m, self.order)  # raises ConfigError, a ValueError
            check_choice('solvent_choice', values['solvent_choice'],
                         SOLVENT_OBJECTIVES + ('unit',))

        def check_method(values):
            check_choice('design_method', values['design_method'], DESIGN_METHODS)

        def check_saturation(values):
            check_choice('saturation', values['saturation'], SATURATION_MODES)

        checks = {name: check_design for name in DESIGN_PARAMETERS}
        checks.update(design_method=check_method, saturation=check_saturation,
                      dither=lambda values: check_amplitudes('dither', values['dither'], self.m),
                      excitation=lambda values: check_amplitudes('excitation',
                                                                 values['excitation'], self.m),
                      max_gain_norm=lambda values: check_max_gain_norm(values['max_gain_norm']))
        ParameterGuard(self, checks, self._apply)

    def _apply(self, changed, proposed) -> None:
        if any(name in changed for name in DESIGN_PARAMETERS):
            choice = proposed['solvent_choice']
            self.controller.solvent_objective = 'robust' if choice == 'unit' else choice
            self.controller.desired = desired_roots(proposed, self.m, self.order)
            if self.controller.closed_loop and self.controller.desired.solvents is None and \
                    self.controller.design is not None and self._solvent_worker is None:
                # in real time the next step starts the choice on the worker instead
                self.controller.choose_solvents(self.controller.design.model)
        for name in CONTROLLER_SETTINGS:
            if name in changed:
                setattr(self.controller, name, changed[name])

    def on_state(self, message: Optional[WireSample]) -> None:
        """``x_bar(k)``."""
        if take_vector(message, self.order * self.p, self.dt, self._drop, 'state', self.states):
            self._process()

    def on_parameters(self, message: Optional[WireSample]) -> None:
        """``parameters(k)``."""
        if take_parameters(self, message, self.models):
            self._process()

    def on_innovation(self, message: Optional[WireSample]) -> None:
        """``innovation(k)``, the observer's ``e_bar(k)``."""
        if take_vector(message, self.p, self.dt, self._drop, 'innovation', self.innovations):
            self._process()

    def on_reference(self, message: Optional[WireSample]) -> None:
        """``r(k)``."""
        if take_vector(message, self.p, self.dt, self._drop, 'r', self.references):
            self._process()

    def _process(self) -> None:
        # adapt() needs only parameters(k), so it runs as soon as they arrive, while the
        # observer computes x_bar(k); output() then only multiplies (eq. 43).
        while True:
            step = self.next_step
            if not self.controller.adapted:  # the controller's step is next_step
                if step not in self.models:
                    return
                model, status, _ = self.models.pop(step)
                self.controller.adapt(model, status)
                self._unsent_gains = self._gain_values()  # before output(k), wherever sent
            if not (step in self.states and step in self.innovations
                    and step in self.references):
                self._publish_gains(step)  # off the critical path while x_bar(k) is on its way
                return
            u = self.controller.output(self.states.pop(step), self.references.pop(step),
                                       self.innovations.pop(step))
            self.u_publisher.publish(step, u)
            self._publish_gains(step)
            self.next_step = step + 1

    def _publish_gains(self, step: int) -> None:
        if self._unsent_gains is not None:
            self.gain_publisher.publish(step, self._unsent_gains)
            self._unsent_gains = None

    def _gain_values(self) -> np.ndarray:
        design = self.controller.design
        counters = self.controller.counters
        K = design.K.ravel() if design is not None else np.full(self.m * self.order * self.p,
                                                                np.nan)
        F = design.F.ravel() if design is not None else np.full(self.m * self.p, np.nan)
        return np.concatenate([K, F, [float(self.controller.closed_loop),
                                      counters.gain_updates, counters.feedforward_updates],
                               [counters.rejected[r] for r in REJECTION_REASONS],
                               [counters.saturated_steps, counters.protected_steps,
                                counters.solvent_choices, counters.solvent_searches]])


def main(args: Optional[List[str]] = None) -> int:
    """Run the controller node."""
    from .common import run
    return run([BlockRootControllerNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
