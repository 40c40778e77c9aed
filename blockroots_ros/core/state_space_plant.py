"""The stochastic state-space plant that every simulator of the package is (no ROS).

``x(k+1) = A x(k) + B u(k) + G eps(k)``, ``y(k) = C x(k) + H eps(k)``,
``eps ~ N(0, I)``, whose matrices may switch at scheduled steps
(:class:`PlantSwitch`). Its "true" model for identification is its own
innovations-form ARMAX (:func:`innovations_armax`): the block observable form
of ``(A, B, C)`` with ``D_i = L_oi + A_i`` from the steady-state Kalman gain of
its noise model (eq. 39). :func:`noise_for_snr` sizes ``G`` and ``H`` for a
signal-to-noise ratio, :func:`zero_order_hold` samples a continuous-time model.
The example plants are in :mod:`~blockroots_ros.core.plants`.
"""

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel
from .canonical_forms import block_observable_form, observable_form_coefficients
from .exceptions import DivergedError, ParameterError, ShapeError
from .kalman import kalman_gain
from .validation import (as_real_array, as_square_matrix, check_integer, check_number,
                         check_sample_time, check_snr)

__all__ = ['PlantSwitch', 'StateSpacePlant', 'check_seed',
           'innovations_armax', 'noise_for_snr', 'zero_order_hold']


@dataclass
class PlantSwitch:
    """At ``step`` the plant's matrices become ``A``, ``B``, ``C`` and ``G`` (``None`` keeps one).

    ``G`` is the process noise input (an ARMAX plant's changes with its ``D``); the
    measurement noise ``H`` stays. ``label`` names the new regime in reports
    ("unstable", ...).
    """

    step: int
    A: Optional[NDArray] = None
    B: Optional[NDArray] = None
    C: Optional[NDArray] = None
    label: str = ''
    G: Optional[NDArray] = None


@dataclass
class _Regime:
    A: NDArray
    B: NDArray
    C: NDArray
    label: str
    G: NDArray
    model: Optional[ArmaxModel] = field(default=None)


class StateSpacePlant:
    """Discrete-time stochastic plant with an optional schedule of switches.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    C : (p, n) array_like
    G : (n, q) array_like
        Process noise input, ``w = G eps``.
    H : (p, q) array_like
        Measurement noise, ``v = H eps``; ``H H^T`` must be positive definite.
    dt : float
        Sample time, s.
    seed : int
        Seed of the noise generator; the plant is deterministic given it.
    schedule : sequence of PlantSwitch
    name : str
    order : int, optional
        ``l`` of its innovations ARMAX; ``n / p`` by default.
    input_names, output_names : sequence of str, optional
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, G: ArrayLike, H: ArrayLike,
                 dt: float, seed: int = 0, schedule: Sequence[PlantSwitch] = (),
                 name: str = 'plant', input_names: Optional[Sequence[str]] = None,
                 output_names: Optional[Sequence[str]] = None):
        state = as_square_matrix('A', A)
        size = state.shape[0]
        inputs = as_real_array('B', B, (size, None))
        outputs = as_real_array('C', C, (None, size))
        process_input = as_real_array('G', G, (size, None))
        self.H = as_real_array('H', H, (outputs.shape[0], process_input.shape[1]))
        if np.linalg.eigvalsh(self.H @ self.H.T).min() <= 0:
            raise ParameterError('the measurement noise covariance H H^T must be positive '
                                 'definite')
        self.dt = check_sample_time(dt)
        self.name = name
        self.n, self.m, self.p = size, inputs.shape[1], outputs.shape[0]
        if size % self.p:
            raise ShapeError(f'the plant has n = {size} states and p = {self.p} outputs; its '
                             'innovations ARMAX needs n to be a multiple of p')
        self.order = size // self.p
        self.input_names = list(input_names or [f'u{i + 1}' for i in range(self.m)])
        self.output_names = list(output_names or [f'y{i + 1}' for i in range(self.p)])
        self._regimes = [_Regime(state, inputs, outputs, 'nominal', process_input)]
        self._switch_steps: List[int] = []
        for switch in sorted(schedule, key=lambda item: item.step):
            self._add_switch(switch)
        self.seed = check_seed(seed)
        self.reset()

    def _add_switch(self, switch: PlantSwitch) -> None:
        if switch.step < 1 or (self._switch_steps and switch.step <= self._switch_steps[-1]):
            raise ParameterError(f'switch steps must be positive and increasing, '
                                 f'got {switch.step}')
        last = self._regimes[-1]
        A = last.A if switch.A is None else as_square_matrix('schedule A', switch.A, self.n)
        B = last.B if switch.B is None else as_real_array('schedule B', switch.B,
                                                            (self.n, self.m))
        C = last.C if switch.C is None else as_real_array('schedule C', switch.C,
                                                            (self.p, self.n))
        G = last.G if switch.G is None else as_real_array('schedule G', switch.G,
                                                            last.G.shape)
        self._regimes.append(_Regime(A, B, C, switch.label or f'switch at {switch.step}', G))
        self._switch_steps.append(int(switch.step))

    # ---------------------------------------------------------------- running
    def reset(self, seed: Optional[int] = None) -> None:
        """Back to ``k = 0``, ``x = 0``, with the noise generator reseeded.

        Parameters
        ----------
        seed : int, optional
            A new seed; the plant's own by default.
        """
        if seed is not None:
            self.seed = check_seed(seed)
        self._rng = np.random.default_rng(self.seed)
        self.k = 0
        self.x = np.zeros(self.n)
        self._noise = self._rng.standard_normal(self.G.shape[1])

    @property
    def regime(self) -> _Regime:
        """The matrices in force at the current step."""
        index = int(np.searchsorted(self._switch_steps, self.k, side='right'))
        return self._regimes[index]

    @property
    def A(self) -> NDArray:
        """Current ``A``."""
        return self.regime.A

    @property
    def B(self) -> NDArray:
        """Current ``B``."""
        return self.regime.B

    @property
    def C(self) -> NDArray:
        """Current ``C``."""
        return self.regime.C

    @property
    def G(self) -> NDArray:
        """Current process noise input ``G``."""
        return self.regime.G

    def output(self) -> NDArray[np.float64]:
        """``y(k) = C x(k) + H eps(k)``; the same value until :meth:`step`."""
        return self.regime.C @ self.x + self.H @ self._noise

    def step(self, u: ArrayLike) -> None:
        """Apply ``u(k)`` and advance to ``k + 1``.

        Parameters
        ----------
        u : (m,) array_like
            Finite.

        Raises
        ------
        ShapeError, NonFiniteError
            For another shape or NaN/Inf; the plant does not step.
        DivergedError
            If the new state overflows (a loop that diverged); the plant does not step.
        """
        control = as_real_array('u', u, (self.m,))
        regime = self.regime
        with np.errstate(over='ignore', invalid='ignore'):
            state = regime.A @ self.x + regime.B @ control + regime.G @ self._noise
        if not np.all(np.isfinite(state)):
            raise DivergedError(f'{self.name}: the state overflowed at step {self.k} '
                                f'(|x| was {np.abs(self.x).max():.3g}): the loop diverged')
        self.x = state
        self._noise = self._rng.standard_normal(self.G.shape[1])
        self.k += 1

    def run(self, u: ArrayLike) -> NDArray[np.float64]:
        """Drive the plant open loop with ``u``; return ``y``, shape (N, p).

        ``y[k]`` is read before ``u[k]`` is applied, the pairing of
        :func:`fit_armax`.

        Parameters
        ----------
        u : (N, m) array_like
        """
        inputs = np.asarray(u, dtype=np.float64)
        if inputs.ndim != 2 or inputs.shape[1] != self.m:
            raise ShapeError(f'u must have shape (N, {self.m}), got {inputs.shape}')
        y = np.empty((inputs.shape[0], self.p))
        for k, control in enumerate(inputs):
            y[k] = self.output()
            self.step(control)
        return y

    # ---------------------------------------------------------------- models
    @property
    def noise_covariances(self) -> Tuple[NDArray, NDArray, NDArray]:
        """``(Q, R, S) = (G G^T, H H^T, G H^T)`` of the current regime."""
        return _covariances(self.regime.G, self.H)

    def innovations_model(self, step: Optional[int] = None) -> ArmaxModel:
        """The true innovations-form ARMAX of the regime at ``step`` (now by default).

        ``A_i, B_i`` come from the block observable form of ``(A, B, C)``
        (eq. 20-21), ``D_i = L_oi + A_i`` with ``L_o = T_o^-1 L`` and ``L`` the
        steady-state Kalman predictor gain of the noise model (eq. 34, 39).

        Parameters
        ----------
        step : int, optional
            A sample index; the regime in force then (after the switches up to it).

        Returns
        -------
        ArmaxModel
            With ``noise_cov`` the innovations covariance and the plant's ``dt``.
        """
        k = self.k if step is None else step
        regime = self._regimes[int(np.searchsorted(self._switch_steps, k, side='right'))]
        if regime.model is None:
            regime.model = innovations_armax(regime.A, regime.B, regime.C,
                                             *_covariances(regime.G, self.H), self.dt)
        return regime.model

    def switch_steps(self) -> List[int]:
        """Steps at which the plant switches."""
        return list(self._switch_steps)

    def regime_labels(self) -> List[str]:
        """Labels of the regimes, nominal first."""
        return [regime.label for regime in self._regimes]

    def set_noise_scale(self, factor: float) -> None:
        """Multiply ``G`` and ``H`` by ``factor`` (changes every SNR by ``-20 log10 factor``).

        Parameters
        ----------
        factor : float
            Positive.
        """
        if not factor > 0:
            raise ParameterError(f'factor must be positive, got {factor!r}')
        self.H = self.H * factor
        for regime in self._regimes:
            regime.G = regime.G * factor
            regime.model = None


def _covariances(G: NDArray, H: NDArray):
    """``(Q, R, S) = (G G^T, H H^T, G H^T)``."""
    return G @ G.T, H @ H.T, G @ H.T


def innovations_armax(A: NDArray, B: NDArray, C: NDArray, Q: NDArray, R: NDArray, S: NDArray,
                      dt: float) -> ArmaxModel:
    """The innovations-form ARMAX of ``(A, B, C)`` with noise covariances ``Q, R, S``.

    ``A_i, B_i`` come from the block observable form of ``(A, B, C)`` (eq. 20-21),
    ``D_i = L_oi + A_i`` with ``L_o = T_o^-1 L`` and ``L`` the steady-state Kalman
    predictor gain of the noise model (eq. 34, 39).

    Parameters
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    C : (p, n) ndarray
        ``n`` a multiple of ``p``, ``(A, C)`` block observable.
    Q : (n, n) ndarray
        Process noise covariance ``G G^T``.
    R : (p, p) ndarray
        Measurement noise covariance ``H H^T``, positive definite.
    S : (n, p) ndarray
        Their cross covariance ``G H^T``.
    dt : float
        Sample time of the model, s.

    Returns
    -------
    ArmaxModel
        Of order ``n / p``, with ``noise_cov`` the innovations covariance
        ``C P C^T + R``.
    """
    C = as_real_array('C', C, (None, None))  # kalman_gain checks the rest against it
    outputs = C.shape[0]
    gain = kalman_gain(A, C, Q, R, S)
    form = block_observable_form(A, B, C)
    a_coefficients = observable_form_coefficients(form.A, outputs)
    degree = a_coefficients.shape[0]
    b_coefficients = form.B.reshape(degree, outputs, -1)[::-1]
    observable_gain = np.linalg.solve(form.T, gain.L).reshape(degree, outputs, outputs)[::-1]
    d_coefficients = observable_gain + a_coefficients  # eq. 39: L_oi = D_i - A_i
    innovation_covariance = C @ gain.P @ C.T + R
    return ArmaxModel(a_coefficients, b_coefficients, d_coefficients,
                      noise_cov=0.5 * (innovation_covariance + innovation_covariance.T), dt=dt)


# -------------------------------------------------------------------- noise sizing

def _output_variance(A: NDArray, B: NDArray, C: NDArray) -> NDArray:
    """Per-output variance of ``y`` for unit white noise on every column of ``B``."""
    gramian = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
    return np.diag(C @ gramian @ C.T)


def noise_for_snr(A: NDArray, B: NDArray, C: NDArray, snr_db: float, process_fraction: float
                  ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``G, H`` giving ``snr_db`` on every output against a unit-variance white input.

    A share ``process_fraction`` of each output's noise variance (at most) comes
    from process noise entering with the input (``G = sigma_w B``), the rest from
    measurement noise.

    Parameters
    ----------
    A : (n, n) ndarray
        Stable.
    B : (n, m) ndarray
    C : (p, n) ndarray
    snr_db : float
        Signal-to-noise ratio per output, dB.
    process_fraction : float
        In ``[0, 1]``.

    Returns
    -------
    G : (n, m + p) ndarray
    H : (p, m + p) ndarray
        The noise inputs of :class:`StateSpacePlant`, for ``eps ~ N(0, I)``.

    Raises
    ------
    ParameterError
        For an unstable ``A`` (its output variance is not finite).
    """
    snr_db = check_snr(snr_db)
    process_fraction = check_number('process_fraction', process_fraction,
                                    'a number in [0, 1]', lambda number: 0.0 <= number <= 1.0)
    if np.abs(np.linalg.eigvals(A)).max() >= 1.0:
        raise ParameterError('noise is sized on a stable nominal plant; A is unstable')
    # the signal (unit white inputs) and the process noise both enter through B
    response = _output_variance(A, B, C)
    target = response / 10.0 ** (snr_db / 10.0)
    sigma_w2 = process_fraction * float(np.min(target / response))
    measurement = target - sigma_w2 * response
    m, p = B.shape[1], C.shape[0]
    G = np.hstack([np.sqrt(sigma_w2) * B, np.zeros((A.shape[0], p))])
    H = np.hstack([np.zeros((p, m)), np.diag(np.sqrt(measurement))])
    return G, H


def zero_order_hold(A: ArrayLike, B: ArrayLike, dt: float
                    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-order-hold discretisation ``(e^(A T), int_0^T e^(A s) ds B)``.

    Parameters
    ----------
    A : (n, n) array_like
        Continuous-time state matrix.
    B : (n, m) array_like
        Continuous-time input matrix.
    dt : float
        The sample time ``T``, seconds.

    Returns
    -------
    A_d : (n, n) ndarray
    B_d : (n, m) ndarray
        From one block matrix exponential, as :func:`scipy.signal.cont2discrete`
        with ``method='zoh'``.
    """
    state = as_square_matrix('A', A)
    inputs = as_real_array('B', B, (state.shape[0], None))
    dt = check_sample_time(dt)
    size, width = inputs.shape
    augmented = np.zeros((size + width, size + width))
    augmented[:size, :size] = state * dt
    augmented[:size, size:] = inputs * dt
    exponential = scipy.linalg.expm(augmented)
    return exponential[:size, :size], exponential[:size, size:]


def check_seed(seed: object) -> int:
    """Return ``seed`` as an int if it is a non-negative integer.

    Every plant is seeded: ``None`` would draw fresh entropy, and a run could not
    be repeated.

    Parameters
    ----------
    seed : object

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        ``"seed must be a non-negative integer (every plant is seeded), got <seed>"``.
    """
    return check_integer('seed', seed, 'a non-negative integer (every plant is seeded)', 0)
