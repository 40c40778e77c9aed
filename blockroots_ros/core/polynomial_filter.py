"""MIMO FIR and IIR filtering by matrix polynomials in the delay operator.

``P(q^-1) = I + P_1 q^-1 + ... + P_l q^-l`` acts on a sequence ``x[k]`` of
vectors (or of ``p x d`` matrices, column by column). The inverse filter
``P(q^-1)^-1`` is the MIMO IIR filter of Algorithm 2. It is computed as
``adj P / det P``: one scalar recursive filter ``1 / det P(q^-1)`` (run by
:func:`scipy.signal.lfilter` on every channel at once) followed by the FIR
filter ``adj P(q^-1)``. With zero initial conditions this equals the
recursion ``z[k] = x[k] - P_1 z[k-1] - ... - P_l z[k-l]``.
"""

from typing import NamedTuple

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from .exceptions import NotRealError, ShapeError
from .validation import shape_text

__all__ = [
    'DeterminantAdjugate',
    'determinant_adjugate',
    'polynomial_filter',
    'inverse_polynomial_filter',
    'inverse_polynomial_filter_recursive',
    'spectral_radius',
]


class DeterminantAdjugate(NamedTuple):
    """Scalar and matrix polynomials with ``P(z)^-1 = adjugate(z) / determinant(z)``.

    Attributes
    ----------
    determinant : (l p + 1,) ndarray
        Coefficients of ``det P(z)`` in powers ``z^0, z^1, ...``; ``[0] = 1``.
    adjugate : (l (p - 1) + 1, p, p) ndarray
        Coefficients of ``adj P(z)``.
    """

    determinant: NDArray[np.float64]
    adjugate: NDArray[np.float64]


def _adjugate(matrices: NDArray) -> NDArray:
    """Adjugates of a stack of square matrices, robust to singular ones (via SVD)."""
    U, singular_values, Vh = np.linalg.svd(matrices)
    size = singular_values.shape[-1]
    products = np.ones_like(singular_values)
    for index in range(size):
        others = np.delete(singular_values, index, axis=-1)
        products[..., index] = np.prod(others, axis=-1)
    orientation = np.linalg.det(U) * np.linalg.det(Vh)
    # adj(M) = det(U) det(V^H) V adj(S) U^H for M = U S V^H
    return orientation[..., None, None] * np.einsum(
        '...ja,...j,...bj->...ab', Vh.conj(), products, U.conj())


def determinant_adjugate(coefficients: NDArray[np.float64]) -> DeterminantAdjugate:
    """``det`` and ``adj`` of the monic ``P(z) = I + P_1 z + ... + P_l z^l``.

    Evaluated on ``l p + 1`` points of the unit circle and interpolated by FFT,
    which is exact up to rounding because both degrees are below that count.

    Parameters
    ----------
    coefficients : (l, p, p) ndarray
        ``P_1 .. P_l``.
    """
    degree, size, _ = coefficients.shape
    points = degree * size + 1
    padded = np.zeros((points, size, size))
    padded[0] = np.eye(size)
    padded[1:degree + 1] = coefficients
    values = np.fft.fft(padded, axis=0)  # P(z_j), z_j = exp(-2 pi i j / points)
    determinant = np.fft.ifft(np.linalg.det(values)).real
    adjugate = np.fft.ifft(_adjugate(values), axis=0).real
    return DeterminantAdjugate(determinant[:degree * size + 1],
                               adjugate[:degree * (size - 1) + 1])


def _float_array(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a float array (no copy, no finiteness check: these run in the fits)."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise NotRealError(f'{name} must be a real numeric array: {error}') from error


def _as_stack(coefficients: ArrayLike, square: bool) -> NDArray:
    """``coefficients`` as an ``(l, r, s)`` float stack (``r = s`` if ``square``)."""
    stack = _float_array('coefficients', coefficients)
    if stack.ndim != 3 or stack.shape[0] == 0 or (square and stack.shape[1] != stack.shape[2]):
        expected = '(l, p, p)' if square else '(l, r, s)'
        raise ShapeError(f'coefficients must have shape {expected} with l >= 1, got '
                         f'{shape_text(stack.shape)}')
    return stack


def _as_sequence(name: str, x: ArrayLike, size: int) -> NDArray:
    array = _float_array(name, x)
    if array.ndim < 2 or array.shape[1] != size:
        raise ShapeError(
            f'{name} must have shape (N, {size}, ...), got {shape_text(array.shape)}')
    return array


def _fir(coefficients: NDArray, x: NDArray, first: NDArray = None) -> NDArray:
    """``sum_i coefficients[i] x[k - i]`` (``first`` is an optional extra ``i = 0`` term)."""
    out = np.zeros(x.shape[:1] + (coefficients.shape[1],) + x.shape[2:])
    for lag, coefficient in enumerate(coefficients):
        if lag >= x.shape[0]:
            break
        out[lag:] += np.einsum('ij,nj...->ni...', coefficient, x[:x.shape[0] - lag])
    return out


def polynomial_filter(coefficients: ArrayLike, x: ArrayLike, monic: bool = True) -> NDArray:
    """Apply ``P(q^-1)`` to a sequence, with zero initial conditions.

    Parameters
    ----------
    coefficients : (l, r, s) array_like
        ``P_1 .. P_l`` (index 0 multiplies ``q^-1``).
    x : (N, s, ...) array_like
        The sequence; trailing axes are filtered independently.
    monic : bool
        ``True`` for ``I + P_1 q^-1 + ...`` (needs ``r = s``), ``False`` for
        ``P_1 q^-1 + ... + P_l q^-l`` (the input polynomial ``B``).

    Returns
    -------
    out : (N, r, ...) ndarray
    """
    stack = _as_stack(coefficients, square=monic)
    sequence = _as_sequence('x', x, stack.shape[2])
    delayed = np.concatenate([np.zeros((1,) + stack.shape[1:]), stack])
    out = _fir(delayed, sequence)
    if monic:
        out += sequence
    return out


def inverse_polynomial_filter(coefficients: ArrayLike, x: ArrayLike) -> NDArray:
    """Apply ``P(q^-1)^-1`` (MIMO IIR, Algorithm 2) with zero initial conditions.

    Parameters
    ----------
    coefficients : (l, p, p) array_like
        ``P_1 .. P_l`` of the monic ``P``; ``det P`` should have its zeros
        outside the unit circle in ``q^-1`` (minimum phase), or the output grows.
    x : (N, p, ...) array_like

    Returns
    -------
    z : (N, p, ...) ndarray
        The solution of ``P(q^-1) z = x``.
    """
    stack = _as_stack(coefficients, square=True)
    sequence = _as_sequence('x', x, stack.shape[1])
    factors = determinant_adjugate(stack)
    scalar_filtered = scipy.signal.lfilter([1.0], factors.determinant, sequence, axis=0)
    return _fir(factors.adjugate, scalar_filtered)


def inverse_polynomial_filter_recursive(coefficients: ArrayLike, x: ArrayLike) -> NDArray:
    """Reference loop for :func:`inverse_polynomial_filter`: ``z[k] = x[k] - sum P_i z[k-i]``.

    Parameters
    ----------
    coefficients : (l, p, p) array_like
    x : (N, p) array_like

    Returns
    -------
    (N, p) ndarray
        From zero initial conditions, one sample at a time (slow; for tests).
    """
    stack = _as_stack(coefficients, square=True)
    sequence = _as_sequence('x', x, stack.shape[1])
    out = np.zeros_like(sequence)
    for k in range(sequence.shape[0]):
        value = sequence[k].copy()
        for lag in range(1, min(k, stack.shape[0]) + 1):
            value -= np.tensordot(stack[lag - 1], out[k - lag], axes=(1, 0))
        out[k] = value
    return out


def spectral_radius(coefficients: ArrayLike) -> float:
    """Largest modulus of the roots of ``z^l I + P_1 z^(l-1) + ... + P_l``.

    Below 1 means ``P(q^-1)`` is stable and inversely stable (minimum phase).

    Parameters
    ----------
    coefficients : (l, p, p) array_like
        ``P_1 .. P_l``, e.g. :attr:`ArmaxModel.A` or :attr:`ArmaxModel.D`.

    Returns
    -------
    float
    """
    stack = _as_stack(coefficients, square=True)
    degree, size, _ = stack.shape
    companion = np.zeros((degree * size, degree * size))
    companion[:size, :] = -np.concatenate(list(stack), axis=1)
    companion[size:, :-size] = np.eye((degree - 1) * size)
    return float(np.abs(np.linalg.eigvals(companion)).max())
