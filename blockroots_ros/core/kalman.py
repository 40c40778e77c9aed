"""The classic Kalman filter: steady-state gain (eq. 34-35) and Algorithm 1."""

from typing import NamedTuple, Optional

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .exceptions import DesignError, ParameterError
from .validation import as_real_array, as_square_matrix

__all__ = ['KalmanGain', 'kalman_gain', 'KalmanFilter']


class KalmanGain(NamedTuple):
    """Steady-state predictor gain and error covariance.

    Attributes
    ----------
    L : (n, p) ndarray
        ``L = A P C^T (C P C^T + R)^-1`` (eq. 34).
    P : (n, n) ndarray
        The a-priori error covariance, the fixed point of eq. 35.
    """

    L: NDArray[np.float64]
    P: NDArray[np.float64]


def _check_covariance(name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    matrix = as_square_matrix(name, value, size)
    if not np.allclose(matrix, matrix.T, atol=1e-12 * max(1.0, np.abs(matrix).max())):
        raise ParameterError(f'{name} must be symmetric')
    return 0.5 * (matrix + matrix.T)


def kalman_gain(A: ArrayLike, C: ArrayLike, Q: ArrayLike, R: ArrayLike,
                S: Optional[ArrayLike] = None) -> KalmanGain:
    """Steady-state Kalman predictor gain (eq. 34-35).

    Solves ``P = A P A^T + Q - A P C^T (C P C^T + R)^-1 C P A^T`` and returns
    ``L = A P C^T (C P C^T + R)^-1``, the gain of
    ``x(k+1) = A x(k) + B u(k) + L (y(k) - C x(k))``. With a cross-covariance
    ``S = E[w v^T]`` the terms ``A P C^T`` become ``A P C^T + S``.

    Parameters
    ----------
    A : (n, n) array_like
    C : (p, n) array_like
    Q : (n, n) array_like
        Process noise covariance ``M W M^T``.
    R : (p, p) array_like
        Measurement noise covariance ``V``, positive definite.
    S : (n, p) array_like, optional
        Cross-covariance of process and measurement noise; zero in eq. 22.

    Returns
    -------
    KalmanGain

    Raises
    ------
    DesignError
        If the Riccati equation has no stabilising solution.
    """
    state_matrix = as_square_matrix('A', A)
    size = state_matrix.shape[0]
    output_matrix = as_real_array('C', C, (None, size))
    process = _check_covariance('Q', Q, size)
    measurement = _check_covariance('R', R, output_matrix.shape[0])
    cross = None if S is None else as_real_array('S', S, (size, output_matrix.shape[0]))
    # eq. 35 is homogeneous in (Q, R, S): solve it for unit-norm R, then scale P back. L
    # does not change; the solver's pencil does, and with the robot's noise at 80 dB
    # (|R| 4e-10) it failed unscaled.
    scale = float(np.linalg.norm(measurement, 2))
    if not (np.isfinite(scale) and scale > 0):
        raise ParameterError('R must be positive definite')
    try:
        covariance = scale * scipy.linalg.solve_discrete_are(
            state_matrix.T, output_matrix.T, process / scale, measurement / scale,
            s=None if cross is None else cross / scale)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise DesignError(f'the Kalman Riccati equation (eq. 35) has no solution: {error}') \
            from error
    innovation_covariance = output_matrix @ covariance @ output_matrix.T + measurement
    correlation = state_matrix @ covariance @ output_matrix.T
    if cross is not None:
        correlation = correlation + cross
    # eq. 34: L = A P C^T (C P C^T + V)^-1
    gain = np.linalg.solve(innovation_covariance, correlation.T).T
    return KalmanGain(L=gain, P=covariance)


class KalmanFilter:
    """Time-varying Kalman predictor, Algorithm 1.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    C : (p, n) array_like
    Q : (n, n) array_like
        ``M W M^T``.
    R : (p, p) array_like
        ``V``.
    D : (p, m) array_like, optional
        Direct feedthrough, zero by default.
    x0 : (n,) array_like, optional
        Initial state estimate ``m_0``; zero by default.
    P0 : (n, n) array_like, optional
        Initial covariance; ``Q`` by default.

    Attributes
    ----------
    x : (n,) ndarray
        The predicted state ``x_hat(k | k-1)``.
    P : (n, n) ndarray
        Its error covariance.
    L : (n, p) ndarray
        The last gain ``L(k)``.
    innovation : (p,) ndarray
        The last ``y(k) - C x_hat(k) - D u(k)``.
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, Q: ArrayLike, R: ArrayLike,
                 D: Optional[ArrayLike] = None, x0: Optional[ArrayLike] = None,
                 P0: Optional[ArrayLike] = None):
        self.A = as_square_matrix('A', A)
        size = self.A.shape[0]
        self.B = as_real_array('B', B, (size, None))
        self.C = as_real_array('C', C, (None, size))
        outputs, inputs = self.C.shape[0], self.B.shape[1]
        self.D = np.zeros((outputs, inputs)) if D is None else as_real_array(
            'D', D, (outputs, inputs))
        self.Q = _check_covariance('Q', Q, size)
        self.R = _check_covariance('R', R, outputs)
        self.x = np.zeros(size) if x0 is None else as_real_array('x0', x0, (size,))
        self.P = self.Q.copy() if P0 is None else _check_covariance('P0', P0, size)
        self.L = np.zeros((size, outputs))
        self.innovation = np.zeros(outputs)

    def step(self, y: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """Process ``y(k)`` and ``u(k)``; return ``x_hat(k+1 | k)``.

        Parameters
        ----------
        y : (p,) array_like
        u : (m,) array_like
        """
        outputs, inputs = self.D.shape
        measurement = as_real_array('y', y, (outputs,))
        control = as_real_array('u', u, (inputs,))
        A, C = self.A, self.C
        innovation_covariance = C @ self.P @ C.T + self.R
        # Algorithm 1: L(k) = A P(k) C^T (C P(k) C^T + V)^-1
        self.L = np.linalg.solve(innovation_covariance, C @ self.P @ A.T).T
        self.innovation = measurement - C @ self.x - self.D @ control
        self.x = A @ self.x + self.B @ control + self.L @ self.innovation
        # P(k+1) = A P A^T + M W M^T - A P C^T (C P C^T + V)^-1 C P A^T
        covariance = A @ self.P @ A.T + self.Q - self.L @ C @ self.P @ A.T
        self.P = 0.5 * (covariance + covariance.T)
        return self.x.copy()
