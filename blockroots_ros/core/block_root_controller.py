"""Block-root state feedback with feedforward (eq. 43-48), one sample a step.

:class:`BlockRootController` designs ``K_FB`` (eq. 45) and ``K_FF`` (eq. 48) on each
estimate, keeps the last good gains when a design fails a check, and limits ``u``.
When a step's re-design in the closed loop is rejected on an estimate certain enough
to close the loop on (the start-up rule's ``xi_hat`` condition below; closing needs a
design on a recent estimate anyway), ``K_FF`` is computed again for
the kept ``K_FB`` on that estimate (eq. 48), if its ``A_o - B_o K_FB`` is stable:
eq. 48 gives unit gain to the steady state of the feedback in use on the model the
observer now uses, and a ``K_FF`` kept from an older estimate misses it by as much
as that estimate missed the plant's DC gain. Otherwise, and on an uncertain estimate
(the one a restart after a plant change leaves), the kept ``K_FF`` stays.

``adaptation`` (on by default; may change at run time) is the self-tuner's
usual switch: off, :meth:`BlockRootController.adapt` leaves the design alone,
so ``K_FB`` and ``K_FF`` stay those in force, an open loop stays open on its
start-up excitation, and the steps make no re-design and no solvent choice.
Desired roots set meanwhile (with the solvents chosen for them) and a
background choice that came in take effect with the first re-design once it
is back on.

Start-up rule: the loop stays open, driven by a PRBS of amplitude
``excitation`` whose levels are held ``excitation_hold`` samples, until all of
these hold, and is closed for good at that step:

* at least ``min_open_loop_steps`` samples have been seen (by default the
  estimator's warm-start length, so that its batch re-initialisation is done);
* the estimator's own estimate of its relative error,
  ``xi_hat = trace(P) / |theta|^2``, is at most ``close_loop_xi``;
* a design on the current estimate (within the last ``design_interval``
  steps) passes every check; solvents still to be chosen (see below) are
  chosen on that estimate first, and while no design passes the choice is
  tried again every ``rechoose_interval`` steps.

An estimate that comes from a batch fit (the warm start, a put-off warm start
or a re-fit after a detected change) and whose ``A`` has a root more than
``unstable_evidence`` (``UNSTABLE_EVIDENCE``, 4) standard deviations outside the
unit circle (:func:`instability_evidence`; ``EstimatorStatus.unstable``) stands in for the
second condition: the open loop then diverges, so waiting for ``xi_hat`` would
only let the state grow past what the input limits can bring back (the robot
jumping to an unstable plant before its loop had closed).

Solvents: given solvents (or eigenvalues with latent vectors) are used as
they are. Given only eigenvalues, the controller uses the unit-vector
solvents until the estimate is ready to close the loop, then chooses the
latent vectors on the model it has (the freedom Section 4.2 describes): by
default from the robust eigenstructure (:func:`robust_solvents`), or for the
smallest gain (``solvent_objective='gain'`` or ``'balanced'``). It chooses
again when ``|K_FB|`` on the current estimate is over three times
(``GAIN_GROWTH``, :mod:`~blockroots_ros.core.solvent_rechoice`) what it was at the
last choice, or the model has moved by more than ``rechoose_change``
(10 %) of ``|theta|``, at most every ``rechoose_interval`` steps; for a tripled
gain at once if the estimate is certain enough to close the loop on (the
second condition of the start-up rule) and the last choice did not fail. A
smallest-gain choice also starts from the solvents in use, so it
never needs more gain than keeping them. Such a later choice refines the
solvents in use (one local search), and makes a full search again when the
refined ones need over three times the gain the last search found, or once the
estimator's ``xi_hat`` has fallen to half what it was at the last search
(``RESEARCH_CERTAINTY``), about each time the samples double: the solvents a
search finds on a rough estimate can sit on a branch that needs a hundred
times the gain the model needs once it is known better, and refining them
stays on that branch.
"""

import concurrent.futures
import functools
from dataclasses import dataclass, field
from typing import Dict, Literal, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, InnovationsForm
from .canonical_forms import _controllability_transforms
from .desired_roots import DesiredRoots
from .estimator_status import EstimatorStatus
from .exceptions import (
    ConjugatePairError,
    DesignError,
    NotBlockControllableError,
    ParameterError,
    ShapeError,
    SingularVandermondeError,
    StepOrderError,
)
from .matrix_polynomial import monic_coefficients
from .placement import _controllable_gain, _feedforward_gain, feedback_gain, pole_distance
from .saturation import (SATURATION_MODES, UnstableModes, protect_unstable_modes,
                         scale_into_limits)
from .signals import prbs
from .solvent_rechoice import ChoiceRecord, ChoiceRequest, SolventProposal, propose_solvents
from .solvents import solvent_eigenvalues
from .validation import (as_real_array, check_amplitudes, check_bool, check_choice,
                         check_integer, check_limits, check_number)

__all__ = ['BlockRootController', 'Design', 'REJECTION_REASONS', 'DESIGN_METHODS',
           'SOLVENT_OBJECTIVES', 'check_max_gain_norm']


#: The reasons a design is rejected, as counted in ``rejected_designs``.
REJECTION_REASONS = ('not_block_controllable', 'ill_conditioned', 'design_failed')
#: ``design_method`` values: eq. 45 on the controllable form, or literally.
DESIGN_METHODS = ('controllable', 'paper')
#: ``solvent_objective`` values (see :func:`~blockroots_ros.core.solvent_design.
#: choose_solvents`).
SOLVENT_OBJECTIVES = ('robust', 'balanced', 'gain')


@dataclass
class Design:
    """One set of gains and the model they were designed on.

    Attributes
    ----------
    step : int
    K : (m, n) ndarray
        ``K_FB``.
    F : (m, m) ndarray
        ``K_FF``; the controller may compute it again while it keeps ``K``
        (``feedforward_step``).
    placed : (n,) complex ndarray
        ``eig(A_o - B_o K)`` on the estimated model.
    model : ArmaxModel
        The estimate ``K`` (and ``placed``) were designed on.
    feedforward_step : int
        The step ``F`` was computed at: ``step``, or the last later step whose
        re-design was rejected and which computed ``F`` for this ``K`` on its own
        estimate (eq. 48; :class:`BlockRootController`'s notes).
    """

    step: int
    K: NDArray
    F: NDArray
    placed: NDArray
    model: ArmaxModel
    feedforward_step: int

    @functools.cached_property
    def unstable_modes(self) -> Optional[UnstableModes]:
        """The unstable modes of :attr:`model` (``None`` if none), computed when first asked."""
        form = self.model.innovations_form()
        return UnstableModes.of(form.A_o, form.B_o)


@dataclass
class _Counters:
    gain_updates: int = 0
    feedforward_updates: int = 0  # K_FF computed again for a kept K_FB (module notes)
    rejected: Dict[str, int] = field(default_factory=lambda: dict.fromkeys(REJECTION_REASONS, 0))
    last_rejection: str = ''
    saturated_steps: int = 0
    protected_steps: int = 0  # saturated steps that took the input protecting unstable modes
    solvent_choices: int = 0
    solvent_searches: int = 0  # the full searches among them (the others refine)


class BlockRootController:
    """Block-root state feedback with feedforward and the start-up rule (eq. 43-48).

    :meth:`control` re-designs ``K_FB, K_FF`` on the model of step ``k`` and returns
    ``u(k) = -K_FB x_bar(k) + K_FF r(k)`` plus dither, clipped to the limits; before
    the loop closes it returns the open-loop excitation. Parameters as for
    :class:`SelfTuningController`, and

    solvent_executor : concurrent.futures.Executor, optional
        Choose solvents there, off the control path: a smallest-gain choice takes
        seconds, which a real-time loop cannot wait for. Until the choice is in,
        the loop keeps the solvents it has (and stays open at start-up); the
        choice is taken at the first step after it is done, unless the desired
        roots changed meanwhile. ``None`` (default) chooses in line, which keeps
        a run deterministic (the offline engine and lockstep mode).
    """

    def __init__(self, outputs: int, inputs: int, order: int, desired: DesiredRoots,
                 dither: ArrayLike = 0.05, excitation: ArrayLike = 1.0,
                 u_min: Optional[ArrayLike] = None, u_max: Optional[ArrayLike] = None,
                 design_method: Literal['controllable', 'paper'] = 'controllable',
                 design_interval: int = 1, close_loop_xi: float = 0.01,
                 min_open_loop_steps: int = 0, excitation_hold: int = 1,
                 max_gain_norm: float = 1e4, seed: int = 0,
                 solvent_objective: str = 'robust', rechoose_change: float = 0.1,
                 rechoose_interval: int = 50,
                 solvent_executor: Optional[concurrent.futures.Executor] = None,
                 saturation: Literal['clip', 'scale'] = 'clip', adaptation: bool = True):
        self.p, self.m, self.order = (
            check_integer(name, value, 'a positive integer', 1)
            for name, value in (('outputs', outputs), ('inputs', inputs), ('order', order)))
        if self.p != self.m:
            raise ShapeError(f'the feedforward gain (eq. 48) needs as many outputs as inputs; '
                             f'got p = {self.p}, m = {self.m}')
        self.n = self.order * self.p
        self.solvent_executor = solvent_executor
        self._pending_choice: Optional[concurrent.futures.Future] = None
        self._generation = 0  # counts changes of the desired roots
        self.closed_loop = False  # reset() below starts the run open too
        self.desired = desired
        self.u_min = check_limits('u_min', u_min, self.m, -np.inf)
        self.u_max = check_limits('u_max', u_max, self.m, np.inf)
        if np.any(self.u_min >= self.u_max):
            raise ParameterError('every u_min must be below its u_max')
        self.dither = dither
        self.excitation = excitation
        self.excitation_hold = excitation_hold
        self.design_method = design_method
        self.design_interval = check_integer('design_interval', design_interval,
                                             'an integer of at least 1', 1)
        self.close_loop_xi = close_loop_xi
        self.min_open_loop_steps = check_integer('min_open_loop_steps', min_open_loop_steps,
                                                 'a non-negative integer', 0)
        self.max_gain_norm = max_gain_norm
        self.seed = check_integer('seed', seed, 'a non-negative integer', 0)
        self.solvent_objective = check_choice('solvent_objective', solvent_objective,
                                              SOLVENT_OBJECTIVES)
        self.rechoose_change = rechoose_change
        self.rechoose_interval = rechoose_interval
        self.saturation = saturation
        self.adaptation = adaptation
        self.reset()

    # ---------------------------------------------------------------- settings
    @property
    def adaptation(self) -> bool:
        """Whether :meth:`adapt` re-designs on the estimates (module notes); may change."""
        return self._adaptation

    @adaptation.setter
    def adaptation(self, value: bool) -> None:
        self._adaptation = check_bool('adaptation', value)

    @property
    def close_loop_xi(self) -> float:
        """The start-up rule's level for the estimator's ``xi_hat``; may change at run time."""
        return self._close_loop_xi

    @close_loop_xi.setter
    def close_loop_xi(self, value: float) -> None:
        self._close_loop_xi = check_number('close_loop_xi', value, 'a non-negative number',
                                           lambda number: np.isfinite(number) and number >= 0)

    @property
    def max_gain_norm(self) -> float:
        """Designs with ``|K_FB|_F`` above this are rejected; may change at run time."""
        return self._max_gain_norm

    @max_gain_norm.setter
    def max_gain_norm(self, value: float) -> None:
        self._max_gain_norm = check_max_gain_norm(value)

    @property
    def rechoose_change(self) -> float:
        """The model's move, as a fraction of ``|theta|``, that calls for a new solvent choice.

        ``inf`` leaves only the tripled gain to call for one. May change at run time, like
        :attr:`rechoose_interval`.
        """
        return self._rechoose_change

    @rechoose_change.setter
    def rechoose_change(self, value: float) -> None:
        self._rechoose_change = check_number('rechoose_change', value, 'a non-negative number',
                                             lambda number: number >= 0)

    @property
    def rechoose_interval(self) -> int:
        """The steps between solvent choices, but for a tripled gain on a certain estimate."""
        return self._rechoose_interval

    @rechoose_interval.setter
    def rechoose_interval(self, value: int) -> None:
        self._rechoose_interval = check_integer('rechoose_interval', value,
                                                'an integer of at least 1', 1)

    @property
    def saturation(self) -> str:
        """``'clip'`` or ``'scale'``: how a closed-loop ``u`` beyond the limits is limited."""
        return self._saturation

    @saturation.setter
    def saturation(self, value: str) -> None:
        self._saturation = check_choice('saturation', value, SATURATION_MODES)

    @property
    def design_method(self) -> str:
        """``'controllable'`` or ``'paper'``."""
        return self._design_method

    @design_method.setter
    def design_method(self, value: str) -> None:
        self._design_method = check_choice('design_method', value, DESIGN_METHODS)
        self._redesign_now = True

    @property
    def desired(self) -> DesiredRoots:
        """The desired block roots; setting them re-designs at the next step.

        Given only eigenvalues, the solvents are chosen again (see the module notes).
        With a ``solvent_executor`` a closed loop keeps the solvents in use, and
        re-designs on them, until that choice is in.
        """
        return self._desired

    @desired.setter
    def desired(self, value: DesiredRoots) -> None:
        if value.order != self.m or value.eigenvalues.size != self.n:
            raise ShapeError(f'desired roots must be {self.n} poles in solvents of size {self.m}'
                             f', got {value.eigenvalues.size} in size {value.order}')
        self._desired = value
        # a closed loop with a solvent_executor keeps the solvents in use until the choice
        # for the new roots is in: the unit-vector ones can need far more gain
        keep_in_use = self.closed_loop and self.solvent_executor is not None
        if value.solvents is not None:
            self._set_solvents(value.solvents)
        elif not keep_in_use:
            self._set_solvents(value.unit_solvents())
        self._record = ChoiceRecord()  # of the last choice for these roots
        self._needs_choice = value.solvents is None
        self._generation += 1  # a choice still running for the old roots is dropped
        self._pending_choice = None
        self._redesign_now = True

    def _set_solvents(self, solvents: NDArray) -> None:
        self._solvents = solvents
        self._solvent_eigenvalues = solvent_eigenvalues(solvents)  # what a design places
        self._desired_coefficients: Optional[NDArray] = None  # computed at the next design

    @property
    def solvents(self) -> NDArray:
        """The solvents in use (given, or chosen)."""
        return self._solvents

    @property
    def dither(self) -> NDArray:
        """Closed-loop PRBS amplitude per input."""
        return self._dither

    @dither.setter
    def dither(self, value: ArrayLike) -> None:
        self._dither = check_amplitudes('dither', value, self.m)

    @property
    def excitation(self) -> NDArray:
        """Open-loop PRBS amplitude per input."""
        return self._excitation

    @excitation.setter
    def excitation(self, value: ArrayLike) -> None:
        self._excitation = check_amplitudes('excitation', value, self.m)

    @property
    def excitation_hold(self) -> int:
        """Samples each level of the open-loop PRBS is held for (its clock period)."""
        return self._excitation_hold

    @excitation_hold.setter
    def excitation_hold(self, value: int) -> None:
        self._excitation_hold = check_integer('excitation_hold', value,
                                              'an integer of at least 1', 1)

    @property
    def rejected_designs(self) -> Dict[str, int]:
        """Rejected designs counted by reason (:data:`REJECTION_REASONS`)."""
        return dict(self.counters.rejected)

    def reset(self) -> None:
        """Open loop, no gains, step 0."""
        self.k = 0
        self.closed_loop = False
        self.closed_at: Optional[int] = None
        self.design: Optional[Design] = None
        self._adapted_step = -1
        self._step_form: Optional[InnovationsForm] = None  # of the model adapt() took
        self.counters = _Counters()
        self._prbs = prbs(4096, self.m, np.random.default_rng(self.seed))
        self.desired = self._desired

    # ---------------------------------------------------------------- design
    def choose_solvents(self, model: ArmaxModel, xi_estimate: float = np.inf) -> bool:
        """Choose solvents for the desired eigenvalues on ``model``; ``False`` on failure.

        A smallest-gain choice also starts from the solvents in use, so that it never
        needs more gain on ``model`` than keeping them would. Once a full search
        has chosen them, a new choice for the same objective only refines the
        solvents in use (one local search instead of one per grouping and start); it
        searches again if the refined ones need more than three times the gain
        the last search found, or if ``xi_estimate`` (the estimator's ``xi_hat``
        for ``model``) is at most ``1 / RESEARCH_CERTAINTY`` of its value at the
        last search. This always chooses in line; :meth:`adapt` uses
        ``solvent_executor`` when there is one.

        Parameters
        ----------
        model : ArmaxModel
            The estimate to choose on.
        xi_estimate : float
            Its ``xi_hat``; ``inf`` when unknown.

        Returns
        -------
        bool
            Whether solvents were chosen (a failure is counted as a rejected design).
        """
        return self._take_choice(propose_solvents(self._choice_request(model, xi_estimate)))

    def _choice_request(self, model: ArmaxModel, xi_estimate: float) -> ChoiceRequest:
        """The inputs of a choice on ``model`` (see :func:`propose_solvents`)."""
        objective = self.solvent_objective
        return ChoiceRequest(self._generation, objective, self._desired.eigenvalues,
                             self._solvents.copy(),
                             self._record.refine_within(xi_estimate, objective), self.seed,
                             model, float(xi_estimate))

    def _take_choice(self, proposal: SolventProposal) -> bool:
        """Put a proposal of :func:`propose_solvents` in force; ``False`` if it failed."""
        if proposal.generation != self._generation:
            return False  # made for desired roots since replaced
        choice = proposal.choice
        if choice is None:
            self._reject('design_failed', f'choosing solvents: {proposal.error}')
            return False
        self._record.taken(proposal, self.k)
        self.counters.solvent_searches += int(proposal.searched)
        self._set_solvents(choice.solvents)
        self.counters.solvent_choices += 1
        return True

    def _choose(self, model: ArmaxModel, xi_estimate: float) -> Optional[bool]:
        """Choose in line, or start a choice on ``solvent_executor``: ``None`` while one runs."""
        if self.solvent_executor is None:
            return self.choose_solvents(model, xi_estimate)
        if self._pending_choice is None:
            self._pending_choice = self.solvent_executor.submit(
                propose_solvents, self._choice_request(model, xi_estimate))
        return None

    def _choose_and_redesign(self, model: ArmaxModel, form: InnovationsForm,
                             xi_estimate: float) -> None:
        """:meth:`_choose`, then re-design on the new solvents.

        A failed choice is retried ``rechoose_interval`` steps later, not every step.
        """
        chosen = self._choose(model, xi_estimate)
        if chosen:
            self.redesign(model, form)
        elif chosen is not None:
            self._record.failed_at(self.k)

    def _collect_choice(self, model: ArmaxModel, form: InnovationsForm) -> None:
        """Take a background choice that is done (see ``solvent_executor``)."""
        pending = self._pending_choice
        if pending is None or not pending.done():
            return
        self._pending_choice = None
        proposal = pending.result()
        if self._take_choice(proposal):
            self.redesign(model, form)
        elif proposal.generation == self._generation:
            self._record.failed_at(self.k)  # tried again rechoose_interval steps later

    def redesign(self, model: ArmaxModel, form: Optional[InnovationsForm] = None
                 ) -> Optional[Design]:
        """Design ``K_FB, K_FF`` on ``model``; keep the last good ones on failure.

        Parameters
        ----------
        model : ArmaxModel
        form : InnovationsForm, optional
            ``model.innovations_form()``, if the caller has it already.

        Returns
        -------
        Design or None
            The new design, or ``None`` if it was rejected (the reason is in
            :attr:`counters` and :attr:`rejected_designs`).
        """
        form = model.innovations_form() if form is None else form
        try:
            if self._design_method == 'controllable':
                # the desired A_d1 .. A_dl change only with the solvents: keep them
                if self._desired_coefficients is None:
                    self._desired_coefficients = monic_coefficients(self._solvents)
                transform, inverse = _controllability_transforms(form.A_o, form.B_o)
                K = _controllable_gain(form.A_o, transform, self._desired_coefficients, inverse)
            else:
                K = feedback_gain(form.A_o, form.B_o, self._solvents, method='paper')
        except NotBlockControllableError as error:
            return self._reject('not_block_controllable', str(error))
        except (SingularVandermondeError, ConjugatePairError) as error:
            return self._reject('ill_conditioned', str(error))
        except (DesignError, ShapeError, np.linalg.LinAlgError) as error:
            return self._reject('design_failed', str(error))
        norm = float(np.linalg.norm(K))
        if not np.isfinite(norm):
            return self._reject('design_failed', 'the feedback gain is not finite')
        if norm > self.max_gain_norm:
            return self._reject('ill_conditioned', f'|K_FB| = {norm:.3g} exceeds '
                                f'max_gain_norm = {self.max_gain_norm:.3g}')
        placed = np.linalg.eigvals(form.A_o - form.B_o @ K)
        if self._design_method == 'controllable':
            error = pole_distance(placed, self._solvent_eigenvalues)
            if error > 1e-6:
                return self._reject('design_failed', f'placed poles miss the desired ones by '
                                    f'{error:.3g}')
        try:
            F = _feedforward_gain(form.A_o, form.B_o, form.C_o, K)  # eq. 48
        except DesignError as error:
            return self._reject('design_failed', str(error))
        self.design = Design(self.k, K, F, placed, model, feedforward_step=self.k)
        self.counters.gain_updates += 1
        return self.design

    def _refresh_feedforward(self, form: InnovationsForm) -> None:
        """Compute ``K_FF`` again for the kept ``K_FB`` on ``form``'s estimate (module notes).

        :attr:`design` is updated in place: its ``F`` and ``feedforward_step``.
        """
        K = self.design.K
        # eq. 48 gives unit gain to a steady state; an unstable loop has none
        if np.max(np.abs(np.linalg.eigvals(form.A_o - form.B_o @ K))) >= 1.0:
            return
        try:
            F = _feedforward_gain(form.A_o, form.B_o, form.C_o, K)  # eq. 48, the kept K_FB
        except DesignError:
            return  # a singular DC gain: the kept K_FF stays
        self.design.F = F
        self.design.feedforward_step = self.k
        self.counters.feedforward_updates += 1

    def _reject(self, reason: str, message: str) -> None:
        self.counters.rejected[reason] += 1
        self.counters.last_rejection = f'step {self.k}: {reason}: {message}'
        return None

    def _rechoice_due(self, model: ArmaxModel, status: EstimatorStatus) -> bool:
        """Whether the closed loop should choose its solvents again (module notes)."""
        record = self._record
        waited = record.waited(self.k, self.rechoose_interval)
        grown = self.design is not None and record.gain_grown(np.linalg.norm(self.design.K))
        # at once on an estimate certain enough to close the loop on
        if grown and (waited or (self._estimate_certain(status) and not record.failed)):
            return True  # the solvents in use no longer fit the model
        # the model moved far from the one they fit, or is now known far better
        return waited and (record.moved(model.theta, self.rechoose_change)
                           or record.research_due(status.xi_estimate, self.solvent_objective))

    def _estimate_ready(self, status: EstimatorStatus) -> bool:
        """The start-up rule's conditions on the data and the estimate (module notes)."""
        if self.k < self.min_open_loop_steps:
            return False
        if self._estimate_certain(status):
            return True
        return status.unstable  # an open loop that diverges cannot wait for xi_hat

    def _estimate_certain(self, status: EstimatorStatus) -> bool:
        """The start-up rule's second condition: ``xi_hat`` at most ``close_loop_xi``."""
        return status.ready and status.xi_estimate <= self.close_loop_xi

    def _close_if_designed(self, model: ArmaxModel, form: InnovationsForm,
                           xi_estimate: float) -> None:
        """Close the loop once the estimate is ready and a design on it passes.

        Solvents still to be chosen are chosen first, on this model (again at most
        every ``rechoose_interval`` steps while no design passes): the unit-vector
        solvents used before can need far more gain than the chosen ones.
        """
        if self._needs_choice and self._record.waited(self.k, self.rechoose_interval):
            self._choose_and_redesign(model, form, xi_estimate)
        if self._pending_choice is not None:
            return  # the choice runs on solvent_executor: close on its solvents once it is in
        # gains designed on a recent estimate only: the last good ones may date from a
        # model long since refuted
        if self.design is not None and self.k - self.design.step < self.design_interval:
            self.closed_loop = True
            self.closed_at = self.k

    # ---------------------------------------------------------------- control
    def adapt(self, model: ArmaxModel, status: EstimatorStatus,
              form: Optional[InnovationsForm] = None) -> None:
        """The model half of :meth:`control`: re-design and decide on closing the loop.

        It needs only the step's model, so a node can run it as soon as the
        parameters of step ``k`` arrive, while the observer is still computing
        ``x_bar(k)``; :meth:`output` then finishes the step. ``adapt`` followed by
        ``output`` is exactly :meth:`control`. With :attr:`adaptation` off it
        only takes the model's ``L_o`` for :meth:`output` (module notes).

        Parameters
        ----------
        model : ArmaxModel
            The estimate after ``y(k)``.
        status : EstimatorStatus
        form : InnovationsForm, optional
            ``model.innovations_form()`` if already computed.
        """
        if self.adapted:
            raise StepOrderError(f'adapt() was already called for step {self.k}; call '
                                 'output() to finish the step')
        form = model.innovations_form() if form is None else form
        self._step_form = form  # its L_o for the innovation term of output()
        if not self._adaptation:  # the gains in force stay, and an open loop stays open
            self._adapted_step = self.k
            return
        self._collect_choice(model, form)
        if self._redesign_now or self.k % self.design_interval == 0:
            if self.redesign(model, form) is not None:
                self._redesign_now = False
            elif self.closed_loop and self._estimate_certain(status):
                self._refresh_feedforward(form)  # the gains are kept: K_FF for this model
        if not self.closed_loop and self._estimate_ready(status):
            self._close_if_designed(model, form, status.xi_estimate)
        elif self.closed_loop and self._needs_choice and self._rechoice_due(model, status):
            self._choose_and_redesign(model, form, status.xi_estimate)
        self._adapted_step = self.k

    def output(self, x: ArrayLike, r: ArrayLike, innovation: Optional[ArrayLike] = None
               ) -> NDArray[np.float64]:
        """The state half of :meth:`control`: ``u(k)`` after :meth:`adapt` (eq. 43).

        Parameters
        ----------
        x : (n,) array_like
            ``x_bar(k)`` from the observer.
        r : (p,) array_like
        innovation : (p,) array_like, optional
            The observer's ``e_bar(k) = y(k) - C_o x_bar(k)`` (eq. 40). Only
            ``saturation='protect_unstable'`` uses it, to predict ``x_bar(k+1)``
            with ``L_o e_bar(k)`` (see :func:`~blockroots_ros.core.saturation.
            protect_unstable_modes`); without it that term is taken as zero.

        Returns
        -------
        u : (m,) ndarray
            Within the input limits, by the ``saturation`` rule.
        """
        signals = self._checked_signals(x, r, innovation)
        if not self.adapted:
            raise StepOrderError(f'call adapt() with the model of step {self.k} before '
                                 'output()')
        return self._finish(*signals)

    def _checked_signals(self, x: ArrayLike, r: ArrayLike, innovation: Optional[ArrayLike]
                         ) -> Tuple[NDArray, NDArray, Optional[NDArray]]:
        """``x``, ``r`` and ``innovation`` (if given) as float arrays of their shapes."""
        state = as_real_array('x', x, (self.n,))
        reference = as_real_array('r', r, (self.p,))
        error = None if innovation is None else as_real_array('innovation', innovation,
                                                               (self.p,))
        return state, reference, error

    @property
    def adapted(self) -> bool:
        """Whether :meth:`adapt` has run for the current step (``output`` is due)."""
        return self._adapted_step == self.k

    def _finish(self, state: NDArray, reference: NDArray, innovation: Optional[NDArray]
                ) -> NDArray[np.float64]:
        samples = self._prbs.shape[0]
        if self.closed_loop:
            probe = self._prbs[self.k % samples]
            u = -self.design.K @ state + self.design.F @ reference + self._dither * probe  # eq. 43
        else:
            u = self._excitation * self._prbs[(self.k // self._excitation_hold) % samples]
        limited = np.clip(u, self.u_min, self.u_max)
        if np.any(limited != u):
            self.counters.saturated_steps += 1
            modes = None
            if self.closed_loop and self._saturation == 'protect_unstable':
                modes = self.design.unstable_modes  # of the model the gains were designed on
            if modes is not None:
                term = None if innovation is None else self._step_form.L_o @ innovation
                limited, protected = protect_unstable_modes(state, u, modes, self.u_min,
                                                            self.u_max, term)
                self.counters.protected_steps += int(protected)
            elif self.closed_loop and self._saturation != 'clip':
                limited = scale_into_limits(u, self.u_min, self.u_max)
        self.k += 1
        return limited

    def control(self, x: ArrayLike, model: ArmaxModel, r: ArrayLike,
                status: EstimatorStatus, form: Optional[InnovationsForm] = None,
                innovation: Optional[ArrayLike] = None) -> NDArray[np.float64]:
        """``u(k)`` from ``x_bar(k)``, the model and reference of step ``k`` (eq. 43).

        The same as :meth:`adapt` then :meth:`output`.

        Parameters
        ----------
        x : (n,) array_like
            ``x_bar(k)`` from the observer.
        model : ArmaxModel
            The estimate after ``y(k)``.
        r : (p,) array_like
        status : EstimatorStatus
        form : InnovationsForm, optional
            ``model.innovations_form()`` if already computed.
        innovation : (p,) array_like, optional
            ``e_bar(k)``, as for :meth:`output`.
        """
        signals = self._checked_signals(x, r, innovation)  # before adapt() changes anything
        self.adapt(model, status, form)
        return self._finish(*signals)


def check_max_gain_norm(value: float) -> float:
    """``value`` as a float if it is a valid ``max_gain_norm``: positive, ``inf`` for no limit.

    Parameters
    ----------
    value : float
        The largest ``|K_FB|_F`` a design may have to be taken.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        For zero, a negative number, NaN or a value that is not a number.
    """
    return check_number('max_gain_norm', value, 'a positive number (inf for no limit)',
                        lambda number: number > 0)

