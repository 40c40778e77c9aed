"""The batch fits that start and check a recursive ARMAX estimator.

:class:`~blockroots_ros.core.recursive_armax.RecursiveArmax` replaces its state
once by the batch ML fit (Algorithm 2, :func:`fit_armax`) of its first samples,
the off-line start that Ljung and Soderstrom recommend (the *warm start*), and
later checks its estimate against the batch fit of all its samples so far (the
*batch checks*). This module holds those fits and the rules for taking them;
the estimator holds the state. The README's *Warm start* and *Batch checks*
give the reasons and the figures behind each rule.
"""

from typing import Literal, Optional

import numpy as np
from numpy.typing import NDArray

from .armax import ArmaxModel
from .armax_fit import ArmaxFitResult, _stabilise, armax_loss, fit_armax
from .exceptions import InsufficientDataError
from .polynomial_filter import spectral_radius

__all__ = ['BATCH_CHECK_LEVEL', 'default_warmup', 'warm_start_fit',
           'judge_warm_start', 'with_d_inside', 'check_fit', 'check_statistic',
           'check_rejects']

#: A warm-start fit is retried with more data while its D has a root beyond this radius
#: (the optimum on the stability boundary means the data do not determine the model yet),
#: and a batch check's fit with such a root is not taken.
MAX_D_RADIUS = 0.98
#: ... and meanwhile the recursion goes on from it with the roots of D scaled into this.
PROVISIONAL_D_RADIUS = 0.97
#: A warm-start fit that ran out of iterations is taken only if its own error bars are
#: this tight, trace(covariance) / |theta|^2; otherwise it is retried with more data.
CREEP_XI = 0.01
#: Random restarts of the warm-start fit (see fit_armax), against local minima.
WARM_START_RESTARTS = 8
#: A batch check replaces the estimate when the likelihood-ratio statistic is beyond this
#: quantile of chi^2 with d degrees of freedom (the default of batch_check_level).
BATCH_CHECK_LEVEL = 0.999


def default_warmup(p: int, m: int, order: int) -> int:
    """Samples before the warm start: ``20 d / p = 20 l (2 p + m)``.

    Twice the ``10 l (2 p + m) + l`` samples :func:`fit_armax` needs, less ``2 l``,
    so the first fit can always be made.

    Parameters
    ----------
    p, m, order : int
        Outputs, inputs and ``l``.

    Returns
    -------
    int
        240 for Example 2 and the two-link robot (``p = m = l = 2``, ``d = 24``).
    """
    return 20 * order * (2 * p + m)


def warm_start_fit(y: NDArray, u: NDArray, order: int, dt: float
                   ) -> Optional[ArmaxFitResult]:
    """The batch ML fit of a warm start, with random restarts.

    Parameters
    ----------
    y : (N, p) ndarray
    u : (N, m) ndarray
        ``u(k)`` beside ``y(k)``, the batch convention.
    order : int
    dt : float

    Returns
    -------
    ArmaxFitResult or None
        ``None`` if the samples are too few for :func:`fit_armax`.
    """
    try:
        with np.errstate(all='ignore'):  # per thread, unlike a warnings filter
            return fit_armax(y, u, order, dt=dt, restarts=WARM_START_RESTARTS, warn=False)
    except InsufficientDataError:
        return None


def judge_warm_start(result: ArmaxFitResult, last_try: bool
                     ) -> Literal['take', 'retry', 'provisional']:
    """Whether to take a warm-start fit or try again with more samples.

    A fit is put off if its ``D`` has a root of modulus ``MAX_D_RADIUS`` or
    more (``'provisional'``: the recursion may go on from its ``A, B`` in the
    meantime), or if it has not converged and its error bars
    ``trace(covariance) / |theta|^2`` exceed ``CREEP_XI`` (``'retry'``). The
    last try is taken whatever it is.

    Parameters
    ----------
    result : ArmaxFitResult
    last_try : bool

    Returns
    -------
    {'take', 'retry', 'provisional'}
    """
    boundary = spectral_radius(result.model.D) >= MAX_D_RADIUS
    theta = result.model.theta
    loose = not result.converged and np.trace(result.covariance) > CREEP_XI * (theta @ theta)
    if last_try or not (boundary or loose):
        return 'take'
    return 'provisional' if boundary and not loose else 'retry'


def with_d_inside(result: ArmaxFitResult, y: NDArray, u: NDArray) -> ArmaxFitResult:
    """``result`` with the roots of its ``D`` scaled into ``PROVISIONAL_D_RADIUS``.

    Parameters
    ----------
    result : ArmaxFitResult
        A warm-start fit of ``y, u``.
    y : (N, p) ndarray
    u : (N, m) ndarray

    Returns
    -------
    ArmaxFitResult
        With the scaled model and its residuals on ``y, u``.
    """
    fit = result.model
    model = ArmaxModel(fit.A, fit.B, _stabilise(fit.D, PROVISIONAL_D_RADIUS),
                       noise_cov=fit.noise_cov, dt=fit.dt)
    return result._replace(model=model, residuals=model.residuals(y, u))


def check_fit(y: NDArray, u: NDArray, order: int, dt: float, initial: ArmaxModel
              ) -> Optional[ArmaxFitResult]:
    """The batch ML fit of a check, started from the estimate ``initial``.

    Parameters
    ----------
    y : (N, p) ndarray
    u : (N, m) ndarray
        ``u(k)`` beside ``y(k)``, the batch convention.
    order : int
    dt : float
    initial : ArmaxModel
        The recursive estimate.

    Returns
    -------
    ArmaxFitResult or None
        ``None`` if the fit fails (too few samples, a singular solve).
    """
    try:
        with np.errstate(all='ignore'):
            return fit_armax(y, u, order, dt=dt, initial=initial, warn=False)
    except (InsufficientDataError, np.linalg.LinAlgError, ValueError):
        return None


def check_statistic(estimate: ArmaxModel, result: ArmaxFitResult, y: NDArray, u: NDArray
                    ) -> float:
    """The likelihood-ratio statistic of the estimate against a check's fit.

    Parameters
    ----------
    estimate : ArmaxModel
        The recursive estimate.
    result : ArmaxFitResult
        The check's fit of ``y, u``.
    y : (N, p) ndarray
    u : (N, m) ndarray

    Returns
    -------
    float
        ``(N - l) log(det Lambda_estimate / det Lambda_fit)``, with ``Lambda`` the
        residual covariance of each model on the ``N`` samples; ``inf`` if the
        estimate's residuals are not finite.
    """
    with np.errstate(all='ignore'):
        current = armax_loss(estimate, y, u)
        statistic = (y.shape[0] - estimate.order) * np.log(current / result.loss)
    return float(statistic) if np.isfinite(current) else float('inf')


def check_rejects(statistic: float, threshold: float, result: ArmaxFitResult) -> bool:
    """Whether the data reject the estimate for the check's fit ``result``.

    Parameters
    ----------
    statistic : float
        :func:`check_statistic` of the estimate.
    threshold : float
        The chi-square point it must exceed (NaN never does).
    result : ArmaxFitResult
        The check's fit, which must have the roots of its ``D`` inside
        ``MAX_D_RADIUS`` to be taken.

    Returns
    -------
    bool
    """
    return bool(statistic > threshold) and spectral_radius(result.model.D) < MAX_D_RADIUS
