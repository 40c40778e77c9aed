"""The block-root controller's solvent choices over a run: when, and how off the control path.

Given only eigenvalues, :class:`~blockroots_ros.core.block_root_controller.
BlockRootController` chooses the latent vectors on the model it has, and again as
the model moves (its module notes give the rules). This module holds what those
rules need:

* :class:`ChoiceRecord`, what is remembered of the last choice and the last full
  search (the gain they found, the step, the model, whether the last try failed);
* :class:`ChoiceRequest` and :func:`propose_solvents`, a choice made from a request
  alone, so that it can run on a worker thread while the control thread goes on;
  its :class:`SolventProposal` is put in force by the controller.
"""

from dataclasses import dataclass, field
from typing import NamedTuple, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from .armax import ArmaxModel
from .exceptions import DesignError, NotBlockControllableError
from .solvent_design import SolventChoice, choose_solvents, minimum_gain_solvents

__all__ = ['RESEARCH_CERTAINTY', 'GAIN_GROWTH', 'ChoiceRecord', 'ChoiceRequest',
           'SolventProposal', 'propose_solvents']

#: A smallest-gain choice searches afresh, instead of refining the solvents in use,
#: once the estimator's ``xi_hat`` is this many times smaller than at the last search.
RESEARCH_CERTAINTY = 2.0
#: The solvents are chosen again once ``|K_FB|`` on the current estimate is over this
#: many times that of the last choice; a refinement that needs over this many times
#: the gain of the last full search gives way to a new search.
GAIN_GROWTH = 3.0


class ChoiceRequest(NamedTuple):
    """What a solvent choice needs, taken on the control thread when it is asked for.

    A choice on a worker then reads nothing of the controller, which the control
    thread goes on changing meanwhile.
    """

    generation: int  # the desired roots' generation (a change of them drops the choice)
    objective: str
    eigenvalues: NDArray
    in_use: NDArray  # the solvents in use: a start of the search
    refine_within: Optional[float]  # refine only, if that needs at most this |K_FB|
    seed: int
    model: ArmaxModel
    xi_estimate: float  # the estimator's xi_hat for model


class SolventProposal(NamedTuple):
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
class ChoiceRecord:
    """The last solvent choice for the desired roots in force, and the last full search.

    A new record (the defaults) stands for no choice yet: the interval has passed,
    any model counts as moved, and no gain as grown (there is none to compare with).

    Attributes
    ----------
    gain_norm : float
        ``|K_FB|_F`` of the chosen solvents on the model they were chosen on.
    step : int
        The step of the last choice, or of the last failed try.
    theta : (N,) ndarray
        The model they were chosen on (empty before the first choice).
    failed : bool
        Whether the last try failed.
    searched : tuple of (str, float, float), optional
        ``(objective, |K_FB|, xi_hat)`` of the last full search.
    """

    gain_norm: float = np.inf
    step: int = -10 ** 9
    theta: NDArray = field(default_factory=lambda: np.zeros(0))
    failed: bool = False
    searched: Optional[Tuple[str, float, float]] = None

    def last_search(self, objective: str) -> Optional[Tuple[float, float]]:
        """``(|K_FB|, xi_hat)`` of the last full search if it was for ``objective``, or None.

        None too for the robust objective, which is never refined.

        Parameters
        ----------
        objective : str
            A ``solvent_objective``: ``'robust'``, ``'balanced'`` or ``'gain'``.

        Returns
        -------
        tuple of (float, float) or None
        """
        if objective == 'robust' or self.searched is None or self.searched[0] != objective:
            return None
        return self.searched[1], self.searched[2]

    def research_due(self, xi_estimate: float, objective: str) -> bool:
        """Whether the estimate has become so much more certain that a full search is due.

        Parameters
        ----------
        xi_estimate : float
            The estimator's ``xi_hat`` now; ``inf`` when unknown (never due).
        objective : str
            The objective of the coming choice.

        Returns
        -------
        bool
            ``xi_estimate`` is at most ``1 / RESEARCH_CERTAINTY`` of the last search's.
        """
        last = self.last_search(objective)
        return (last is not None and bool(np.isfinite(xi_estimate))
                and xi_estimate * RESEARCH_CERTAINTY <= last[1])

    def refine_within(self, xi_estimate: float, objective: str) -> Optional[float]:
        """The ``|K_FB|`` a refinement may need to be taken, or None for a full search.

        Parameters
        ----------
        xi_estimate : float
            The estimator's ``xi_hat`` now.
        objective : str
            The objective of the coming choice.

        Returns
        -------
        float or None
            ``GAIN_GROWTH`` times the last search's gain, if there was one for
            ``objective`` and no new search is due (:meth:`research_due`).
        """
        last = self.last_search(objective)
        if last is None or self.research_due(xi_estimate, objective):
            return None
        return GAIN_GROWTH * last[0]

    def waited(self, step: int, interval: int) -> bool:
        """Whether ``interval`` steps have passed at ``step`` since the last choice or try.

        Parameters
        ----------
        step : int
            The controller's step now.
        interval : int
            ``rechoose_interval``.

        Returns
        -------
        bool
        """
        return step - self.step >= interval

    def gain_grown(self, gain_norm: float) -> bool:
        """Whether ``gain_norm`` is over :data:`GAIN_GROWTH` times that of the last choice.

        Parameters
        ----------
        gain_norm : float
            ``|K_FB|_F`` in force now.

        Returns
        -------
        bool
            Never before the first choice.
        """
        return gain_norm > GAIN_GROWTH * self.gain_norm

    def moved(self, theta: NDArray, fraction: float) -> bool:
        """Whether ``theta`` is over ``fraction |theta|`` from the model of the last choice.

        Parameters
        ----------
        theta : (N,) ndarray
            The current estimate.
        fraction : float
            ``rechoose_change``; ``inf`` never counts a move.

        Returns
        -------
        bool
            Always before the first choice (a finite ``fraction``).
        """
        change = np.linalg.norm(theta - self.theta) if self.theta.size else np.inf
        return bool(change > fraction * np.linalg.norm(theta))

    def taken(self, proposal: SolventProposal, step: int) -> None:
        """Record a proposal whose choice was put in force at ``step``.

        Parameters
        ----------
        proposal : SolventProposal
            One that holds a choice.
        step : int
        """
        if proposal.searched:
            self.searched = (proposal.objective, proposal.choice.gain_norm,
                             proposal.xi_estimate)
        self.gain_norm = proposal.choice.gain_norm
        self.step = step
        self.theta = proposal.theta
        self.failed = False

    def failed_at(self, step: int) -> None:
        """Record a failed try at ``step``: the next one waits for the interval.

        Parameters
        ----------
        step : int
        """
        self.step = step
        self.failed = True


def propose_solvents(request: ChoiceRequest) -> SolventProposal:
    """A solvent choice from ``request`` alone, so that it may run on a worker.

    A refinement of the solvents in use (one local search) if the request allows one
    and it needs at most ``refine_within``; a full search otherwise.

    Parameters
    ----------
    request : ChoiceRequest

    Returns
    -------
    SolventProposal
        With ``choice`` ``None`` and the reason in ``error`` if the search failed.
    """
    form = request.model.innovations_form()
    facts = (request.generation, request.objective, request.model.theta, request.xi_estimate)
    if request.refine_within is not None:
        try:
            choice = minimum_gain_solvents(form.A_o, form.B_o, request.eigenvalues,
                                           objective=request.objective, initial=request.in_use,
                                           refine_only=True)
        except (NotBlockControllableError, DesignError, ValueError):
            choice = None
        if choice is not None and choice.gain_norm <= request.refine_within:
            return SolventProposal(choice, False, None, *facts)
        # else the minimum the search found has moved away: search again
    try:
        choice = choose_solvents(form.A_o, form.B_o, request.eigenvalues,
                                 objective=request.objective, seed=request.seed,
                                 initial=request.in_use)
    except (NotBlockControllableError, DesignError, ValueError) as error:
        return SolventProposal(None, True, str(error), *facts)
    return SolventProposal(choice, True, None, *facts)
