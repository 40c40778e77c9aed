"""Block observable and block controllable canonical forms (eq. 20-21 and dual).

With ``n = p l`` states and ``p`` outputs the block observable form has
identity blocks on the sub-diagonal, last block column ``[-A_l; ...; -A_1]``,
``C_o = [0 ... 0 I_p]`` and ``B_o = [B_l; ...; B_1]``; it realises the left
MFD ``A(q^-1)^-1 B(q^-1)`` of eq. 38. Its dual, with ``n = m l`` and ``m``
inputs, has ``B_c = [0; ...; 0; I_m]`` and last block row ``[-A_l, ..., -A_1]``.
"""

from typing import NamedTuple, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import NotBlockControllableError, NotBlockObservableError, ShapeError
from .validation import as_real_array, as_square_matrix, shape_text

__all__ = [
    'CanonicalForm',
    'block_observable_form',
    'block_controllable_form',
    'observability_transform',
    'controllability_transform',
    'observable_realization',
    'observable_form_coefficients',
    'RANK_CONDITION_LIMIT',
]

#: Above this condition number ``Omega_o`` or ``Omega_c`` counts as rank deficient.
RANK_CONDITION_LIMIT = 1e10


class CanonicalForm(NamedTuple):
    """A state-space realisation in canonical coordinates, with ``x = T x_new``.

    Attributes
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    C : (p, n) ndarray
    T : (n, n) ndarray
        The similarity ``x = T x_new``, so ``A = T^-1 A_orig T``.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    T: NDArray[np.float64]


def _check_system(A: ArrayLike, B: Optional[ArrayLike], C: Optional[ArrayLike]):
    state_matrix = as_square_matrix('A', A)
    size = state_matrix.shape[0]
    input_matrix = None if B is None else as_real_array('B', B, (size, None))
    output_matrix = None if C is None else as_real_array('C', C, (None, size))
    return state_matrix, input_matrix, output_matrix


def _block_degree(size: int, width: int, what: str, error_type) -> int:
    if width == 0 or size % width:
        raise error_type(
            f'a block {what} form needs n = {size} to be a multiple of the number of '
            f'{"outputs" if what == "observable" else "inputs"} ({width})',
            rank=0, expected_rank=size, condition=float('inf'),
        )
    return size // width


def _rank_report(matrix: NDArray) -> tuple:
    singular_values = np.linalg.svd(matrix, compute_uv=False)
    condition = float(singular_values[0] / singular_values[-1]) if singular_values[-1] > 0 \
        else float('inf')
    # numpy.linalg.matrix_rank's default tolerance, from the same singular values
    tolerance = singular_values.max(initial=0.0) * max(matrix.shape) * np.finfo(float).eps
    rank = int(np.count_nonzero(singular_values > tolerance))
    return rank, condition


def observability_transform(A: ArrayLike, C: ArrayLike) -> NDArray[np.float64]:
    """``T_o`` of eq. 21: ``T_o = [q, A q, ..., A^(l-1) q]``, ``q = Omega_o^-1 J^T``.

    Parameters
    ----------
    A : (n, n) array_like
    C : (p, n) array_like
        ``n`` must equal ``p l``.

    Returns
    -------
    T : (n, n) ndarray
        ``x = T x_o`` maps block observable coordinates to the original ones.

    Raises
    ------
    NotBlockObservableError
        If ``Omega_o = [C; CA; ...; CA^(l-1)]`` is singular or has a
        condition number above :data:`RANK_CONDITION_LIMIT`; the error
        carries ``rank`` and ``condition``.
    """
    state_matrix, _, output_matrix = _check_system(A, None, C)
    return _observability_transform(state_matrix, output_matrix)


def _observability_transform(A: NDArray, C: NDArray) -> NDArray:
    size, outputs = A.shape[0], C.shape[0]
    degree = _block_degree(size, outputs, 'observable', NotBlockObservableError)
    blocks = [C]
    for _ in range(degree - 1):
        blocks.append(blocks[-1] @ A)
    omega = np.vstack(blocks)  # eq. 21: Omega_o = [C; CA; ...; CA^(l-1)]
    rank, condition = _rank_report(omega)
    if rank < size or condition > RANK_CONDITION_LIMIT:
        raise NotBlockObservableError(
            f'(A, C) is not block observable with l = {degree}: Omega_o has rank {rank} '
            f'of {size} and condition number {condition:.3g}',
            rank=rank, expected_rank=size, condition=condition,
        )
    selector = np.zeros((size, outputs))
    selector[-outputs:] = np.eye(outputs)  # J^T = [0 ... 0 I_p]^T
    q = np.linalg.solve(omega, selector)
    columns = [q]
    for _ in range(degree - 1):
        columns.append(A @ columns[-1])
    return np.hstack(columns)


def controllability_transform(A: ArrayLike, B: ArrayLike) -> NDArray[np.float64]:
    """The dual of :func:`observability_transform`, for block controllable form.

    ``T_c1 = [0 ... 0 I_m] [B, AB, ..., A^(l-1) B]^-1`` (Theorem 1) and
    ``T^-1 = [T_c1; T_c1 A; ...; T_c1 A^(l-1)]``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
        ``n`` must equal ``m l``.

    Returns
    -------
    T : (n, n) ndarray
        ``x = T x_c``.

    Raises
    ------
    NotBlockControllableError
        If ``Omega_c`` is singular or too ill-conditioned; carries ``rank``
        and ``condition``.
    """
    state_matrix, input_matrix, _ = _check_system(A, B, None)
    return _controllability_transform(state_matrix, input_matrix)


def _controllability_transform(A: NDArray, B: NDArray) -> NDArray:
    return _controllability_transforms(A, B)[0]


def _controllability_transforms(A: NDArray, B: NDArray) -> tuple:
    """``(T, T^-1)`` of block controllable form from validated ``A, B``."""
    size, inputs = A.shape[0], B.shape[1]
    degree = _block_degree(size, inputs, 'controllable', NotBlockControllableError)
    blocks = [B]
    for _ in range(degree - 1):
        blocks.append(A @ blocks[-1])
    omega = np.hstack(blocks)  # Omega_c = [B, AB, ..., A^(l-1) B]
    rank, condition = _rank_report(omega)
    if rank < size or condition > RANK_CONDITION_LIMIT:
        raise NotBlockControllableError(
            f'(A, B) is not block controllable with l = {degree}: Omega_c has rank {rank} '
            f'of {size} and condition number {condition:.3g}',
            rank=rank, expected_rank=size, condition=condition,
        )
    selector = np.zeros((inputs, size))
    selector[:, -inputs:] = np.eye(inputs)
    first_row = np.linalg.solve(omega.T, selector.T).T  # T_c1 = [0 .. I_m] Omega_c^-1
    rows = [first_row]
    for _ in range(degree - 1):
        rows.append(rows[-1] @ A)
    inverse = np.vstack(rows)
    return np.linalg.inv(inverse), inverse


def block_observable_form(A: ArrayLike, B: ArrayLike, C: ArrayLike) -> CanonicalForm:
    """Transform ``(A, B, C)`` to block observable form (eq. 20-21).

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    C : (p, n) array_like
        ``n = p l``.

    Returns
    -------
    CanonicalForm
        ``A_o = T^-1 A T`` (last block column ``[-A_l; ...; -A_1]``),
        ``B_o = T^-1 B``, ``C_o = C T = [0 ... 0 I_p]`` and ``T``.

    Raises
    ------
    NotBlockObservableError
        If ``(A, C)`` is not block observable (rank and condition reported).
    """
    state_matrix, input_matrix, output_matrix = _check_system(A, B, C)
    transform = _observability_transform(state_matrix, output_matrix)
    return _apply(state_matrix, input_matrix, output_matrix, transform)


def block_controllable_form(A: ArrayLike, B: ArrayLike, C: ArrayLike) -> CanonicalForm:
    """Transform ``(A, B, C)`` to block controllable form, the dual of eq. 20-21.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
        ``n`` must equal ``m l``.
    C : (p, n) array_like

    Returns
    -------
    CanonicalForm
        ``A_c`` with identity blocks on the super-diagonal and last block row
        ``[-A_l, ..., -A_1]``, ``B_c = [0; ...; I_m]``, ``C_c = C T`` and ``T``.

    Raises
    ------
    NotBlockControllableError
        If ``(A, B)`` is not block controllable (rank and condition reported).
    """
    state_matrix, input_matrix, output_matrix = _check_system(A, B, C)
    transform = _controllability_transform(state_matrix, input_matrix)
    return _apply(state_matrix, input_matrix, output_matrix, transform)


def _apply(A: NDArray, B: NDArray, C: NDArray, T: NDArray) -> CanonicalForm:
    return CanonicalForm(
        A=np.linalg.solve(T, A @ T),
        B=np.linalg.solve(T, B),
        C=C @ T,
        T=T,
    )


def observable_realization(
    a_coefficients: ArrayLike, b_coefficients: ArrayLike
) -> CanonicalForm:
    """Block observable realisation of ``A(q^-1)^-1 B(q^-1)`` (eq. 20, 38).

    Parameters
    ----------
    a_coefficients : (l, p, p) array_like
        ``A_1 .. A_l`` of ``A(q^-1) = I + A_1 q^-1 + ... + A_l q^-l``.
    b_coefficients : (l, p, m) array_like
        ``B_1 .. B_l`` of ``B(q^-1) = B_1 q^-1 + ... + B_l q^-l``.

    Returns
    -------
    CanonicalForm
        ``A_o``, ``B_o = [B_l; ...; B_1]``, ``C_o = [0 ... 0 I_p]`` and
        ``T = I``.
    """
    a_stack = as_real_array('a_coefficients', a_coefficients)
    if a_stack.ndim != 3 or a_stack.shape[1] != a_stack.shape[2]:
        raise ShapeError(
            f'a_coefficients must have shape (l, p, p), got {shape_text(a_stack.shape)}'
        )
    degree, outputs, _ = a_stack.shape
    b_stack = as_real_array('b_coefficients', b_coefficients, (degree, outputs, None))
    size = degree * outputs
    state_matrix = np.zeros((size, size))
    state_matrix[outputs:, :-outputs] = np.eye(size - outputs)
    state_matrix[:, -outputs:] = -np.concatenate(list(a_stack[::-1]), axis=0)
    input_matrix = np.concatenate(list(b_stack[::-1]), axis=0)
    output_matrix = np.zeros((outputs, size))
    output_matrix[:, -outputs:] = np.eye(outputs)
    return CanonicalForm(state_matrix, input_matrix, output_matrix, np.eye(size))


def observable_form_coefficients(A_o: ArrayLike, outputs: int) -> NDArray[np.float64]:
    """Read ``A_1 .. A_l`` back from a block observable ``A_o`` (its last block column).

    Parameters
    ----------
    A_o : (l p, l p) array_like
    outputs : int
        ``p``, the block size.

    Returns
    -------
    (l, p, p) ndarray
        ``A_1 .. A_l``.

    Raises
    ------
    ShapeError
        If ``A_o`` is not in block observable form (sub-diagonal identity blocks
        and zeros elsewhere outside the last block column).
    """
    state_matrix = as_square_matrix('A_o', A_o)
    size = state_matrix.shape[0]
    if outputs < 1 or size % outputs:
        raise ShapeError(f'A_o of order {size} has no block structure with p = {outputs}')
    expected = np.zeros((size, size - outputs))
    expected[outputs:, :] = np.eye(size - outputs)
    if not np.allclose(state_matrix[:, :-outputs], expected, atol=1e-9):
        raise ShapeError(
            'A_o is not in block observable form: its first block columns must be '
            'the identity blocks of eq. 20'
        )
    column = -state_matrix[:, -outputs:]
    degree = size // outputs
    return np.ascontiguousarray(column.reshape(degree, outputs, outputs)[::-1])
