"""The self-tuning block-root controller: the joint algorithm of Fig. 4, one sample a step.

Each :meth:`SelfTuningController.step` does, for the sample ``k``:

1. **identify** -- the recursive ML (or RELS) estimator takes ``y(k)`` and
   ``u(k-1)`` and returns ``A_hat, B_hat, D_hat``;
2. **observe** -- the adaptive block observer (eq. 39-40) with the Kalman gain
   ``L_o = D_hat - A_hat`` gives the innovation ``e_bar(k) = y(k) - C_o x_bar(k)``;
3. **design** -- block-root assignment on the estimated block observable model
   gives ``K_FB`` (eq. 45, placed in block controllable coordinates by default)
   and ``K_FF`` (eq. 48); a design that fails a check is rejected, with its
   reason, and the last good gains are kept;
4. **control** -- ``u(k) = -K_FB x_bar(k) + K_FF r(k)`` (eq. 43) plus a PRBS
   dither, limited to the input limits by the ``saturation`` rule
   (:mod:`~blockroots_ros.core.saturation`);
5. **predict** -- ``x_bar(k+1) = A_o x_bar + B_o u + L_o e_bar`` (eq. 40).

The controller's start-up rule and its choice of solvents are described in
:mod:`~blockroots_ros.core.block_root_controller`; the identifier's status they use
in :mod:`~blockroots_ros.core.estimator_status`. The names of those modules, and of
:mod:`~blockroots_ros.core.desired_roots` and :mod:`~blockroots_ros.core.block_observer`,
are also importable from here.
"""

from typing import Literal, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .anfis_identifier import AnfisArmax
from .armax import ArmaxModel, check_model_dimensions
from .block_observer import AdaptiveBlockObserver
from .block_root_controller import (DESIGN_METHODS, REJECTION_REASONS, SOLVENT_OBJECTIVES,
                                    BlockRootController, Design)
from .desired_roots import DesiredRoots
from .estimator_status import UNSTABLE_EVIDENCE, EstimatorStatus, check_unstable_evidence
from .exceptions import ParameterError
from .recursive_armax import BATCH_CHECK_LEVEL, RecursiveArmax
from .saturation import SATURATION_MODES
from .solvent_rechoice import RESEARCH_CERTAINTY
from .validation import as_real_array, check_bool, check_choice, is_integer

__all__ = ['DesiredRoots', 'Design', 'EstimatorStatus', 'AdaptiveBlockObserver',
           'BlockRootController', 'SelfTuningController', 'REJECTION_REASONS',
           'DESIGN_METHODS', 'SATURATION_MODES', 'SOLVENT_OBJECTIVES', 'RESEARCH_CERTAINTY',
           'UNSTABLE_EVIDENCE', 'check_unstable_evidence']


class SelfTuningController:
    """Self-tuning block-root controller (Fig. 4), stepping one sample at a time.

    It composes a :class:`RecursiveArmax`, an :class:`AdaptiveBlockObserver` and a
    :class:`BlockRootController`, exactly as the ROS nodes ``ml_identifier``,
    ``block_observer`` and ``block_root_controller`` do.

    Parameters
    ----------
    outputs, inputs : int
        ``p`` and ``m``; the feedforward of eq. 48 needs ``p = m``.
    order : int
        ``l``; the model has ``n = l p`` states.
    desired : DesiredRoots
        The closed-loop block roots; without solvents, the controller chooses
        them (see :mod:`~blockroots_ros.core.block_root_controller`).
    method : {'rml', 'rels', 'fixed'}
        The identifier; ``'fixed'`` uses ``model`` and never adapts (the
        design with a known model).
    forgetting, forgetting_rate : float
        See :class:`RecursiveArmax`.
    change_threshold, restart_covariance : float
        The identifier's change detector (off with ``change_threshold=None``);
        see :class:`RecursiveArmax`.
    refit_samples : int, optional
        When the identifier re-fits ``A`` and ``B`` after such a restart; see
        :class:`RecursiveArmax`.
    batch_checks : int
        The identifier's checks of its estimate against a batch ML fit after
        the warm start; see :class:`RecursiveArmax`.
    batch_check_level : float
        The chi-square level in ``[0, 1)`` those checks' statistic must exceed
        (``BATCH_CHECK_LEVEL``, 0.999); see :class:`RecursiveArmax`.
    unstable_evidence : float
        The start-up rule closes the loop on a fitted estimate whose ``A`` has a
        root more than this many standard deviations outside the unit circle
        (``UNSTABLE_EVIDENCE``, 4; :attr:`EstimatorStatus.unstable`).
    dither : float or (m,) array_like
        Amplitude of the PRBS added to ``u`` once the loop is closed.
    excitation : float or (m,) array_like
        Amplitude of the PRBS that drives the open-loop start-up.
    excitation_hold : int
        Samples each level of that PRBS is held for (its clock period; 1 is
        white). Holding moves the input's power, at the same amplitude and
        variance, to the low frequencies a slow plant passes, which raises the
        information per sample (Ljung, *System Identification*, ch. 13,
        experiment design): on the robot at 30 dB, a batch ML fit
        of 1000 open-loop samples has xi below 1 % on 36 of 40 seeds with hold
        6, against 32 with a white PRBS (``benchmarks/robot_seeds.py
        --open-loop-fit``). The closed-loop dither stays white.
    u_min, u_max : (m,) array_like
        Input limits; ``u`` is kept within them by the ``saturation`` rule.
    saturation : {'clip', 'scale', 'protect_unstable'}
        How a closed-loop ``u`` beyond the limits is limited: ``'clip'`` (default)
        clips each input; ``'scale'`` shrinks the whole vector until it fits,
        keeping its direction (then clips what limits that exclude 0 still
        require); ``'protect_unstable'`` scales unless that lets an unstable mode
        of the model the gains were designed on grow in one step, and then takes
        the input within the limits that pulls those modes back most
        (:func:`~blockroots_ros.core.saturation.protect_unstable_modes`; it
        predicts with the observer's innovation when :meth:`output` gets it). After
        the robot's jumps (``benchmarks/plant_jumps.py``, seeds 0-89 of
        ``unstable_real`` and 0-29 of ``nonminimum_phase``, 20 N m) it tracks again
        on 89 of 90 and 30 of 30, against 73 and 28 with ``'clip'`` and 57 and 30
        with ``'scale'``.
    design_method : {'controllable', 'paper'}
        Passed to :func:`feedback_gain`; ``'paper'`` is eq. 45 literally and
        does not place the roots.
    design_interval : int
        Re-design every this many steps.
    close_loop_xi : float
        Start-up rule threshold on ``xi_hat`` (not applied to a fitted estimate
        that is unstable beyond its error bars, see
        :mod:`~blockroots_ros.core.block_root_controller`).
    min_open_loop_steps : int, optional
        Start-up rule minimum; the estimator's warm-start length by default.
    max_gain_norm : float
        Designs with ``|K_FB|_F`` above this are rejected as ill-conditioned.
    model : ArmaxModel, optional
        Initial (or, for ``'fixed'``, the only) model.
    seed : int
        Seeds the PRBS.
    dt : float
    warmup : int, optional
        Passed to :class:`RecursiveArmax`.
    solvent_objective : {'robust', 'balanced', 'gain'}
        How solvents are chosen when only eigenvalues are given (see
        :func:`choose_solvents`).
    rechoose_change : float
        Chosen solvents are chosen again when the model has moved by more than
        this fraction, ``|theta - theta_chosen| > rechoose_change |theta|``, or
        when ``|K_FB|`` has grown past three times its value at the choice
        (``inf``: only then).
    rechoose_interval : int
        At most one such new choice every this many steps, except for a tripled
        ``|K_FB|`` on an estimate whose ``xi_hat`` is at most ``close_loop_xi``:
        that one is made at once (unless the last choice failed). This and
        ``rechoose_change`` may change at run time, on ``.controller`` (the
        :class:`BlockRootController`).
    anfis : bool
        Correct the measurement by an online ANFIS before the identifier and the
        observer see it (:class:`AnfisArmax`).
    estimate_delay : {0, 1}
        Which estimate the observer and the design of sample ``k`` use. ``0``
        (Fig. 4's order): identify with ``y(k)`` first, then observe and control
        with that estimate. ``1``: observe and control with the estimate after
        ``y(k-1)``, and update it with ``y(k)`` once ``u(k)`` is out, which takes
        the identifier off the path from ``y(k)`` to ``u(k)`` (the usual way to
        cut the computational delay of a self-tuner; Astrom and Wittenmark,
        *Adaptive Control*, on implementation). Sample 0 has no earlier
        estimate and uses the one after ``y(0)``. ``1`` needs ``anfis`` off:
        the correction of ``y(k)`` is made by the identifier's update.
    adaptation : bool
        Re-design ``K_FB`` and ``K_FF`` on the estimates (default). ``False``
        holds the gains in force, and an open loop open, while the identifier
        and the observer go on; may change at run time, on ``.controller``
        (see :mod:`~blockroots_ros.core.block_root_controller`).
    """

    def __init__(self, outputs: int, inputs: int, order: int, desired: DesiredRoots,
                 method: Literal['rml', 'rels', 'fixed'] = 'rml', forgetting: float = 1.0,
                 forgetting_rate: Optional[float] = None, dither: ArrayLike = 0.05,
                 excitation: ArrayLike = 1.0, u_min: Optional[ArrayLike] = None,
                 u_max: Optional[ArrayLike] = None,
                 design_method: Literal['controllable', 'paper'] = 'controllable',
                 design_interval: int = 1, close_loop_xi: float = 0.01,
                 min_open_loop_steps: Optional[int] = None, max_gain_norm: float = 1e4,
                 model: Optional[ArmaxModel] = None, seed: int = 0, dt: float = 1.0,
                 warmup: Optional[int] = None, solvent_objective: str = 'robust',
                 rechoose_change: float = 0.1, rechoose_interval: int = 50,
                 anfis: bool = False, estimate_delay: int = 0,
                 change_threshold: Optional[float] = None, restart_covariance: float = 1.0,
                 refit_samples: Optional[int] = None, batch_checks: int = 3,
                 batch_check_level: float = BATCH_CHECK_LEVEL,
                 unstable_evidence: float = UNSTABLE_EVIDENCE,
                 saturation: Literal['clip', 'scale'] = 'clip', excitation_hold: int = 1,
                 adaptation: bool = True):
        if not is_integer(estimate_delay) or estimate_delay not in (0, 1):
            raise ParameterError(f'estimate_delay must be 0 or 1, got {estimate_delay!r}')
        anfis = check_bool('anfis', anfis)
        if estimate_delay and anfis:
            raise ParameterError('estimate_delay 1 needs anfis off: the ANFIS correction of '
                                 'y(k) comes with the update on y(k)')
        self.estimate_delay = int(estimate_delay)
        if method == 'fixed' and model is None:
            raise ParameterError("method 'fixed' needs a model")
        if model is not None:
            check_model_dimensions('model', model, outputs, inputs, order)
        self._fixed_model = model
        self.estimator = RecursiveArmax(outputs, inputs, order, method='rml',
                                        forgetting=forgetting, forgetting_rate=forgetting_rate,
                                        initial=model, warmup=warmup, dt=dt,
                                        change_threshold=change_threshold,
                                        restart_covariance=restart_covariance,
                                        refit_samples=refit_samples,
                                        batch_checks=batch_checks,
                                        batch_check_level=batch_check_level)
        self.unstable_evidence = unstable_evidence
        self.identifier = AnfisArmax(self.estimator, enabled=anfis)
        if min_open_loop_steps is None:
            min_open_loop_steps = 0 if method == 'fixed' else self.estimator.warmup
        self.controller = BlockRootController(
            outputs, inputs, order, desired, dither=dither, excitation=excitation, u_min=u_min,
            u_max=u_max, design_method=design_method, design_interval=design_interval,
            close_loop_xi=close_loop_xi, min_open_loop_steps=min_open_loop_steps,
            max_gain_norm=max_gain_norm, seed=seed, solvent_objective=solvent_objective,
            rechoose_change=rechoose_change, rechoose_interval=rechoose_interval,
            saturation=saturation, excitation_hold=excitation_hold, adaptation=adaptation)
        self.observer = AdaptiveBlockObserver(outputs, order)
        self.p, self.m, self.order = self.controller.p, self.controller.m, self.controller.order
        self.n = self.controller.n
        self.dt = self.estimator.dt
        self.method = method
        self.reset()

    @property
    def method(self) -> str:
        """``'rml'``, ``'rels'`` or ``'fixed'``; may change at run time."""
        return self._method

    @method.setter
    def method(self, value: str) -> None:
        check_choice('method', value, ('rml', 'rels', 'fixed'))
        if value == 'fixed' and self._fixed_model is None:
            raise ParameterError("method 'fixed' needs a model")
        if value != 'fixed':
            self.estimator.method = value
        self._method = value

    def use_fixed_model(self, model: ArmaxModel) -> None:
        """Design with ``model`` from the next step on, and stop adapting.

        The design with a known model (the plant's own, say) beside the
        self-tuning one: ``method`` becomes ``'fixed'``, the start-up rule no
        longer waits for samples (``min_open_loop_steps = 0``), and the next step
        re-designs on ``model``. Called again mid-run, it moves the design to a
        new model (the solvents in use stay).

        Parameters
        ----------
        model : ArmaxModel
            With this controller's ``p``, ``m`` and ``l``.
        """
        self._fixed_model = check_model_dimensions('model', model, self.p, self.m, self.order)
        self.method = 'fixed'
        self.controller.min_open_loop_steps = 0
        self.controller._redesign_now = True

    def reset(self) -> None:
        """Back to step 0: open loop, estimator restarted, no gains."""
        self.estimator.reset()
        self.identifier.reset()
        self.observer.reset()
        self.controller.reset()
        self.u = np.zeros(self.m)

    @property
    def model(self) -> ArmaxModel:
        """The model in use: the estimate, or the fixed model."""
        return self._fixed_model if self._method == 'fixed' else self.estimator.model

    @property
    def unstable_evidence(self) -> float:
        """The start-up rule's level for ``status.unstable``; may change between steps."""
        return self._unstable_evidence

    @unstable_evidence.setter
    def unstable_evidence(self, value: float) -> None:
        self._unstable_evidence = check_unstable_evidence(value)

    @property
    def status(self) -> EstimatorStatus:
        """The identifier's status for the start-up rule."""
        if self._method == 'fixed':
            return EstimatorStatus(True, 0.0)
        return EstimatorStatus.of(self.estimator, self.unstable_evidence)

    @property
    def xi_estimate(self) -> float:
        """``trace(P) / |theta|^2``: the estimator's own estimate of its ``xi``."""
        return self.status.xi_estimate

    # the controller's state, for callers of the engine
    desired = property(lambda self: self.controller.desired,
                       lambda self, value: setattr(self.controller, 'desired', value),
                       doc='The desired block roots.')
    design = property(lambda self: self.controller.design, doc='The gains in use.')
    closed_loop = property(lambda self: self.controller.closed_loop, doc='Loop closed?')
    closed_at = property(lambda self: self.controller.closed_at, doc='Step it closed at.')
    counters = property(lambda self: self.controller.counters, doc='Design bookkeeping.')
    rejected_designs = property(lambda self: self.controller.rejected_designs,
                                doc='Rejected designs by reason.')
    k = property(lambda self: self.controller.k, doc='Samples processed.')

    def redesign(self) -> Optional[Design]:
        """Design on the current model now (see :meth:`BlockRootController.redesign`)."""
        return self.controller.redesign(self.model)

    def step(self, y: ArrayLike, r: ArrayLike) -> NDArray[np.float64]:
        """One sample of the joint algorithm; return ``u(k)``.

        Parameters
        ----------
        y : (p,) array_like
            ``y(k)``; NaN entries mark a lost sample (counted, not used).
        r : (p,) array_like
            The reference ``r(k)``.

        Raises
        ------
        DivergedError
            From the identifier's update, on the data of a loop that diverged
            (:meth:`RecursiveArmax.update`; the run cannot go on). With
            ``estimate_delay`` 0 it comes before anything else has taken ``y(k)``; with
            1 the observer and the block-root controller have taken it and ``u(k)``
            is lost.
        """
        output = as_real_array('y', y, (self.p,), finite=False)  # NaN: a lost sample
        corrected = output
        identify = self._method != 'fixed'
        identify_later = identify and self.estimate_delay == 1 and self.controller.k > 0
        if identify and not identify_later:
            self.identifier.update(output, self.u)  # 1. identify with y(k), u(k-1)
            corrected = output - self.identifier.correction  # the ANFIS part, if enabled
        model = self.model  # with estimate_delay 1 (k > 0): the estimate after y(k-1)
        x = self.observer.correct(corrected, model)  # 2. observe (eq. 40)
        u = self.controller.control(x, model, r, self.status, self.observer.form,  # 3.-4.
                                    self.observer.innovation)
        self.observer.predict(u)  # 5. x_bar(k+1)
        if identify_later:
            self.identifier.update(output, self.u)  # 1. after u(k) is out: y(k), u(k-1)
        self.u = u
        return u.copy()
