"""Block-root assignment of observer, feedback and feedforward gains.

* :func:`observer_gain` places the block roots of ``A - L C`` (eq. 20-21).
* :func:`feedback_gain` places the block roots of ``A - B K`` in block
  controllable coordinates; ``method='paper'`` evaluates eq. 45 literally.
* :func:`feedforward_gain` gives unit DC gain from ``r`` to ``y`` (eq. 48).
* :func:`pole_distance` says how far placed poles are from the requested set.
"""

import warnings
from typing import Literal, Optional

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from .canonical_forms import _controllability_transform, _observability_transform
from .canonical_forms import observable_form_coefficients
from .exceptions import (DesignError, IllConditionedWarning, ParameterError, ShapeError,
                         SingularVandermondeError)
from .matrix_polynomial import Side, _complete_set_vandermonde, as_solvent_stack, block_companion
from .matrix_polynomial import monic_coefficients
from .validation import as_complex_array, as_real_array, as_square_matrix, check_integer
from .validation import shape_text

__all__ = ['observer_gain', 'feedback_gain', 'feedforward_gain', 'block_transpose',
           'pole_distance', 'PLACEMENT_RESIDUAL_LIMIT']

#: Above this relative residual a placed loop's coefficients count as inaccurate and
#: :func:`observer_gain` and :func:`feedback_gain` warn (well-conditioned designs give
#: about 1e-13; the residual grows with the condition number of the canonical transform).
PLACEMENT_RESIDUAL_LIMIT = 1e-6


def _check_placement(function: str, closed_loop: NDArray, transform: NDArray,
                     desired_coefficients: NDArray, form: str) -> None:
    """Warn if ``T^-1 closed_loop T`` is not the desired block companion matrix.

    An exact design makes the closed loop, in the canonical coordinates of
    ``transform``, the block companion matrix of the desired lambda-matrix; the
    largest entry of the difference, relative to that matrix, measures how much
    of the design the rounding in an ill-conditioned transform has lost.
    """
    target = block_companion(desired_coefficients, form)
    in_form = np.linalg.solve(transform, closed_loop @ transform)
    residual = float(np.abs(in_form - target).max() / max(1.0, np.abs(target).max()))
    if not residual <= PLACEMENT_RESIDUAL_LIMIT:
        warnings.warn(f'{function}: the closed loop misses the coefficients of the desired '
                      f'block roots by {residual:.2g} (relative) in {form} form, whose '
                      f'transform has condition number {np.linalg.cond(transform):.2g}; the '
                      'gain may be inaccurate', IllConditionedWarning, stacklevel=3)


def _solvent_stack_for(name: str, solvents: ArrayLike, degree: int, order: int) -> NDArray:
    stack = as_solvent_stack(name, solvents)
    if stack.shape != (degree, order, order):
        raise ShapeError(
            f'{name} must have shape {shape_text((degree, order, order))} for this system, '
            f'got {shape_text(stack.shape)}'
        )
    return stack


def block_transpose(column: ArrayLike, block_size: int) -> NDArray[np.float64]:
    """Block transpose ("BT" in eq. 45): ``[X_1; ...; X_l]`` to ``[X_1, ..., X_l]``.

    Parameters
    ----------
    column : (l q, r) array_like
        A column of ``l`` blocks of shape ``(q, r)``, ``q = block_size``.

    Returns
    -------
    row : (q, l r) ndarray
    """
    matrix = as_real_array('column', column)
    block_size = check_integer('block_size', block_size, 'a positive integer', 1)
    if matrix.ndim != 2 or matrix.shape[0] % block_size:
        raise ShapeError(
            f'column must have a multiple of {block_size} rows, got {shape_text(matrix.shape)}'
        )
    blocks = matrix.reshape(-1, block_size, matrix.shape[1])
    return np.concatenate(list(blocks), axis=1)


def observer_gain(
    A: ArrayLike, C: ArrayLike, solvents: ArrayLike, side: Side = 'right'
) -> NDArray[np.float64]:
    """Observer gain ``L`` that assigns block roots to ``A - L C`` (eq. 20-21).

    In block observable coordinates ``L_oi = A_di - A_i`` (eq. 20), where
    ``A_di`` are the coefficients of the desired monic lambda-matrix whose
    solvents are ``solvents``; then ``L = T_o L_o`` (eq. 21).

    Parameters
    ----------
    A : (n, n) array_like
    C : (p, n) array_like
        ``(A, C)`` must be block observable with ``n = p l``.
    solvents : (l, p, p) array_like
        Desired block roots; real, or complex in conjugate pairs.
    side : {'right', 'left'}
        How the solvents are read. ``'right'`` (default) reproduces the
        printed ``L_o`` of Example 1 (see NOTES.md). ``'left'`` is eq. 21 as
        printed, with the left block Vandermonde; it places the same
        eigenvalues with a different gain.

    Returns
    -------
    L : (n, p) ndarray
        ``eig(A - L C)`` is the union of the eigenvalues of the solvents.

    Raises
    ------
    NotBlockObservableError
        If ``(A, C)`` is not block observable.
    SingularVandermondeError
        If the solvents do not form a complete set (e.g. repeated).

    Warns
    -----
    IllConditionedWarning
        If ``T_o^-1 (A - L C) T_o`` misses the desired block companion matrix by more
        than :data:`PLACEMENT_RESIDUAL_LIMIT` (an ill-conditioned ``T_o``).
    """
    state_matrix = as_square_matrix('A', A)
    output_matrix = as_real_array('C', C, (None, state_matrix.shape[0]))
    transform = _observability_transform(state_matrix, output_matrix)
    outputs = output_matrix.shape[0]
    degree = state_matrix.shape[0] // outputs
    stack = _solvent_stack_for('solvents', solvents, degree, outputs)
    observable_matrix = np.linalg.solve(transform, state_matrix @ transform)
    plant_coefficients = observable_form_coefficients(observable_matrix, outputs)
    desired_coefficients = monic_coefficients(stack, side)
    # eq. 20: L_oi = A_di - A_i, stacked as [L_ol; ...; L_o1]
    gain_blocks = (desired_coefficients - plant_coefficients)[::-1]
    observable_gain = np.concatenate(list(gain_blocks), axis=0)
    gain = transform @ observable_gain  # eq. 21: L = T_o L_o
    _check_placement('observer_gain', state_matrix - gain @ output_matrix, transform,
                     desired_coefficients, 'observable')
    return gain


def feedback_gain(
    A: ArrayLike,
    B: ArrayLike,
    solvents: ArrayLike,
    method: Literal['controllable', 'paper'] = 'controllable',
    side: Side = 'right',
    C: Optional[ArrayLike] = None,
) -> NDArray[np.float64]:
    """State-feedback gain ``K`` for ``u = -K x`` by block-root assignment.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    solvents : (l, m, m) array_like
        Desired closed-loop block roots; real, or complex in conjugate pairs.
    method : {'controllable', 'paper'}
        ``'controllable'`` (default) goes to block controllable form
        (``B_c = [0; ...; I_m]``), sets the last block row of ``A_c - B_c K_c``
        to the desired coefficients, ``K_ci = A_ci - A_di`` in the dual of
        eq. 20, and maps back, ``K = K_c T_c^-1``. Then ``eig(A - B K)`` is
        the union of the solvents' eigenvalues.

        ``'paper'`` evaluates eq. 45 literally:
        ``K = BT(A_o [0; ...; I] - V_L^-1 [S_1^l; ...; S_l^l])`` on the block
        observable form. **It does not place the block roots** unless ``B_o``
        happens to be ``[0; ...; I]``; it is kept because it reproduces the
        printed ``F_FB`` of Example 3 (see NOTES.md). It needs ``m = p``, and
        ``A`` either already in block observable form or ``C`` given.
    side : {'right', 'left'}
        How the solvents are read by ``method='controllable'``. ``'paper'``
        always uses the left Vandermonde as printed.
    C : (m, n) array_like, optional
        Only for ``method='paper'``: transform ``(A, C)`` to block observable
        form first and return the gain in the original coordinates.

    Returns
    -------
    K : (m, n) ndarray

    Raises
    ------
    NotBlockControllableError
        For ``'controllable'``, if ``(A, B)`` is not block controllable.
    SingularVandermondeError
        If the solvents do not form a complete set.

    Warns
    -----
    IllConditionedWarning
        For ``'controllable'``, if ``T_c^-1 (A - B K) T_c`` misses the desired block
        companion matrix by more than :data:`PLACEMENT_RESIDUAL_LIMIT` (a nearly
        uncontrollable ``(A, B)``).
    """
    state_matrix = as_square_matrix('A', A)
    size = state_matrix.shape[0]
    input_matrix = as_real_array('B', B, (size, None))
    inputs = input_matrix.shape[1]
    if method == 'controllable':
        transform = _controllability_transform(state_matrix, input_matrix)
        stack = _solvent_stack_for('solvents', solvents, size // inputs, inputs)
        desired_coefficients = monic_coefficients(stack, side)
        gain = _controllable_gain(state_matrix, transform, desired_coefficients)
        _check_placement('feedback_gain', state_matrix - input_matrix @ gain, transform,
                         desired_coefficients, 'controllable')
        return gain
    if method == 'paper':
        return _paper_feedback_gain(state_matrix, inputs, solvents, C)
    raise ParameterError(f"method must be 'controllable' or 'paper', got {method!r}")


def _controllable_gain(state_matrix: NDArray, transform: NDArray,
                       desired_coefficients: NDArray,
                       inverse: Optional[NDArray] = None) -> NDArray:
    """``K = K_c T^-1`` from validated inputs and the desired ``A_d1 .. A_dl``.

    ``transform`` is ``T`` of block controllable form (``inverse`` its inverse,
    if known) and ``desired_coefficients`` is ``(l, m, m)``; a caller that keeps
    them can re-design on a new model without recomputing the desired coefficients.
    With ``inverse`` the two solves become products: faster, for the self-tuning
    re-design at every sample, but in ``bench_placement.py``'s worst case (n = 8,
    m = 4) 2-3 times less accurate, so :func:`feedback_gain` keeps the solves.
    """
    degree, inputs, _ = desired_coefficients.shape
    if inverse is None:
        last_row = np.linalg.solve(transform, state_matrix @ transform)[-inputs:, :]
    else:
        last_row = inverse[-inputs:, :] @ state_matrix @ transform
    # the last block row of T^-1 A T is -[A_l, ..., A_1]
    plant_coefficients = -last_row.reshape(inputs, degree, inputs).transpose(1, 0, 2)[::-1]
    gain_blocks = (desired_coefficients - plant_coefficients)[::-1]  # K_ci = A_di - A_i
    controllable_gain = np.concatenate(list(gain_blocks), axis=1)
    if inverse is None:
        return np.linalg.solve(transform.T, controllable_gain.T).T  # K = K_c T^-1
    return controllable_gain @ inverse  # K = K_c T^-1


def _paper_feedback_gain(
    state_matrix: NDArray, inputs: int, solvents: ArrayLike, C: Optional[ArrayLike]
) -> NDArray:
    size = state_matrix.shape[0]
    transform = np.eye(size)
    if C is not None:
        output_matrix = as_real_array('C', C, (None, size))
        transform = _observability_transform(state_matrix, output_matrix)
        state_matrix = np.linalg.solve(transform, state_matrix @ transform)
    if size % inputs:
        raise ShapeError(f"method='paper' needs n = {size} to be a multiple of m = {inputs}")
    observable_form_coefficients(state_matrix, inputs)  # checks the block structure, m = p
    degree = size // inputs
    stack = _solvent_stack_for('solvents', solvents, degree, inputs)
    left_vandermonde, _ = _complete_set_vandermonde(stack, 'left')
    top_powers = np.concatenate(
        [np.linalg.matrix_power(matrix, degree) for matrix in stack], axis=0)
    try:
        correction = np.linalg.solve(left_vandermonde, top_powers)
    except np.linalg.LinAlgError as error:
        raise SingularVandermondeError(f'eq. 45: the left block Vandermonde solve failed: '
                                       f'{error}') from error
    # eq. 45: F_FB = BT{ A_o [0; ...; I] - V_L^-1 [S_1^l; ...; S_l^l] }
    column = state_matrix[:, -inputs:] - correction
    if np.abs(np.imag(column)).max() > 1e-8 * max(1.0, np.abs(column).max()):
        raise DesignError("eq. 45 gave a complex gain; method='paper' needs real solvents")
    gain = block_transpose(np.real(column), inputs)
    return np.linalg.solve(transform.T, gain.T).T


def feedforward_gain(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, K: ArrayLike
) -> NDArray[np.float64]:
    """Feedforward gain for unit steady-state gain from ``r`` to ``y`` (eq. 48).

    ``F_FF = [C (I - A + B K)^-1 B]^-1`` for the discrete-time loop
    ``x(k+1) = (A - B K) x(k) + B F_FF r(k)``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    C : (m, n) array_like
        The loop must be square (``p = m``).
    K : (m, n) array_like

    Returns
    -------
    F_FF : (m, m) ndarray

    Raises
    ------
    DesignError
        If ``A - B K`` has an eigenvalue at 1 or the closed-loop DC gain is
        singular (a transmission zero at ``z = 1``).
    """
    state_matrix = as_square_matrix('A', A)
    size = state_matrix.shape[0]
    input_matrix = as_real_array('B', B, (size, None))
    inputs = input_matrix.shape[1]
    output_matrix = as_real_array('C', C, (None, size))
    if output_matrix.shape[0] != inputs:
        raise ShapeError(
            f'feedforward_gain needs as many outputs as inputs; C has {output_matrix.shape[0]} '
            f'rows and B has {inputs} columns'
        )
    gain = as_real_array('K', K, (inputs, size))
    return _feedforward_gain(state_matrix, input_matrix, output_matrix, gain)


def _feedforward_gain(A: NDArray, B: NDArray, C: NDArray, K: NDArray) -> NDArray:
    """The feedforward gain of eq. 48 from validated inputs of a square loop."""
    try:
        dc_gain = C @ np.linalg.solve(np.eye(A.shape[0]) - A + B @ K, B)
        # one SVD gives the condition number and the inverse
        left, singular_values, right = np.linalg.svd(dc_gain)
        smallest = singular_values[-1]
        condition = singular_values[0] / smallest if smallest > 0 else np.inf
        if not np.isfinite(condition) or condition > 1e12:
            raise np.linalg.LinAlgError(f'condition number {condition:.3g}')
        return (right.T / singular_values) @ left.T  # eq. 48: F_FF = [C (I - A + B K)^-1 B]^-1
    except np.linalg.LinAlgError as error:
        raise DesignError(
            'the closed-loop DC gain C (I - A + B K)^-1 B is singular, so no feedforward gain '
            f'gives unit steady-state gain: {error}'
        ) from error


def pole_distance(achieved: ArrayLike, desired: ArrayLike) -> float:
    """How far a set of poles is from the desired set, pole by pole.

    The poles are paired one to one so that the sum of the distances
    ``|achieved_i - desired_j|`` is least (``scipy.optimize.linear_sum_assignment``),
    and the largest distance of that pairing is returned. It is 0 exactly when
    the two sets agree with multiplicities, and it is what "the placed poles are
    within ``tol`` of the desired set" means in the tests and summaries.

    Parameters
    ----------
    achieved : (n,) array_like of complex
        The poles obtained, e.g. ``eig(A - B K)``.
    desired : (n,) array_like of complex
        The requested ones, in any order.

    Returns
    -------
    float

    Raises
    ------
    ShapeError
        If either is not one-dimensional, or their lengths differ.
    NonFiniteError
        If either holds NaN or Inf.
    """
    got = as_complex_array('achieved poles', achieved, (None,))
    wanted = as_complex_array('desired poles', desired, (got.shape[0],))
    if got.size == 0:
        return 0.0
    cost = np.abs(got[:, None] - wanted[None, :])
    rows, columns = scipy.optimize.linear_sum_assignment(cost)
    return float(cost[rows, columns].max())
