"""Detecting that the plant has changed, and re-fitting ``A, B`` on the samples since.

:class:`RecursiveArmax` restarts when :class:`ChangeDetector` says the normalised
prediction errors have grown, and until its next warm start it re-fits ``A`` and
``B`` by least squares on the samples since the change
(:func:`refit_after_change`): the recursion alone is too slow to follow a jump to
an unstable plant.
"""

import collections
from typing import NamedTuple, Optional

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

from .armax_fit import _lags
from .exceptions import ParameterError
from .polynomial_filter import spectral_radius
from .validation import as_real_array, check_integer, check_number, is_positive_finite

__all__ = ['ChangeDetector', 'check_change_threshold', 'false_alarm_probability',
           'false_alarm_warning', 'FALSE_ALARM_LEVEL', 'ChangeRefit', 'refit_after_change']

#: A threshold that the window mean of a model which fits passes with more than this
#: probability (per window; :func:`false_alarm_probability`) draws a FalseAlarmWarning.
FALSE_ALARM_LEVEL = 1e-6


def check_change_threshold(value: Optional[float], outputs: int) -> Optional[float]:
    """A valid change-detector threshold for ``outputs`` outputs, as a float (or ``None``).

    While the model fits, the detector's statistic, the mean of ``e' Lambda^-1 e``
    over its window, is ``p`` on average, so a threshold at or below ``p`` would
    restart the estimator on almost every window.

    Parameters
    ----------
    value : float or None
        ``None`` turns the detector off (the parameter files write 0 for that).
    outputs : int
        ``p``.

    Returns
    -------
    float or None

    Raises
    ------
    ParameterError
        For a threshold that is not a finite number above ``p = outputs``.
    """
    if value is None:
        return None
    value = check_number('change_threshold', value, 'positive (or None)', is_positive_finite)
    if value <= outputs:
        raise ParameterError(f'change_threshold {value:g} must exceed the number of outputs '
                             f"p = {outputs}: the mean of e' Lambda^-1 e is p while the model "
                             'fits, so the detector would restart the estimator on almost every '
                             'window')
    return value


def false_alarm_probability(threshold: float, outputs: int, window: int) -> float:
    """How often a model that fits passes the change detector's threshold.

    For white Gaussian innovations with a known covariance the window's sum of
    ``e' Lambda^-1 e`` is chi-square with ``p * window`` degrees of freedom, so
    the window mean passes ``threshold`` with probability
    ``chi2.sf(threshold * window, p * window)``. Estimated models and
    covariances make the tail heavier, so this is a lower bound: the robot's
    window means reached 5.30 (``p = 2``; README, *Parameters*), which has a
    chi-square probability of 7e-8.

    Parameters
    ----------
    threshold : float
    outputs : int
        ``p``.
    window : int
        Samples in the mean.

    Returns
    -------
    float
        The probability per window: for the configs' 8 and 20 samples, 3e-16
        with ``p = 2``, 3e-7 with ``p = 4`` and 9e-3 with ``p = 6``.
    """
    return float(scipy.stats.chi2.sf(threshold * window, outputs * window))


def false_alarm_warning(threshold: float, outputs: int, window: int) -> str:
    """What to warn of a threshold a fitting model passes too often; ``''`` if none.

    A threshold whose :func:`false_alarm_probability` exceeds ``FALSE_ALARM_LEVEL``
    gets a message naming ``p + 13 sqrt(2 p / window)``: 13 standard deviations of
    the window mean above its mean, the configs' margin for ``p = 2``.

    Parameters
    ----------
    threshold : float
    outputs : int
        ``p``.
    window : int

    Returns
    -------
    str
    """
    probability = false_alarm_probability(threshold, outputs, window)
    if probability <= FALSE_ALARM_LEVEL:
        return ''
    suggested = outputs + 13 * np.sqrt(2 * outputs / window)
    return (f"change_threshold {threshold:g}: with p = {outputs} outputs and a {window}-sample "
            f"window, the mean of e' Lambda^-1 e of a model that fits passes it with "
            f"probability {probability:.1g} per window, so the estimator would now and then "
            f"restart with no change of the plant; take about {suggested:.3g} "
            f"(p + 13 sqrt(2 p / window))")


class ChangeDetector:
    """The mean of ``e' Lambda^-1 e`` over a sliding window, against a threshold.

    For white Gaussian innovations ``e`` with covariance ``Lambda`` each term is
    chi-square with ``p`` degrees of freedom, so the window mean has mean ``p``
    and standard deviation ``sqrt(2 p / window)`` while the model fits; a plant
    that has changed makes the prediction errors, and the mean, grow.

    Parameters
    ----------
    window : int
        Samples in the mean (at least 1).

    Attributes
    ----------
    window : int
    """

    def __init__(self, window: int):
        self.window = check_integer('change_window', window, 'a positive integer', 1)
        self.clear()

    def clear(self) -> None:
        """Forget the window (after a restart or a new fit, the model is judged afresh)."""
        self._values = collections.deque(maxlen=self.window)
        self._sum = 0.0

    @property
    def statistic(self) -> float:
        """The window mean, or NaN until the window is full."""
        return self._sum / len(self._values) if len(self._values) == self.window \
            else float('nan')

    def add(self, error: ArrayLike, innovation_covariance: ArrayLike, threshold: float) -> bool:
        """Add ``e' Lambda^-1 e`` of one sample; whether the window's mean exceeds ``threshold``.

        Only a full window signals.

        Parameters
        ----------
        error : (p,) array_like
            The prediction error ``e(k)``.
        innovation_covariance : (p, p) array_like
            ``Lambda``; a singular one adds nothing and signals nothing.
        threshold : float

        Returns
        -------
        bool
        """
        try:
            value = float(error @ np.linalg.solve(innovation_covariance, error))
        except np.linalg.LinAlgError:
            return False
        values = self._values
        if len(values) == self.window:
            self._sum -= values[0]
        values.append(value)
        self._sum += value
        return len(values) == self.window and self._sum / len(values) > threshold


class ChangeRefit(NamedTuple):
    """The least-squares re-fit of :func:`refit_after_change`.

    Attributes
    ----------
    theta : (d,) ndarray
        ``A``, ``B`` fitted, ``D = A + (D - A)`` of before the change.
    P : (d, d) ndarray
        The fit's covariance, by output row; ``D``'s entries move with ``A``'s
        (unless ``D`` was kept).
    innovation_covariance : (p, p) ndarray or None
        Of the residuals, when there are more than ``p`` of them.
    residuals : (N - l, p) ndarray
    """

    theta: NDArray[np.float64]
    P: NDArray[np.float64]
    innovation_covariance: Optional[NDArray[np.float64]]
    residuals: NDArray[np.float64]


def refit_after_change(y: NDArray, u_prev: NDArray, order: int, gain_before_change: NDArray,
                       current_theta: NDArray, minimum_phase_radius: float
                       ) -> Optional[ChangeRefit]:
    """Least-squares ``A, B`` on the samples since a change, with ``L_o = D - A`` kept.

    ``y(k) = -sum A_i y(k-i) + sum B_i u(k-i) + noise`` is fitted on the samples
    that have all their lags; ``D = A + gain_before_change`` keeps the Kalman gain
    of eq. 39 that the model had before the change, unless that makes ``D`` reach
    ``minimum_phase_radius``, in which case ``D`` is kept from ``current_theta``.

    Parameters
    ----------
    y : (N, p) ndarray
        ``y(k)`` since the change.
    u_prev : (N, m) ndarray
        ``u(k-1)`` beside each ``y(k)``.
    order : int
        ``l``.
    gain_before_change : (l, p, p) ndarray
        ``D_i - A_i`` of the estimate before the change.
    current_theta : (d,) ndarray
        The estimate now, whose ``D`` is kept if the new one is not minimum phase.
    minimum_phase_radius : float
        The largest root modulus of ``D`` accepted.

    Returns
    -------
    ChangeRefit or None
        ``None`` if the samples do not excite every lag yet (or the solve fails, or
        overflows on the data of a loop that diverged).
    """
    y = as_real_array('y', y, (None, None))
    u_prev = as_real_array('u_prev', u_prev, (y.shape[0], None))
    order = check_integer('order', order, 'a positive integer', 1)
    samples, p = y.shape
    m = u_prev.shape[1]
    # u(k-i) = u_prev[j - i + 1] for y[j] = y(k)
    regressors = np.concatenate([-_lags(y, order).reshape(samples, -1),
                                 _lags(u_prev, order, first=0).reshape(samples, -1)],
                                axis=1)[order:]
    targets = y[order:]
    try:
        with np.errstate(over='ignore', invalid='ignore'):  # checked below
            coefficients, _, rank, _ = np.linalg.lstsq(regressors, targets, rcond=None)
            unscaled = np.linalg.pinv(regressors.T @ regressors)
    except np.linalg.LinAlgError:
        return None
    if not (np.isfinite(coefficients).all() and np.isfinite(unscaled).all()):
        return None  # the products overflowed: the data of a loop that diverged
    if rank < regressors.shape[1]:
        return None  # the samples do not excite every lag yet: wait for more
    residuals = targets - regressors @ coefficients
    # column r of the coefficients is [A_1[r,:] .. A_l[r,:], B_1[r,:] .. B_l[r,:]]
    A = coefficients[:order * p].reshape(order, p, p).transpose(0, 2, 1)
    B = coefficients[order * p:].reshape(order, m, p).transpose(0, 2, 1)
    D = A + gain_before_change  # keep L_o = D - A (eq. 39)
    theta = np.concatenate([A.ravel(), B.ravel(), D.ravel()])
    keep_d = spectral_radius(D) >= minimum_phase_radius
    if keep_d:
        theta[-order * p * p:] = current_theta[-order * p * p:]
    # P: the fit's covariance, by output row; D's entries move with A's
    a_size, b_size = order * p * p, order * p * m
    dimension = theta.size
    covariance = np.zeros((dimension, dimension))
    variances = np.mean(residuals ** 2, axis=0) * targets.shape[0] / max(
        targets.shape[0] - regressors.shape[1], 1)
    for row in range(p):
        a_index = [lag * p * p + row * p + column for lag in range(order)
                   for column in range(p)]
        b_index = [a_size + lag * p * m + row * m + column for lag in range(order)
                   for column in range(m)]
        index = np.array(a_index + b_index)
        block = variances[row] * unscaled
        covariance[np.ix_(index, index)] = block
        if not keep_d:
            d_index = np.array(a_index) + a_size + b_size
            a_part = block[:len(a_index), :len(a_index)]
            covariance[np.ix_(d_index, d_index)] = a_part
            covariance[np.ix_(d_index, index)] = block[:len(a_index)]
            covariance[np.ix_(index, d_index)] = block[:, :len(a_index)]
    innovation_covariance = np.cov(residuals.T) + 1e-12 * np.eye(p) \
        if residuals.shape[0] > p else None
    return ChangeRefit(theta, covariance + 1e-12 * np.eye(dimension), innovation_covariance,
                       residuals)
