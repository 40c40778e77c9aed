"""Residual tests: whiteness (autocorrelation) and independence from the input.

The confidence bounds follow MATLAB's ``resid``: a normalised correlation is
insignificant within ``+-z / sqrt(N)`` with ``z`` the two-sided normal quantile
of ``confidence`` (99 % by default, ``z = 2.576``). For the residual-input
cross-correlation the bound is widened by the autocorrelation of both signals,
``+-z sqrt(sum_k r_ee(k) r_uu(k)) / sqrt(N)``.
"""

from typing import NamedTuple, Optional

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

from .exceptions import InsufficientDataError, ShapeError
from .validation import as_real_array, check_integer, check_number, shape_text

__all__ = ['WhitenessResult', 'whiteness_test']


class WhitenessResult(NamedTuple):
    """Result of :func:`whiteness_test`.

    Attributes
    ----------
    lags : (L + 1,) ndarray
        ``0 .. L`` for the autocorrelation.
    autocorrelation : (L + 1, p) ndarray
        Normalised autocorrelation of each residual channel (1 at lag 0).
    autocorrelation_bound : float
        ``z / sqrt(N)``.
    white : (p,) ndarray of bool
        Per channel: every lag ``1 .. L`` within the bound.
    ljung_box_pvalue : (p,) ndarray
        Portmanteau p-values, ``Q = N (N + 2) sum_k r(k)^2 / (N - k)`` against
        chi-square with ``L`` degrees of freedom.
    cross_lags : (2 L + 1,) ndarray or None
        ``-L .. L``; ``r_eu(k)`` correlates ``e(t)`` with ``u(t - k)``.
    cross_correlation : (2 L + 1, p, m) ndarray or None
    cross_correlation_bound : (p, m) ndarray or None
    independent : (p, m) ndarray of bool or None
        Every cross-correlation of the pair within its bound.
    """

    lags: NDArray[np.int64]
    autocorrelation: NDArray[np.float64]
    autocorrelation_bound: float
    white: NDArray[np.bool_]
    ljung_box_pvalue: NDArray[np.float64]
    cross_lags: Optional[NDArray[np.int64]]
    cross_correlation: Optional[NDArray[np.float64]]
    cross_correlation_bound: Optional[NDArray[np.float64]]
    independent: Optional[NDArray[np.bool_]]


def _normalised_correlation(a: NDArray, b: NDArray, lags: int) -> NDArray:
    """``r_ab(k) = sum_t a(t) b(t-k) / (N sigma_a sigma_b)`` for ``k = -lags .. lags``."""
    samples = a.shape[0]
    a0 = a - a.mean(axis=0)
    b0 = b - b.mean(axis=0)
    scale = np.outer(np.sqrt((a0 ** 2).mean(axis=0)), np.sqrt((b0 ** 2).mean(axis=0)))
    out = np.zeros((2 * lags + 1, a.shape[1], b.shape[1]))
    for index, lag in enumerate(range(-lags, lags + 1)):
        if lag >= 0:
            out[index] = a0[lag:].T @ b0[:samples - lag]
        else:
            out[index] = a0[:samples + lag].T @ b0[-lag:]
    return out / (samples * scale)


def whiteness_test(residuals: ArrayLike, lags: int = 25, u: Optional[ArrayLike] = None,
                   confidence: float = 0.99) -> WhitenessResult:
    """Autocorrelation test of residuals, and their cross-correlation with the input.

    Parameters
    ----------
    residuals : (N, p) array_like
    lags : int
        Largest lag ``L`` (MATLAB's default is 25).
    u : (N, m) array_like, optional
        The input; gives the cross-correlation test.
    confidence : float
        Level of the bounds, 0.99 as in MATLAB's ``resid``.

    Returns
    -------
    WhitenessResult
    """
    e = as_real_array('residuals', residuals)
    if e.ndim == 1:
        e = e[:, None]
    if e.ndim != 2:
        raise ShapeError(f'residuals must have shape (N, p), got {shape_text(e.shape)}')
    samples = e.shape[0]
    lags = check_integer('lags', lags, 'a positive integer', 1)
    if samples < 2 * lags + 2:
        raise InsufficientDataError(f'{samples} samples are too few for {lags} lags')
    confidence = check_number('confidence', confidence, 'a number in (0.5, 1)',
                              lambda number: 0.5 < number < 1.0)
    if np.any(e.std(axis=0) == 0):
        raise InsufficientDataError('a residual channel is constant; its correlation is undefined')
    z = float(scipy.stats.norm.ppf(0.5 + confidence / 2.0))
    bound = z / np.sqrt(samples)
    channels = e.shape[1]
    auto = np.stack([_normalised_correlation(e[:, [i]], e[:, [i]], lags)[lags:, 0, 0]
                     for i in range(channels)], axis=1)
    white = np.all(np.abs(auto[1:]) <= bound, axis=0)
    ks = np.arange(1, lags + 1)
    statistic = samples * (samples + 2) * np.sum(auto[1:] ** 2 / (samples - ks)[:, None], axis=0)
    pvalue = scipy.stats.chi2.sf(statistic, lags)
    cross_lags = cross = cross_bound = independent = None
    if u is not None:
        inputs = as_real_array('u', u)
        if inputs.ndim == 1:
            inputs = inputs[:, None]
        if inputs.ndim != 2 or inputs.shape[0] != samples:
            raise ShapeError(f'u must have shape ({samples}, m), got {shape_text(inputs.shape)}')
        if np.any(inputs.std(axis=0) == 0):
            raise InsufficientDataError('an input channel is constant; its correlation is '
                                        'undefined')
        cross_lags = np.arange(-lags, lags + 1)
        cross = _normalised_correlation(e, inputs, lags)
        input_auto = np.stack([_normalised_correlation(inputs[:, [j]], inputs[:, [j]], lags)[
            :, 0, 0] for j in range(inputs.shape[1])], axis=1)
        residual_auto = np.concatenate([auto[:0:-1], auto], axis=0)  # lags -L .. L
        widening = np.einsum('ki,kj->ij', residual_auto, input_auto)
        cross_bound = z * np.sqrt(np.maximum(widening, 1e-12)) / np.sqrt(samples)
        independent = np.all(np.abs(cross) <= cross_bound[None], axis=0)
    return WhitenessResult(np.arange(lags + 1), auto, float(bound), white, pvalue, cross_lags,
                           cross, cross_bound, independent)
