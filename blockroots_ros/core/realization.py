"""State-space realisations from transfer matrices: Markov parameters and Ho-Kalman."""

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import ParameterError, ShapeError
from .validation import as_real_array, as_square_matrix, check_integer, shape_text

__all__ = ['Realization', 'markov_parameters', 'ho_kalman', 'frequency_response', 'hinf_norm']


class Realization(NamedTuple):
    """A discrete-time realisation ``(A, B, C)`` and the Hankel singular values it kept.

    Attributes
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    C : (p, n) ndarray
    hankel_singular_values : (k,) ndarray
        All singular values of the Hankel matrix; those past ``n`` were dropped.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    hankel_singular_values: NDArray[np.float64]


def markov_parameters(numerators: ArrayLike, denominator: ArrayLike, count: int) -> NDArray:
    """Markov parameters ``h_1 .. h_count`` of ``H(z) = N(z) / Delta(z)``.

    Parameters
    ----------
    numerators : (r, p, m) array_like
        ``N_1 .. N_r`` of ``N(z) = N_1 z^(r-1) + ... + N_r``.
    denominator : (r + 1,) array_like
        ``Delta(z) = z^r + delta_1 z^(r-1) + ... + delta_r``, leading 1 first.
    count : int

    Returns
    -------
    h : (count, p, m) ndarray
        ``H(z) = sum_k h_k z^-k``.
    """
    numerator = as_real_array('numerators', numerators)
    delta = as_real_array('denominator', denominator)
    if numerator.ndim != 3 or delta.shape != (numerator.shape[0] + 1,):
        raise ShapeError(f'need numerators (r, p, m) and a denominator of r + 1 coefficients, '
                         f'got {shape_text(numerator.shape)} and {shape_text(delta.shape)}')
    if delta[0] == 0:
        raise ParameterError('the denominator must have a non-zero leading coefficient')
    delta = delta / delta[0]
    numerator = numerator / as_real_array('denominator', denominator)[0]
    degree = numerator.shape[0]
    h = np.zeros((count,) + numerator.shape[1:])
    for k in range(count):
        # z^r H(z) Delta-recursion: h_(k+1) = N_(k+1) - sum_j delta_j h_(k+1-j)
        value = numerator[k].copy() if k < degree else np.zeros(numerator.shape[1:])
        for j in range(1, min(k, degree) + 1):
            value -= delta[j] * h[k - j]
        h[k] = value
    return h


def ho_kalman(markov: ArrayLike, order: int) -> Realization:
    """Balanced minimal realisation of order ``n`` from Markov parameters (Ho-Kalman).

    Parameters
    ----------
    markov : (2 k, p, m) array_like
        ``h_1 .. h_(2k)``; the Hankel matrix uses ``k`` block rows and columns.
    order : int
        ``n``, the number of states kept.
    """
    h = as_real_array('markov', markov)
    if h.ndim != 3 or h.shape[0] < 2:
        raise ShapeError(f'markov must have shape (2 k, p, m), got {shape_text(h.shape)}')
    blocks = h.shape[0] // 2
    p, m = h.shape[1:]
    if not 1 <= order <= blocks * min(p, m):
        raise ParameterError(f'order must lie in 1..{blocks * min(p, m)}, got {order}')
    hankel = np.block([[h[i + j] for j in range(blocks)] for i in range(blocks)])
    shifted = np.block([[h[i + j + 1] for j in range(blocks)] for i in range(blocks)])
    U, singular_values, Vh = np.linalg.svd(hankel)
    root = np.sqrt(singular_values[:order])
    observability = U[:, :order] * root
    controllability = (Vh[:order].T * root).T
    A = np.linalg.pinv(observability) @ shifted @ np.linalg.pinv(controllability)
    return Realization(A, controllability[:, :m], observability[:p], singular_values)


def frequency_response(A: ArrayLike, B: ArrayLike, C: ArrayLike, points: int = 512) -> NDArray:
    """``H(e^jw) = C (e^jw I - A)^-1 B`` on ``points`` frequencies in ``[0, pi]``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    C : (p, n) array_like
    points : int, optional
        Frequencies, evenly spaced from 0 to ``pi`` rad per sample (at least 2).

    Returns
    -------
    (points, p, m) complex ndarray
    """
    state = as_square_matrix('A', A)
    size = state.shape[0]
    inputs = as_real_array('B', B, (size, None))
    outputs = as_real_array('C', C, (None, size))
    check_integer('points', points, 'an integer of at least 2', 2)
    frequencies = np.exp(1j * np.linspace(0.0, np.pi, points))
    identity = np.eye(size)
    return np.array([outputs @ np.linalg.solve(z * identity - state, inputs)
                     for z in frequencies])


def hinf_norm(response: NDArray) -> float:
    """Largest singular value over a frequency grid from :func:`frequency_response`.

    Parameters
    ----------
    response : (points, p, m) ndarray

    Returns
    -------
    float
        The H-infinity norm on that grid (a lower bound of the true one).
    """
    return float(np.linalg.svd(response, compute_uv=False).max())
