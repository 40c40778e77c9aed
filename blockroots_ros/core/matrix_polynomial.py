"""Monic matrix polynomials, their block Vandermonde matrices and companions.

A monic lambda-matrix of degree ``l`` and order ``m`` is
``A(lambda) = lambda^l I + A_1 lambda^(l-1) + ... + A_l`` (eq. 3 with
``A_0 = I``). Its coefficients are stored as an ``(l, m, m)`` array whose index
0 is ``A_1``. A right solvent ``R`` satisfies ``sum_i A_i R^(l-i) = 0`` and a
left solvent ``L`` satisfies ``sum_i L^(l-i) A_i = 0`` (eq. 4).
"""

from typing import Literal, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import ConjugatePairError, ParameterError, ShapeError, SingularVandermondeError
from .validation import as_complex_array, as_real_array, check_choice, shape_text

__all__ = [
    'block_vandermonde',
    'monic_coefficients',
    'evaluate_right',
    'evaluate_left',
    'block_companion',
    'latent_roots',
    'as_solvent_stack',
    'VANDERMONDE_CONDITION_LIMIT',
]

Side = Literal['right', 'left']

#: Above this condition number a block Vandermonde matrix is treated as singular.
VANDERMONDE_CONDITION_LIMIT = 1e12


def _check_side(side: str) -> None:
    check_choice('side', side, ('right', 'left'))


def as_solvent_stack(name: str, solvents: ArrayLike) -> NDArray[np.complex128]:
    """Validate a stack of ``l`` square ``m x m`` solvents, shape ``(l, m, m)``.

    A single ``(m, m)`` matrix is read as ``l = 1``. Complex solvents are
    allowed only where their conjugates are in the stack too, so that the
    matrix polynomial they define is real.

    Parameters
    ----------
    name : str
        For the messages.
    solvents : (l, m, m) or (m, m) array_like

    Returns
    -------
    (l, m, m) complex ndarray

    Raises
    ------
    ShapeError, NonFiniteError
        For another shape or NaN/Inf.
    ConjugatePairError
        For a complex solvent whose conjugate is not in the stack.
    """
    stack = as_complex_array(name, solvents)
    if stack.ndim == 2:
        stack = stack[np.newaxis]
    if stack.ndim != 3 or stack.shape[1] != stack.shape[2] or stack.shape[0] == 0:
        raise ShapeError(
            f'{name} must have shape (l, m, m) with l >= 1, got {shape_text(stack.shape)}'
        )
    scale = max(1.0, float(np.abs(stack).max()))
    tolerance = 1e-9 * scale
    unmatched = list(range(stack.shape[0]))
    while unmatched:
        index = unmatched.pop(0)
        matrix = stack[index]
        if np.abs(matrix.imag).max() <= tolerance:
            continue
        partner = next(
            (j for j in unmatched if np.abs(stack[j] - matrix.conj()).max() <= tolerance), None
        )
        if partner is None:
            raise ConjugatePairError(
                f'{name}[{index}] is complex and its complex conjugate is not among the '
                'solvents; a real matrix polynomial needs conjugate solvents in pairs'
            )
        unmatched.remove(partner)
    return stack


def block_vandermonde(solvents: ArrayLike, side: Side = 'right') -> NDArray:
    """Block Vandermonde matrix of ``l`` solvents.

    Parameters
    ----------
    solvents : (l, m, m) array_like
        The solvents ``S_1 .. S_l``; real, or complex in conjugate pairs.
    side : {'right', 'left'}
        ``'right'`` gives ``V_R`` with block ``(i, j) = S_j^i``, the matrix
        that block-diagonalises the block controllable companion.
        ``'left'`` gives ``V_L`` with block ``(i, j) = S_i^j``, the matrix
        printed in eq. 21 and eq. 45.

    Returns
    -------
    V : (l m, l m) ndarray
        Real when every solvent is real, complex otherwise.
    """
    _check_side(side)
    stack = as_solvent_stack('solvents', solvents)
    return _vandermonde(stack, side)


def _vandermonde(stack: NDArray, side: str) -> NDArray:
    degree, order, _ = stack.shape
    powers = np.empty((degree, degree, order, order), dtype=np.complex128)
    for j, matrix in enumerate(stack):
        power = np.eye(order, dtype=np.complex128)
        for i in range(degree):
            powers[i, j] = power
            power = power @ matrix
    if side == 'left':
        powers = powers.transpose(1, 0, 2, 3)
    vandermonde = powers.transpose(0, 2, 1, 3).reshape(degree * order, degree * order)
    return _real_if_close(vandermonde)


def _complete_set_vandermonde(stack: NDArray, side: str) -> Tuple[NDArray, float]:
    """The block Vandermonde of a solvent stack and its condition number.

    Raises
    ------
    SingularVandermondeError
        If the condition number exceeds :data:`VANDERMONDE_CONDITION_LIMIT`: the
        solvents are not a complete set.
    """
    vandermonde = _vandermonde(stack, side)
    condition = float(np.linalg.cond(vandermonde))
    if not np.isfinite(condition) or condition > VANDERMONDE_CONDITION_LIMIT:
        raise SingularVandermondeError(
            f'the {side} block Vandermonde matrix of the solvents is singular '
            f'(condition number {condition:.3g}); the solvents repeat or share '
            'eigenvalues and latent vectors, so they are not a complete set'
        )
    return vandermonde, condition


def _real_if_close(array: NDArray, tolerance: float = 0.0) -> NDArray:
    if np.abs(array.imag).max(initial=0.0) <= tolerance:
        return np.ascontiguousarray(array.real)
    return array


def monic_coefficients(solvents: ArrayLike, side: Side = 'right') -> NDArray[np.float64]:
    """Coefficients of the monic lambda-matrix that has the given solvents.

    For right solvents, ``[A_l ... A_1] V_R = -[S_1^l ... S_l^l]``; for left
    solvents, ``V_L [A_l; ...; A_1] = -[S_1^l; ...; S_l^l]`` (eq. 4).

    Parameters
    ----------
    solvents : (l, m, m) array_like
        A complete set of solvents; real, or complex in conjugate pairs.
    side : {'right', 'left'}
        Whether the solvents are right or left solvents.

    Returns
    -------
    coefficients : (l, m, m) ndarray
        ``A_1 .. A_l`` of ``lambda^l I + A_1 lambda^(l-1) + ... + A_l``.

    Raises
    ------
    SingularVandermondeError
        If the block Vandermonde matrix is singular, e.g. for repeated solvents.
    ConjugatePairError
        If a complex solvent comes without its conjugate.
    """
    _check_side(side)
    stack = as_solvent_stack('solvents', solvents)
    degree, order, _ = stack.shape
    vandermonde, condition = _complete_set_vandermonde(stack, side)
    top_powers = np.array([np.linalg.matrix_power(matrix, degree) for matrix in stack])
    try:
        if side == 'right':
            right_hand = np.concatenate(list(top_powers), axis=1)
            stacked = -np.linalg.solve(vandermonde.T, right_hand.T).T  # [A_l ... A_1]
            blocks = stacked.reshape(order, degree, order).transpose(1, 0, 2)
        else:
            right_hand = np.concatenate(list(top_powers), axis=0)
            stacked = -np.linalg.solve(vandermonde, right_hand)  # [A_l; ...; A_1]
            blocks = stacked.reshape(degree, order, order)
    except np.linalg.LinAlgError as error:
        raise SingularVandermondeError(f'block Vandermonde solve failed: {error}') from error
    coefficients = blocks[::-1]
    scale = max(1.0, float(np.abs(coefficients).max()))
    tolerance = max(1e-8, 100 * np.finfo(float).eps * condition) * scale
    if np.abs(coefficients.imag).max() > tolerance:
        raise ConjugatePairError('the solvents define a complex matrix polynomial')
    return np.ascontiguousarray(coefficients.real)


def _as_coefficients(coefficients: ArrayLike) -> NDArray[np.float64]:
    stack = as_real_array('coefficients', coefficients)
    if stack.ndim != 3 or stack.shape[1] != stack.shape[2] or stack.shape[0] == 0:
        raise ShapeError(
            f'coefficients must have shape (l, m, m) with l >= 1, got {shape_text(stack.shape)}'
        )
    return stack


def evaluate_right(coefficients: ArrayLike, X: ArrayLike) -> NDArray:
    """Right evaluation ``X^l + A_1 X^(l-1) + ... + A_l`` (eq. 4, left-hand sum).

    Parameters
    ----------
    coefficients : (l, m, m) array_like
        ``A_1 .. A_l``.
    X : (m, m) array_like
        The matrix argument; zero result means ``X`` is a right solvent.
    """
    stack = _as_coefficients(coefficients)
    order = stack.shape[1]
    matrix = as_complex_array('X', X, (order, order))
    value = np.eye(order, dtype=np.complex128)
    for coefficient in stack:
        value = value @ matrix + coefficient  # Horner: (... (X + A_1) X + A_2) ...
    return _real_if_close(value)


def evaluate_left(coefficients: ArrayLike, X: ArrayLike) -> NDArray:
    """Left evaluation ``X^l + X^(l-1) A_1 + ... + A_l`` (eq. 4, right-hand sum).

    Parameters
    ----------
    coefficients : (l, m, m) array_like
    X : (m, m) array_like
        Real or complex.

    Returns
    -------
    (m, m) ndarray
        Zero when ``X`` is a left solvent; real when it is close to real.
    """
    stack = _as_coefficients(coefficients)
    order = stack.shape[1]
    matrix = as_complex_array('X', X, (order, order))
    value = np.eye(order, dtype=np.complex128)
    for coefficient in stack:
        value = matrix @ value + coefficient
    return _real_if_close(value)


def block_companion(
    coefficients: ArrayLike, form: Literal['observable', 'controllable'] = 'observable'
) -> NDArray[np.float64]:
    """Block companion matrix of a monic lambda-matrix.

    ``'observable'`` is the block observable form of eq. 20: identity blocks on
    the sub-diagonal and last block column ``[-A_l; ...; -A_1]``.
    ``'controllable'`` is its block transpose: identity blocks on the
    super-diagonal and last block row ``[-A_l, ..., -A_1]``.

    Parameters
    ----------
    coefficients : (l, m, m) array_like
        ``A_1 .. A_l``.
    form : {'observable', 'controllable'}

    Returns
    -------
    companion : (l m, l m) ndarray

    Raises
    ------
    ParameterError
        For another ``form``.
    """
    stack = _as_coefficients(coefficients)
    degree, order, _ = stack.shape
    size = degree * order
    companion = np.zeros((size, size))
    if form == 'observable':
        companion[order:, :-order] = np.eye(size - order)
        companion[:, -order:] = -np.concatenate(list(stack[::-1]), axis=0)
    elif form == 'controllable':
        companion[:-order, order:] = np.eye(size - order)
        companion[-order:, :] = -np.concatenate(list(stack[::-1]), axis=1)
    else:
        raise ParameterError(f"form must be 'observable' or 'controllable', got {form!r}")
    return companion


def latent_roots(coefficients: ArrayLike) -> NDArray[np.complex128]:
    """Latent roots of a monic lambda-matrix: the zeros of ``det A(lambda)`` (Def. 2).

    Parameters
    ----------
    coefficients : (l, m, m) array_like
        ``A_1 .. A_l`` of ``lambda^l I + A_1 lambda^(l-1) + ... + A_l``.

    Returns
    -------
    (l m,) complex ndarray
        The eigenvalues of its block companion matrix.
    """
    return np.linalg.eigvals(block_companion(coefficients)).astype(np.complex128)
