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
again when the model has moved by more than ``rechoose_change`` (10 %) of
``|theta|`` or ``|K_FB|`` has tripled, at most every ``rechoose_interval``
steps; a smallest-gain choice then also starts from the solvents in use, so it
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
from typing import Dict, Literal, NamedTuple, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, InnovationsForm, check_model_dimensions
from .canonical_forms import _controllability_transforms
from .exceptions import (
    ConjugatePairError,
    DesignError,
    NotBlockControllableError,
    ShapeError,
    SingularVandermondeError,
    StepOrderError,
)
from .identifiability import instability_evidence
from .matrix_polynomial import monic_coefficients
from .placement import _controllable_gain, _feedforward_gain, feedback_gain
from .polynomial_filter import spectral_radius
from .anfis_identifier import AnfisArmax
from .recursive_armax import BATCH_CHECK_LEVEL, RecursiveArmax
from .saturation import (SATURATION_MODES, UnstableModes, protect_unstable_modes,
                         scale_into_limits)
from .signals import prbs
from .solvent_design import SolventChoice, choose_solvents, minimum_gain_solvents
from .solvents import check_conjugate_closed, check_stable, group_eigenvalues
from .solvents import solvent_eigenvalues, solvents_from_eigenvalues
from .validation import as_real_array, check_choice

__all__ = ['DesiredRoots', 'Design', 'EstimatorStatus', 'AdaptiveBlockObserver',
           'BlockRootController', 'SelfTuningController', 'REJECTION_REASONS',
           'DESIGN_METHODS', 'SATURATION_MODES', 'SOLVENT_OBJECTIVES', 'RESEARCH_CERTAINTY',
           'UNSTABLE_EVIDENCE']

#: The reasons a design is rejected, as counted in ``rejected_designs``.
REJECTION_REASONS = ('not_block_controllable', 'ill_conditioned', 'design_failed')
#: ``design_method`` values: eq. 45 on the controllable form, or literally.
DESIGN_METHODS = ('controllable', 'paper')
#: ``solvent_objective`` values (see :func:`choose_solvents`).
SOLVENT_OBJECTIVES = ('robust', 'balanced', 'gain')
#: A smallest-gain choice searches afresh, instead of refining the solvents in use,
#: once the estimator's ``xi_hat`` is this many times smaller than at the last search.
RESEARCH_CERTAINTY = 2.0
#: The start-up rule closes the loop on a fitted estimate whose outermost root of ``A``
#: lies this many standard deviations outside the unit circle (robot seed 31 at 20 dB,
#: whose plant is stable, had an early estimate at 2.4).
UNSTABLE_EVIDENCE = 4.0


@dataclass(frozen=True)
class DesiredRoots:
    """Desired closed-loop block roots.

    Attributes
    ----------
    eigenvalues : (m l,) complex ndarray
        The poles to place: the union of the solvents' eigenvalues.
    solvents : (l, m, m) ndarray or None
        The solvents; ``None`` means the controller chooses them, with
        :func:`minimum_gain_solvents`, on the model it has when it closes the
        loop (and again if the model changes a lot).
    order : int
        ``m``, the size of a solvent.
    """

    eigenvalues: NDArray
    solvents: Optional[NDArray]
    order: int

    @classmethod
    def from_eigenvalues(cls, eigenvalues: ArrayLike, order: int,
                         vectors: Optional[Sequence[ArrayLike]] = None,
                         groups: Optional[Sequence[Sequence[int]]] = None,
                         latent: Literal['minimum_gain', 'unit'] = 'minimum_gain'
                         ) -> 'DesiredRoots':
        """From ``m l`` roots.

        With ``vectors`` (and optionally ``groups``) the solvents follow eq. 5.
        Without them, ``latent='minimum_gain'`` (default) leaves the latent
        vectors to the controller, which picks those of smallest ``|K_FB|``;
        ``latent='unit'`` uses the default grouping of :func:`group_eigenvalues`
        with unit latent vectors (block-diagonal solvents).
        """
        values = check_conjugate_closed('desired poles', eigenvalues)
        check_stable('desired poles', values)
        if values.size % order:
            raise ShapeError(f'{values.size} desired poles cannot form solvents of size {order}')
        if vectors is None and groups is None and latent == 'minimum_gain':
            if order > 1:
                group_eigenvalues(values, order)  # fails early if no real grouping exists
            return cls(values, None, order)
        check_choice('latent', latent, ('minimum_gain', 'unit'))
        return cls.from_solvents(solvents_from_eigenvalues(values, order, vectors, groups))

    @classmethod
    def from_solvents(cls, solvents: ArrayLike) -> 'DesiredRoots':
        """From the solvents themselves."""
        stack = np.asarray(solvents)
        if stack.ndim != 3 or stack.shape[1] != stack.shape[2]:
            raise ShapeError(f'desired solvents must have shape (l, m, m), got {stack.shape}')
        if not np.all(np.isfinite(stack)):
            raise ValueError('desired solvents hold NaN or Inf')
        values = solvent_eigenvalues(stack)
        check_stable('desired poles (eigenvalues of the solvents)', values)
        monic_coefficients(stack)  # raises on a singular Vandermonde or unpaired conjugates
        return cls(values, stack, stack.shape[1])

    def unit_solvents(self) -> NDArray:
        """The default-grouping solvents with unit latent vectors."""
        return solvents_from_eigenvalues(self.eigenvalues, self.order)


@dataclass
class Design:
    """One set of gains and the model they were designed on.

    Attributes
    ----------
    step : int
    K : (m, n) ndarray
        ``K_FB``.
    F : (m, m) ndarray
        ``K_FF``.
    placed : (n,) complex ndarray
        ``eig(A_o - B_o K)`` on the estimated model.
    model : ArmaxModel
    """

    step: int
    K: NDArray
    F: NDArray
    placed: NDArray
    model: ArmaxModel

    @functools.cached_property
    def unstable_modes(self) -> Optional[UnstableModes]:
        """The unstable modes of :attr:`model` (``None`` if none), computed when first asked."""
        form = self.model.innovations_form()
        return UnstableModes.of(form.A_o, form.B_o)


class _SolventProposal(NamedTuple):
    """A solvent choice, as made on a worker or in line.

    Made on ``theta`` for ``objective`` and the desired roots of ``generation``;
    ``choice`` is ``None`` when it failed (``error`` says why).
    """

    choice: Optional[SolventChoice]
    searched: bool  # a full search, not a refinement
    error: Optional[str]
    generation: int
    objective: str
    theta: NDArray
    xi_estimate: float  # the estimator's xi_hat when it was made


@dataclass
class _Counters:
    gain_updates: int = 0
    rejected: Dict[str, int] = field(default_factory=lambda: dict.fromkeys(REJECTION_REASONS, 0))
    last_rejection: str = ''
    saturated_steps: int = 0
    protected_steps: int = 0  # saturated steps that took the input protecting unstable modes
    solvent_choices: int = 0
    solvent_searches: int = 0  # the full searches among them (the others refine)


def check_unstable_evidence(value: float) -> float:
    """``value`` as a float if it is a valid ``unstable_evidence`` (positive, finite)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (np.isfinite(value) and value > 0):
        raise ValueError(f'unstable_evidence must be a positive number of standard deviations, '
                         f'got {value!r}')
    return float(value)


@dataclass(frozen=True)
class EstimatorStatus:
    """What the controller needs to know of the identifier for the start-up rule.

    Attributes
    ----------
    ready : bool
        The estimator has made its warm start (or needs none).
    xi_estimate : float
        ``trace(P) / |theta|^2``, its own estimate of its relative error.
    unstable : bool
        The estimate comes from a batch fit of the samples since the last
        (re)start (:attr:`RecursiveArmax.fitted`) and its ``A`` has a root more
        than ``unstable_evidence`` standard deviations outside the unit circle
        (:func:`instability_evidence` with ``P``). The start-up rule then closes
        the loop without waiting for ``xi_estimate``.
    """

    ready: bool
    xi_estimate: float
    unstable: bool = False

    @classmethod
    def of(cls, estimator: RecursiveArmax,
           unstable_evidence: float = UNSTABLE_EVIDENCE) -> 'EstimatorStatus':
        """The status of a :class:`RecursiveArmax`.

        Parameters
        ----------
        estimator : RecursiveArmax
        unstable_evidence : float
            Standard deviations outside the unit circle from which a fitted
            estimate counts as ``unstable`` (``UNSTABLE_EVIDENCE``, 4, by default).
        """
        unstable_evidence = check_unstable_evidence(unstable_evidence)
        theta = estimator.theta
        norm = float(theta @ theta)
        xi = float(np.trace(estimator.P) / norm) if norm > 0 else float('inf')
        model = estimator.model
        unstable = (estimator.fitted and spectral_radius(model.A) > 1.0
                    and instability_evidence(model, estimator.P) > unstable_evidence)
        return cls(bool(estimator.warm_started or estimator.warmup == 0), xi, bool(unstable))


class AdaptiveBlockObserver:
    """Adaptive block observer (eq. 39-40) in block observable coordinates.

    ``e_bar(k) = y(k) - C_o x_bar(k)`` and
    ``x_bar(k+1) = A_o x_bar(k) + B_o u(k) + L_o e_bar(k)`` with the current
    estimates and ``L_o = D_hat - A_hat``, so no Riccati equation is solved.

    Parameters
    ----------
    outputs : int
        ``p``.
    order : int
        ``l``; the state has ``n = l p`` entries.
    """

    def __init__(self, outputs: int, order: int):
        self.p, self.order = int(outputs), int(order)
        self.n = self.p * self.order
        self.reset()

    def reset(self) -> None:
        """Zero state, no pending correction."""
        self.x = np.zeros(self.n)
        self.innovation = np.zeros(self.p)
        self.missing_samples = 0
        self._form: Optional[InnovationsForm] = None

    def correct(self, y: ArrayLike, model: ArmaxModel) -> NDArray[np.float64]:
        """Take ``y(k)`` and the model for step ``k``; return ``x_bar(k)``.

        A ``y`` holding NaN counts as a lost sample: the innovation is set to zero.
        """
        output = np.asarray(y, dtype=np.float64).reshape(-1)
        if output.shape != (self.p,):
            raise ShapeError(f'y must have shape ({self.p},), got {output.shape}')
        if (model.outputs, model.order) != (self.p, self.order):
            raise ShapeError(f'the model must have p = {self.p}, l = {self.order}')
        self._form = model.innovations_form()  # L_o = D - A (eq. 39)
        if np.all(np.isfinite(output)):
            self.innovation = output - self.x[-self.p:]  # eq. 40: e_bar = y - C_o x_bar
        else:
            self.missing_samples += 1
            self.innovation = np.zeros(self.p)
        return self.x.copy()

    @property
    def form(self) -> Optional[InnovationsForm]:
        """The innovations form used by the last :meth:`correct`."""
        return self._form

    def predict(self, u: ArrayLike) -> NDArray[np.float64]:
        """Take the applied ``u(k)``; return ``x_bar(k+1)`` (eq. 40)."""
        if self._form is None:
            raise RuntimeError('predict() needs a correct() first')
        form = self._form
        self.x = form.A_o @ self.x + form.B_o @ np.asarray(u, dtype=np.float64) + \
            form.L_o @ self.innovation
        return self.x.copy()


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
                 saturation: Literal['clip', 'scale'] = 'clip'):
        if outputs != inputs:
            raise ShapeError(f'the feedforward gain (eq. 48) needs as many outputs as inputs; '
                             f'got p = {outputs}, m = {inputs}')
        self.p, self.m, self.order = int(outputs), int(inputs), int(order)
        self.n = self.order * self.p
        self.solvent_executor = solvent_executor
        self._pending_choice: Optional[concurrent.futures.Future] = None
        self._generation = 0  # counts changes of the desired roots
        self.desired = desired
        self.u_min = self._limits('u_min', u_min, -np.inf)
        self.u_max = self._limits('u_max', u_max, np.inf)
        if np.any(self.u_min >= self.u_max):
            raise ValueError('every u_min must be below its u_max')
        self.dither = dither
        self.excitation = excitation
        self.excitation_hold = excitation_hold
        self.design_method = design_method
        if design_interval < 1:
            raise ValueError(f'design_interval must be at least 1, got {design_interval}')
        self.design_interval = int(design_interval)
        self.close_loop_xi = float(close_loop_xi)
        self.min_open_loop_steps = int(min_open_loop_steps)
        self.max_gain_norm = float(max_gain_norm)
        self.seed = int(seed)
        self.solvent_objective = check_choice('solvent_objective', solvent_objective,
                                              SOLVENT_OBJECTIVES)
        self.rechoose_change = float(rechoose_change)
        self.rechoose_interval = int(rechoose_interval)
        self.saturation = saturation
        self.reset()

    # ---------------------------------------------------------------- settings
    def _limits(self, name, value, default) -> NDArray:
        if value is None:
            return np.full(self.m, default)
        limits = np.asarray(value, dtype=float).reshape(-1)
        if limits.size == 1:
            limits = np.full(self.m, limits[0])
        if limits.shape != (self.m,) or np.any(np.isnan(limits)):
            raise ShapeError(f'{name} must hold {self.m} numbers, got {value!r}')
        return limits

    def _amplitude(self, name, value) -> NDArray:
        amplitude = np.asarray(value, dtype=float).reshape(-1)
        if amplitude.size == 1:
            amplitude = np.full(self.m, amplitude[0])
        if amplitude.shape != (self.m,) or np.any(~np.isfinite(amplitude)) or np.any(
                amplitude < 0):
            raise ValueError(f'{name} must be {self.m} non-negative numbers, got {value!r}')
        return amplitude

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
        """The desired block roots; setting them re-designs at the next step."""
        return self._desired

    @desired.setter
    def desired(self, value: DesiredRoots) -> None:
        if value.order != self.m or value.eigenvalues.size != self.n:
            raise ShapeError(f'desired roots must be {self.n} poles in solvents of size {self.m}'
                             f', got {value.eigenvalues.size} in size {value.order}')
        self._desired = value
        self._set_solvents(value.solvents if value.solvents is not None
                           else value.unit_solvents())
        self._chosen_norm = np.inf
        self._chosen_at = -10 ** 9
        self._chosen_theta = np.zeros(0)
        self._needs_choice = value.solvents is None
        self._searched = None  # (objective, |K_FB|, xi_hat) of the last full search
        self._generation += 1  # a choice still running for the old roots is dropped
        self._pending_choice = None
        self._redesign_now = True

    def _set_solvents(self, solvents: NDArray) -> None:
        self._solvents = solvents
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
        self._dither = self._amplitude('dither', value)

    @property
    def excitation(self) -> NDArray:
        """Open-loop PRBS amplitude per input."""
        return self._excitation

    @excitation.setter
    def excitation(self, value: ArrayLike) -> None:
        self._excitation = self._amplitude('excitation', value)

    @property
    def excitation_hold(self) -> int:
        """Samples each level of the open-loop PRBS is held for (its clock period)."""
        return self._excitation_hold

    @excitation_hold.setter
    def excitation_hold(self, value: int) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f'excitation_hold must be an integer of at least 1, got {value!r}')
        self._excitation_hold = int(value)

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
        """
        return self._take_choice(self._propose_solvents(model, xi_estimate))

    def _last_search(self, objective: str) -> Optional[Tuple[float, float]]:
        """``(|K_FB|, xi_hat)`` of the last full search if it was for ``objective``, or None.

        None too for the robust objective, which is never refined.
        """
        searched = self._searched
        if objective == 'robust' or searched is None or searched[0] != objective:
            return None
        return searched[1], searched[2]

    def _research_due(self, xi_estimate: float, objective: str) -> bool:
        """Whether the estimate has become so much more certain that a full search is due."""
        last = self._last_search(objective)
        return (last is not None and bool(np.isfinite(xi_estimate))
                and xi_estimate * RESEARCH_CERTAINTY <= last[1])

    def _propose_solvents(self, model: ArmaxModel, xi_estimate: float = np.inf
                          ) -> _SolventProposal:
        """A choice on ``model`` that changes nothing here (so it may run on a worker)."""
        generation, objective = self._generation, self.solvent_objective
        form = model.innovations_form()
        eigenvalues = self._desired.eigenvalues
        in_use, last = self._solvents, self._last_search(objective)
        facts = (generation, objective, model.theta, float(xi_estimate))
        if last is not None and not self._research_due(xi_estimate, objective):
            try:
                choice = minimum_gain_solvents(form.A_o, form.B_o, eigenvalues,
                                               objective=objective, initial=in_use,
                                               refine_only=True)
            except (NotBlockControllableError, DesignError, ValueError):
                choice = None
            if choice is not None and choice.gain_norm <= 3 * last[0]:
                return _SolventProposal(choice, False, None, *facts)
            # else the minimum the search found has moved away: search again
        try:
            choice = choose_solvents(form.A_o, form.B_o, eigenvalues, objective=objective,
                                     seed=self.seed, initial=in_use)
        except (NotBlockControllableError, DesignError, ValueError) as error:
            return _SolventProposal(None, True, str(error), *facts)
        return _SolventProposal(choice, True, None, *facts)

    def _take_choice(self, proposal: _SolventProposal) -> bool:
        """Put a proposal of :meth:`_propose_solvents` in force; ``False`` if it failed."""
        if proposal.generation != self._generation:
            return False  # made for desired roots since replaced
        choice = proposal.choice
        if choice is None:
            self._reject('design_failed', f'choosing solvents: {proposal.error}')
            return False
        if proposal.searched:
            self._searched = (proposal.objective, choice.gain_norm, proposal.xi_estimate)
            self.counters.solvent_searches += 1
        self._set_solvents(choice.solvents)
        self._chosen_norm = choice.gain_norm
        self._chosen_at = self.k
        self._chosen_theta = proposal.theta
        self.counters.solvent_choices += 1
        return True

    def _choose(self, model: ArmaxModel, xi_estimate: float) -> Optional[bool]:
        """Choose in line, or start a choice on ``solvent_executor``: ``None`` while one runs."""
        if self.solvent_executor is None:
            return self.choose_solvents(model, xi_estimate)
        if self._pending_choice is None:
            self._pending_choice = self.solvent_executor.submit(self._propose_solvents, model,
                                                                xi_estimate)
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
            self._chosen_at = self.k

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
            self._chosen_at = self.k  # a failed choice is retried later

    def redesign(self, model: ArmaxModel, form: Optional[InnovationsForm] = None
                 ) -> Optional[Design]:
        """Design ``K_FB, K_FF`` on ``model``; keep the last good ones on failure.

        Returns the new design, or ``None`` if it was rejected (the reason is in
        :attr:`counters`).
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
            error = _spectrum_distance(placed, self._desired.eigenvalues)
            if error > 1e-6:
                return self._reject('design_failed', f'placed poles miss the desired ones by '
                                    f'{error:.3g}')
        try:
            F = _feedforward_gain(form.A_o, form.B_o, form.C_o, K)  # eq. 48
        except DesignError as error:
            return self._reject('design_failed', str(error))
        self.design = Design(self.k, K, F, placed, model)
        self.counters.gain_updates += 1
        return self.design

    def _reject(self, reason: str, message: str) -> None:
        self.counters.rejected[reason] += 1
        self.counters.last_rejection = f'step {self.k}: {reason}: {message}'
        return None

    def _model_moved(self, model: ArmaxModel) -> bool:
        theta = model.theta
        change = np.linalg.norm(theta - self._chosen_theta) if self._chosen_theta.size else np.inf
        grown = self.design is not None and np.linalg.norm(self.design.K) > 3 * self._chosen_norm
        return bool(grown or change > self.rechoose_change * np.linalg.norm(theta))

    def _estimate_ready(self, status: EstimatorStatus) -> bool:
        """The start-up rule's conditions on the data and the estimate (module notes)."""
        if self.k < self.min_open_loop_steps:
            return False
        if status.ready and status.xi_estimate <= self.close_loop_xi:
            return True
        return status.unstable  # an open loop that diverges cannot wait for xi_hat

    def _close_if_designed(self, model: ArmaxModel, form: InnovationsForm,
                           xi_estimate: float) -> None:
        """Close the loop once the estimate is ready and a design on it passes.

        Solvents still to be chosen are chosen first, on this model (again at most
        every ``rechoose_interval`` steps while no design passes): the unit-vector
        solvents used before can need far more gain than the chosen ones.
        """
        if self._needs_choice and self.k - self._chosen_at >= self.rechoose_interval:
            self._choose_and_redesign(model, form, xi_estimate)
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
        ``output`` is exactly :meth:`control`.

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
        self._collect_choice(model, form)
        if self._redesign_now or self.k % self.design_interval == 0:
            if self.redesign(model, form) is not None:
                self._redesign_now = False
        if not self.closed_loop and self._estimate_ready(status):
            self._close_if_designed(model, form, status.xi_estimate)
        elif (self.closed_loop and self._needs_choice
              and self.k - self._chosen_at >= self.rechoose_interval
              and (self._model_moved(model)
                   or self._research_due(status.xi_estimate, self.solvent_objective))):
            # the model moved far from the one they fit, or is now known far better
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
        them (see the module doc).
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
        that is unstable beyond its error bars, see the module notes).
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
        when ``|K_FB|`` has grown past three times its value at the choice.
    rechoose_interval : int
        At most one such new choice every this many steps.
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
                 saturation: Literal['clip', 'scale'] = 'clip', excitation_hold: int = 1):
        if estimate_delay not in (0, 1):
            raise ValueError(f'estimate_delay must be 0 or 1, got {estimate_delay!r}')
        if estimate_delay and anfis:
            raise ValueError('estimate_delay 1 needs anfis off: the ANFIS correction of '
                             'y(k) comes with the update on y(k)')
        self.estimate_delay = int(estimate_delay)
        if method == 'fixed' and model is None:
            raise ValueError("method 'fixed' needs a model")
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
            saturation=saturation, excitation_hold=excitation_hold)
        self.observer = AdaptiveBlockObserver(outputs, order)
        self.p, self.m, self.order = self.controller.p, self.controller.m, self.controller.order
        self.n = self.controller.n
        self.dt = float(dt)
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
            raise ValueError("method 'fixed' needs a model")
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
        """
        output = np.asarray(y, dtype=np.float64).reshape(-1)
        if output.shape != (self.p,):
            raise ShapeError(f'y must have shape ({self.p},), got {output.shape}')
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


def _spectrum_distance(got: NDArray, wanted: NDArray) -> float:
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(np.asarray(got)[:, None] - np.asarray(wanted)[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())
