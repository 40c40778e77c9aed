"""The MIMO ARMAX model of eq. 38 and its block observable innovations form.

``A(q^-1) y(k) = B(q^-1) u(k) + D(q^-1) e(k)`` with
``A = I + A_1 q^-1 + ... + A_l q^-l``, ``B = B_1 q^-1 + ... + B_l q^-l`` and
``D = I + D_1 q^-1 + ... + D_l q^-l``; all matrices full. Coefficient arrays
have index 0 for the ``q^-1`` term (NOTES.md).
"""

from typing import NamedTuple, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import ParameterError, ShapeError
from .polynomial_filter import inverse_polynomial_filter, polynomial_filter, spectral_radius
from .validation import as_real_array, check_integer, check_sample_time, shape_text

__all__ = ['ArmaxModel', 'InnovationsForm', 'check_model_dimensions',
           'relative_parameter_error', 'theta_size']

#: A ``noise_cov`` eigenvalue down to this times the largest counts as zero (round-off).
_PSD_TOLERANCE = 1e-12


class InnovationsForm(NamedTuple):
    """Block observable innovations form (eq. 20, 37, 39).

    ``x(k+1) = A_o x(k) + B_o u(k) + L_o e(k)``, ``y(k) = C_o x(k) + e(k)``.

    Attributes
    ----------
    A_o : (l p, l p) ndarray
        Last block column ``[-A_l; ...; -A_1]``.
    B_o : (l p, m) ndarray
        ``[B_l; ...; B_1]``.
    C_o : (p, l p) ndarray
        ``[0 ... 0 I_p]``.
    L_o : (l p, p) ndarray
        ``[D_l - A_l; ...; D_1 - A_1]`` (eq. 39).
    """

    A_o: NDArray[np.float64]
    B_o: NDArray[np.float64]
    C_o: NDArray[np.float64]
    L_o: NDArray[np.float64]


def theta_size(outputs: int, inputs: int, order: int) -> int:
    """Length of ``theta`` for ``p`` outputs, ``m`` inputs and order ``l``.

    Parameters
    ----------
    outputs, inputs, order : int
        ``p``, ``m`` and ``l``.

    Returns
    -------
    int
        ``l (2 p^2 + p m)``: the entries of ``A_1 .. A_l``, ``B_1 .. B_l`` and
        ``D_1 .. D_l`` (eq. 42).
    """
    for name, value in (('outputs', outputs), ('inputs', inputs), ('order', order)):
        check_integer(name, value, 'a positive integer', 1)
    return order * (2 * outputs * outputs + outputs * inputs)


def relative_parameter_error(theta: ArrayLike, theta_hat: ArrayLike) -> float:
    """``xi = |theta - theta_hat|^2 / |theta|^2``, the paper's convergence measure.

    Parameters
    ----------
    theta : (d,) array_like
        The true parameters (:attr:`ArmaxModel.theta`), not all zero.
    theta_hat : (d,) array_like
        The estimate.

    Returns
    -------
    float

    Raises
    ------
    ShapeError
        If the two do not have the same shape.
    NonFiniteError
        If ``theta`` holds NaN or Inf (an estimate that does gives ``inf`` or NaN).
    ParameterError
        If ``theta`` is all zero (``xi`` is undefined).
    """
    reference = as_real_array('theta', theta)
    # an estimate that has blown up gives xi = inf or NaN, which says so
    estimate = as_real_array('theta_hat', theta_hat, reference.shape, finite=False)
    scale = float(np.sum(reference ** 2))
    if scale == 0.0:
        raise ParameterError('theta is all zero, so xi = |theta - theta_hat|^2 / |theta|^2 '
                             'is undefined')
    return float(np.sum((reference - estimate) ** 2) / scale)


class ArmaxModel:
    """MIMO ARMAX model ``A(q^-1) y = B(q^-1) u + D(q^-1) e`` (eq. 38).

    Parameters
    ----------
    A : (l, p, p) array_like
        ``A_1 .. A_l``.
    B : (l, p, m) array_like
        ``B_1 .. B_l``.
    D : (l, p, p) array_like
        ``D_1 .. D_l``.
    noise_cov : (p, p) array_like, optional
        Covariance of the innovations ``e``; ``None`` when unknown.
    dt : float
        Sample time in seconds.
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, D: ArrayLike,
                 noise_cov: Optional[ArrayLike] = None, dt: float = 1.0):
        a_stack = as_real_array('A', A)
        if a_stack.ndim != 3 or a_stack.shape[1] != a_stack.shape[2] or a_stack.shape[0] < 1:
            raise ShapeError(f'A must have shape (l, p, p), got {shape_text(a_stack.shape)}')
        order, outputs, _ = a_stack.shape
        b_stack = as_real_array('B', B, (order, outputs, None))
        d_stack = as_real_array('D', D, (order, outputs, outputs))
        covariance = None
        if noise_cov is not None:
            covariance = as_real_array('noise_cov', noise_cov, (outputs, outputs))
            if not np.allclose(covariance, covariance.T):
                raise ParameterError('noise_cov must be symmetric positive semi-definite')
            eigenvalues = np.linalg.eigvalsh(covariance)
            # round-off leaves a singular covariance (a residual E' E / N of nearly
            # collinear outputs) an eigenvalue of about -eps times the largest
            if eigenvalues.min() < -_PSD_TOLERANCE * max(np.abs(eigenvalues).max(), 1e-300):
                raise ParameterError(f'noise_cov must be symmetric positive semi-definite; its '
                                     f'smallest eigenvalue is {eigenvalues.min():.3g}')
        self._set(a_stack, b_stack, d_stack, covariance, check_sample_time(dt))

    def _set(self, A, B, D, noise_cov, dt):
        self.A, self.B, self.D = A, B, D
        self.noise_cov = noise_cov
        self.dt = dt

    @classmethod
    def _trusted(cls, A, B, D, noise_cov=None, dt=1.0) -> 'ArmaxModel':
        """Build without validation, for estimators that already hold checked arrays."""
        model = cls.__new__(cls)
        model._set(A, B, D, noise_cov, dt)
        return model

    @property
    def order(self) -> int:
        """``l``."""
        return self.A.shape[0]

    @property
    def outputs(self) -> int:
        """``p``."""
        return self.A.shape[1]

    @property
    def inputs(self) -> int:
        """``m``."""
        return self.B.shape[2]

    @property
    def theta(self) -> NDArray[np.float64]:
        """Parameters in eq. 42's order: ``[col(A_1^T) .. col(A_l^T), B..., D...]``.

        ``col(A_i^T)`` stacks the rows of ``A_i``, so ``theta`` is
        ``[A.ravel(), B.ravel(), D.ravel()]``.
        """
        return np.concatenate([self.A.ravel(), self.B.ravel(), self.D.ravel()])

    @classmethod
    def from_theta(cls, theta: ArrayLike, outputs: int, inputs: int, order: int,
                   noise_cov: Optional[ArrayLike] = None, dt: float = 1.0) -> 'ArmaxModel':
        """Inverse of :attr:`theta`.

        Parameters
        ----------
        theta : (d,) array_like
            ``d = l (2 p^2 + p m)`` entries in eq. 42's order (:func:`theta_size`).
        outputs, inputs, order : int
            ``p``, ``m`` and ``l``.
        noise_cov : (p, p) array_like, optional
        dt : float
            Seconds.

        Returns
        -------
        ArmaxModel
        """
        vector = as_real_array('theta', theta, (theta_size(outputs, inputs, order),))
        a_end = order * outputs * outputs
        b_end = a_end + order * outputs * inputs
        stacks = (vector[:a_end].reshape(order, outputs, outputs),
                  vector[a_end:b_end].reshape(order, outputs, inputs),
                  vector[b_end:].reshape(order, outputs, outputs))
        if noise_cov is None and np.isfinite(dt) and dt > 0:
            return cls._trusted(*stacks, None, float(dt))  # theta is checked; once is enough
        return cls(*stacks, noise_cov, dt)

    def _check_data(self, name: str, data: ArrayLike, width: int) -> NDArray:
        array = as_real_array(name, data)
        if array.ndim == 1 and width == 1:
            array = array[:, None]
        if array.ndim != 2 or array.shape[1] != width:
            raise ShapeError(f'{name} must have shape (N, {width}), got {shape_text(array.shape)}')
        return array

    def simulate(self, u: ArrayLike, e: ArrayLike) -> NDArray[np.float64]:
        """Output ``y = A^-1 (B u + D e)`` from zero initial conditions.

        Parameters
        ----------
        u : (N, m) array_like
        e : (N, p) array_like
            Innovations.

        Returns
        -------
        y : (N, p) ndarray
        """
        inputs = self._check_data('u', u, self.inputs)
        noise = self._check_data('e', e, self.outputs)
        if noise.shape[0] != inputs.shape[0]:
            raise ShapeError(f'u and e must have the same length, got {inputs.shape[0]} '
                             f'and {noise.shape[0]}')
        driven = polynomial_filter(self.B, inputs, monic=False) + polynomial_filter(self.D, noise)
        return inverse_polynomial_filter(self.A, driven)

    def residuals(self, y: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """One-step prediction errors ``e = D^-1 (A y - B u)`` (Algorithm 2, step 1).

        Parameters
        ----------
        y : (N, p) array_like
        u : (N, m) array_like

        Returns
        -------
        e : (N, p) ndarray
            From zero initial conditions.
        """
        outputs = self._check_data('y', y, self.outputs)
        inputs = self._check_data('u', u, self.inputs)
        if outputs.shape[0] != inputs.shape[0]:
            raise ShapeError(f'y and u must have the same length, got {outputs.shape[0]} '
                             f'and {inputs.shape[0]}')
        return _residuals(self.A, self.B, self.D, outputs, inputs)

    def predict(self, y: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """One-step-ahead predictions ``y_hat(k | k-1) = y(k) - e(k)``.

        Parameters
        ----------
        y : (N, p) array_like
        u : (N, m) array_like

        Returns
        -------
        (N, p) ndarray
            From zero initial conditions (:meth:`residuals`).
        """
        outputs = self._check_data('y', y, self.outputs)
        return outputs - self.residuals(outputs, u)

    def innovations_form(self) -> InnovationsForm:
        """``(A_o, B_o, C_o, L_o)`` of the block observable innovations form (eq. 20, 39)."""
        order, outputs = self.order, self.outputs
        size = order * outputs
        A_o = np.zeros((size, size))
        A_o[outputs:, :-outputs] = np.eye(size - outputs)
        A_o[:, -outputs:] = -np.concatenate(list(self.A[::-1]), axis=0)
        B_o = np.concatenate(list(self.B[::-1]), axis=0)
        C_o = np.zeros((outputs, size))
        C_o[:, -outputs:] = np.eye(outputs)
        L_o = np.concatenate(list((self.D - self.A)[::-1]), axis=0)  # eq. 39: L_oi = D_i - A_i
        return InnovationsForm(A_o, B_o, C_o, L_o)

    def is_stable(self) -> bool:
        """Whether ``det A(q^-1)`` has all its roots inside the unit circle (in ``q``)."""
        return spectral_radius(self.A) < 1.0

    def is_minimum_phase(self) -> bool:
        """Whether ``D`` is inversely stable, so that the predictor is stable (eq. 38)."""
        return spectral_radius(self.D) < 1.0

    def __repr__(self) -> str:
        return (f'ArmaxModel(p={self.outputs}, m={self.inputs}, l={self.order}, '
                f'dt={self.dt:g})')


def _residuals(A: NDArray, B: NDArray, D: NDArray, y: NDArray, u: NDArray) -> NDArray:
    # eq. 41: D(q^-1) e(k) = A(q^-1) y(k) - B(q^-1) u(k)
    return inverse_polynomial_filter(
        D, polynomial_filter(A, y) - polynomial_filter(B, u, monic=False))


def check_model_dimensions(name: str, model: 'ArmaxModel', p: int, m: int,
                           order: int) -> 'ArmaxModel':
    """Return ``model`` if it has ``p`` outputs, ``m`` inputs and order ``l``.

    Parameters
    ----------
    name : str
        What the model is, for the message (``'initial'``, ``'model'``).
    model : ArmaxModel
    p, m, order : int

    Returns
    -------
    ArmaxModel
        ``model`` itself.

    Raises
    ------
    ShapeError
        Naming ``name``, the dimensions wanted and the model's.
    """
    if (model.outputs, model.inputs, model.order) != (p, m, order):
        raise ShapeError(f'{name} must have p = {p}, m = {m}, l = {order}, got p = '
                         f'{model.outputs}, m = {model.inputs}, l = {model.order}')
    return model
