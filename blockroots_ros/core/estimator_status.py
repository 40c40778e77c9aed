"""What the block-root controller's start-up rule needs to know of the identifier."""

from dataclasses import dataclass

import numpy as np

from .identifiability import instability_evidence
from .polynomial_filter import spectral_radius
from .recursive_armax import RecursiveArmax
from .validation import check_number, is_positive_finite

__all__ = ['EstimatorStatus', 'UNSTABLE_EVIDENCE', 'check_unstable_evidence']


#: The start-up rule closes the loop on a fitted estimate whose outermost root of ``A``
#: lies this many standard deviations outside the unit circle (robot seed 31 at 20 dB,
#: whose plant is stable, had an early estimate at 2.4).
UNSTABLE_EVIDENCE = 4.0


def check_unstable_evidence(value: float) -> float:
    """``value`` as a float if it is a valid ``unstable_evidence`` (positive, finite).

    Parameters
    ----------
    value : float
        Standard deviations of the estimated unstable root beyond the unit circle.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        For zero, a negative or non-finite number, or a value that is not a number.
    """
    return check_number('unstable_evidence', value, 'a positive number of standard deviations',
                        is_positive_finite)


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
