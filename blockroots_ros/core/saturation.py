"""Input saturation for the closed loop: how a ``u`` beyond the limits is limited.

Three rules, chosen with ``saturation`` on the controller:

* ``'clip'`` clips each input to its limits;
* ``'scale'`` shrinks the whole vector until it fits, keeping its direction
  (:func:`scale_into_limits`);
* ``'protect_unstable'`` scales, unless the scaled input lets an unstable mode
  of the model grow in one step; then it takes the input within the limits that
  pulls the unstable modes back most (:func:`protect_unstable_modes`).

With an unstable plant and bounded inputs only a bounded set of states can be
brought back (the null controllable region; Hu and Lin, *Control Systems with
Actuator Saturation*, 2001). Clipping or scaling the linear ``u`` keeps
what the stable modes ask for as much as what the unstable ones need, and can
push an unstable mode outwards with full torque while it corrects a large stable
one; once that mode leaves the region no input brings it back.
"""

from typing import NamedTuple, Optional

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from .validation import as_real_array, as_square_matrix

__all__ = ['SATURATION_MODES', 'PROTECT_TIE_BREAK', 'UnstableModes', 'ProtectedInput',
           'scale_into_limits', 'unstable_left_basis', 'protect_unstable_modes']

#: ``saturation`` values (see the module docstring).
SATURATION_MODES = ('clip', 'scale', 'protect_unstable')
#: The weight on ``|u - u_lin|``, relative to ``|W B|``, that picks among the inputs
#: that hold the unstable modes back equally the one nearest to the linear ``u``.
PROTECT_TIE_BREAK = 1e-3


def scale_into_limits(u: ArrayLike, u_min: ArrayLike, u_max: ArrayLike
                      ) -> NDArray[np.float64]:
    """``s u`` with the largest ``s`` in [0, 1] that fits the limits containing 0.

    Parameters
    ----------
    u : (m,) array_like
    u_min, u_max : (m,) array_like
        The limits. Where a limit excludes 0 the scaled input is clipped to it
        as well.

    Returns
    -------
    limited : (m,) ndarray
    """
    values = as_real_array('u', u, (None,))
    low = as_real_array('u_min', u_min, values.shape, finite=False)
    high = as_real_array('u_max', u_max, values.shape, finite=False)
    scale = 1.0
    for value, lower, upper in zip(values, low, high):
        if value > upper and upper >= 0:
            scale = min(scale, upper / value)
        elif value < lower and lower <= 0:
            scale = min(scale, lower / value)
    return np.clip(scale * values, low, high)


def unstable_left_basis(A: ArrayLike) -> Optional[NDArray[np.float64]]:
    """A real basis of the left invariant subspace of ``A`` for ``|lambda| > 1``.

    Parameters
    ----------
    A : (n, n) array_like

    Returns
    -------
    W : (q, n) ndarray or None
        Unit rows with ``W A = M W`` for a ``(q, q)`` ``M`` whose eigenvalues are
        those of ``A`` outside the unit circle (a complex pair gives the real and
        the imaginary part of its left eigenvector); ``None`` if there are none.
    """
    matrix = as_square_matrix('A', A)
    values, left = scipy.linalg.eig(matrix, left=True, right=False)
    rows = []
    for value, vector in zip(values, left.T):
        if abs(value) <= 1:
            continue
        row = vector.conj()  # w^H A = lambda w^H
        if abs(value.imag) <= 1e-12 * abs(value):
            rows.append(row.real)
        elif value.imag > 0:  # one of each conjugate pair spans both
            rows += [row.real, row.imag]
    if not rows:
        return None
    W = np.array(rows)
    return W / np.linalg.norm(W, axis=1, keepdims=True)


class UnstableModes(NamedTuple):
    """The unstable modes ``z = W x`` of ``x(k+1) = A x + B u`` and their one-step map.

    Attributes
    ----------
    W : (q, n) ndarray
        From :func:`unstable_left_basis`.
    WA : (q, n) ndarray
    WB : (q, m) ndarray
    """

    W: NDArray
    WA: NDArray
    WB: NDArray

    @classmethod
    def of(cls, A: ArrayLike, B: ArrayLike) -> Optional['UnstableModes']:
        """The unstable modes of ``(A, B)``, or ``None`` if ``A`` is Schur stable.

        Parameters
        ----------
        A : (n, n) array_like
        B : (n, m) array_like

        Returns
        -------
        UnstableModes or None
        """
        matrix = as_square_matrix('A', A)
        inputs = as_real_array('B', B, (matrix.shape[0], None))
        W = unstable_left_basis(matrix)
        return None if W is None else cls(W, W @ matrix, W @ inputs)


class ProtectedInput(NamedTuple):
    """The result of :func:`protect_unstable_modes`.

    Attributes
    ----------
    u : (m,) ndarray
        Within the limits.
    protected : bool
        Whether the scaled input was replaced by the one that holds the
        unstable modes back.
    """

    u: NDArray
    protected: bool


def protect_unstable_modes(x: ArrayLike, u: ArrayLike, modes: UnstableModes,
                           u_min: ArrayLike, u_max: ArrayLike,
                           innovation_term: Optional[ArrayLike] = None) -> ProtectedInput:
    """``saturation='protect_unstable'``: a ``u`` within limits that keeps ``z`` from growing.

    With ``c = A x + L_o e`` (the observer's prediction of eq. 40 without the
    input; ``L_o e = 0`` if ``innovation_term`` is not given), the scaled ``u``
    (:func:`scale_into_limits`) stands if ``z(k+1) = W c + W B u`` is no longer
    than ``z(k) = W x``. Otherwise the input is the bounded least-squares
    solution of ``min |W c + W B v|^2 + rho^2 |v - u|^2`` over
    ``u_min <= v <= u_max``, with ``rho = PROTECT_TIE_BREAK |W B|``: the input
    that pulls the unstable modes back most and, among those that do so
    equally, the nearest to ``u``.

    Parameters
    ----------
    x : (n,) array_like
        The state estimate the feedback acts on.
    u : (m,) array_like
        The linear control, beyond the limits.
    modes : UnstableModes
        Of the model the gains were designed on.
    u_min, u_max : (m,) array_like
    innovation_term : (n,) array_like, optional
        ``L_o e(k)``, what the innovation of step ``k`` adds to ``x_bar(k+1)``
        (eq. 40). After a plant change the innovations are large, and leaving
        them out mispredicts ``z(k+1)`` just when the rule matters.

    Returns
    -------
    ProtectedInput
    """
    state = as_real_array('x', x, (modes.W.shape[1],))
    wanted = as_real_array('u', u, (modes.WB.shape[1],))
    low = as_real_array('u_min', u_min, wanted.shape, finite=False)
    high = as_real_array('u_max', u_max, wanted.shape, finite=False)
    scaled = scale_into_limits(wanted, low, high)
    drift = modes.WA @ state
    if innovation_term is not None:
        drift = drift + modes.W @ as_real_array('innovation_term', innovation_term,
                                                state.shape)
    if np.linalg.norm(drift + modes.WB @ scaled) <= np.linalg.norm(modes.W @ state):
        return ProtectedInput(scaled, False)
    tie_break = PROTECT_TIE_BREAK * np.linalg.norm(modes.WB) * np.eye(wanted.size)
    result = scipy.optimize.lsq_linear(  # bounded least squares, exact for 'bvls'
        np.vstack([modes.WB, tie_break]), np.concatenate([-drift, tie_break @ wanted]),
        bounds=(low, high), method='bvls')
    return ProtectedInput(np.clip(result.x, low, high), True)
