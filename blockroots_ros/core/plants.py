"""Seeded, deterministic plant simulators (no ROS).

Every plant is the stochastic state-space system

``x(k+1) = A x(k) + B u(k) + G eps(k)``, ``y(k) = C x(k) + H eps(k)``,

``eps ~ N(0, I)``, whose matrices may switch at scheduled steps. Its "true"
model for identification is its own innovations-form ARMAX: the block
observable form of ``(A, B, C)`` with ``D_i = L_oi + A_i`` from the
steady-state Kalman gain of its noise model (eq. 39), see
:meth:`StateSpacePlant.innovations_model`.

Plants:

* :func:`two_link_robot` -- Example 3's transfer matrix ``N(z) / Delta(z)``,
  T = 0.05 s (Hendricks, Jannerup and Sorensen, 2008), realised with 4 states,
  plus the uncertainty ``delta H`` (4 % of ``H`` by default).
* :func:`jet` -- Example 1's continuous model (Stevens and Lewis, 2003), sampled
  by zero-order hold.
* :func:`armax_example` -- Example 2's ARMAX process.
* :func:`~blockroots_ros.core.plant_files.plant_from_config` /
  :func:`~blockroots_ros.core.plant_files.load_plant_file` -- a user's plant from
  a dictionary or YAML file, as ``A, B, C`` or as ARMAX coefficients
  (:mod:`~blockroots_ros.core.plant_files`).
"""

from dataclasses import dataclass, field
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel
from .canonical_forms import block_observable_form, observable_form_coefficients
from .exceptions import ParameterError, ShapeError
from .kalman import kalman_gain
from .paper_examples import example1_jet, example2_armax, example3_robot
from .realization import frequency_response, hinf_norm, ho_kalman, markov_parameters
from .validation import as_real_array, as_square_matrix

__all__ = [
    'PlantSwitch',
    'StateSpacePlant',
    'PLANT_NAMES',
    'make_plant',
    'two_link_robot',
    'jet',
    'armax_example',
    'robot_variant',
    'zero_order_hold',
]

PLANT_NAMES = ('two_link_robot', 'jet', 'armax_example', 'two_link_arm')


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
        if not (np.isfinite(dt) and dt > 0):
            raise ParameterError(f'dt must be a positive number of seconds, got {dt!r}')
        self.dt = float(dt)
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
        self.seed = seed
        self.reset(seed)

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
            self.seed = seed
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
        """
        control = as_real_array('u', u, (self.m,))
        regime = self.regime
        self.x = regime.A @ self.x + regime.B @ control + regime.G @ self._noise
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
            regime.model = _innovations_model(regime.A, regime.B, regime.C,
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


def _innovations_model(A, B, C, Q, R, S, dt) -> ArmaxModel:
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


def _noise_for_snr(A, B, C, snr_db: float, process_fraction: float):
    """``G, H`` giving ``snr_db`` on every output against a unit-variance white input.

    A share ``process_fraction`` of each output's noise variance (at most) comes
    from process noise entering with the input (``G = sigma_w B``), the rest from
    measurement noise.
    """
    if spectral_radius_matrix(A) >= 1.0:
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


def spectral_radius_matrix(A: NDArray) -> float:
    """Largest eigenvalue modulus of a square matrix."""
    return float(np.abs(np.linalg.eigvals(A)).max())


# -------------------------------------------------------------------- the plants

def _robot_nominal():
    robot = example3_robot()
    markov = markov_parameters(robot.N, robot.delta, 200)
    realization = ho_kalman(markov, 4)
    return block_observable_form(realization.A, realization.B, realization.C)


def _scaled_perturbation(A, B, C, direction, relative: float):
    """Perturb the ARMAX coefficients along ``direction`` so that |dH|_inf = relative |H|_inf."""
    outputs = C.shape[0]
    degree = A.shape[0] // outputs
    nominal = frequency_response(A, B, C)
    reference = hinf_norm(nominal)
    a_coefficients = observable_form_coefficients(A, outputs)
    b_coefficients = B.reshape(degree, outputs, -1)[::-1]
    da, db = direction

    def build(scale):
        stack_a = a_coefficients * (1 + scale * da)
        stack_b = b_coefficients * (1 + scale * db)
        from .canonical_forms import observable_realization
        return observable_realization(stack_a, stack_b)

    def error(scale):
        form = build(scale)
        return hinf_norm(frequency_response(form.A, form.B, form.C) - nominal) / reference

    low, high = 0.0, 1.0
    while error(high) < relative and high < 1e3:
        high *= 2.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        if error(middle) < relative:
            low = middle
        else:
            high = middle
    form = build(low)
    return form.A, form.B, form.C


def two_link_robot(seed: int = 0, snr_db: float = 30.0, uncertainty: float = 0.04,
                   process_fraction: float = 0.5,
                   schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """Example 3's two-link robot, linearised at theta1 = 45 deg, theta2 = 30 deg, T = 0.05 s.

    The printed ``H(z) = (N_1 z^3 + ... + N_4) / Delta(z)`` has, with its
    4-decimal coefficients, McMillan degree 8 (every root of ``Delta`` twice).
    It is realised with 4 states by Ho-Kalman on 200 Markov parameters, which
    keeps it within 0.9 % of ``H`` in the H-infinity norm, and put in block
    observable form. The uncertainty ``delta H`` then scales the ARMAX
    coefficients by ``1 + s d`` along a seeded random direction ``d``, with
    ``s`` chosen so that ``|delta H|_inf = uncertainty |H|_inf``.

    Inputs are the joint torques, outputs the two joint-angle deviations.

    Parameters
    ----------
    seed : int
        Seeds both the uncertainty and the noise.
    snr_db : float
        Per output, against a unit-variance white torque on both joints.
    uncertainty : float
        ``|delta H|_inf / |H|_inf``; 0 for the nominal model.
    process_fraction : float
        Share of the noise variance from torque disturbances (the rest is
        measurement noise).
    schedule : sequence of PlantSwitch or str
        Switches; the strings ``'unstable@K'`` and ``'nonminimum_phase@K'``
        switch to :func:`robot_variant` at step ``K``.
    """
    if not 0.0 <= uncertainty < 0.5:
        raise ParameterError(f'uncertainty must lie in [0, 0.5), got {uncertainty!r}')
    nominal = _robot_nominal()
    A, B, C = nominal.A, nominal.B, nominal.C
    rng = np.random.default_rng(seed)
    direction = (rng.uniform(-1, 1, size=(2, 2, 2)), rng.uniform(-1, 1, size=(2, 2, 2)))
    if uncertainty > 0:
        A, B, C = _scaled_perturbation(A, B, C, direction, uncertainty)
    G, H = _noise_for_snr(A, B, C, snr_db, process_fraction)
    switches = [_parse_switch(item, A, B, C) for item in schedule]
    return StateSpacePlant(A, B, C, G, H, dt=0.05, seed=seed, schedule=switches,
                           name='two_link_robot', input_names=['tau1', 'tau2'],
                           output_names=['theta1', 'theta2'])


def robot_variant(A: NDArray, B: NDArray, C: NDArray, kind: str
                  ) -> Tuple[NDArray, NDArray, NDArray]:
    """An unstable or a non-minimum-phase variant of a block observable 2x2 plant.

    ``'unstable'`` moves the dominant (largest-modulus) pole pair radially to
    modulus 1.03. On the robot that also makes the DC gain nearly singular:
    holding the Fig. 5 references then needs about 36 N m, beyond its 20 N m
    limits. ``'unstable_real'`` moves the largest real pole to 1.02 instead (on
    the robot 0.876, a mode that turns unstable at +0.4 /s; the references need
    0.3 N m). ``'nonminimum_phase'`` moves the largest transmission zero, an
    eigenvalue of ``-B_1^-1 B_2``, to 1.3 by changing ``B_2``; a complex pair of
    zeros ``z, conj(z)`` becomes the real zeros ``{1.3, |z|}``.

    Parameters
    ----------
    A : (n, n) ndarray
        The plant in block observable form (``n = 2 l``).
    B : (n, 2) ndarray
    C : (2, n) ndarray
    kind : {'unstable', 'unstable_real', 'nonminimum_phase'}

    Returns
    -------
    A, B, C : ndarray
        The variant, of the same shapes: ``A`` changed for the unstable kinds,
        ``B`` for ``'nonminimum_phase'``.

    Raises
    ------
    ParameterError
        For another ``kind``, or ``'unstable_real'`` on a plant without a real pole.
    """
    if kind in ('unstable', 'unstable_real'):
        values, vectors = np.linalg.eig(A)
        moved = values.copy()
        if kind == 'unstable_real':
            real = np.flatnonzero(np.abs(values.imag) <= 1e-12 * max(1.0, np.abs(values).max()))
            if real.size == 0:
                raise ParameterError("variant 'unstable_real' needs a plant with a real pole")
            moved[real[np.argmax(values[real].real)]] = 1.02
        else:
            order = np.argsort(-np.abs(values))
            for index in order[:2] if abs(values[order[0]].imag) > 0 else order[:1]:
                moved[index] = values[index] / abs(values[index]) * 1.03
        return (vectors @ np.diag(moved) @ np.linalg.inv(vectors)).real, B, C
    if kind == 'nonminimum_phase':
        outputs = C.shape[0]
        degree = A.shape[0] // outputs
        blocks = B.reshape(degree, outputs, -1)[::-1]  # B_1, B_2
        zero_matrix = -np.linalg.solve(blocks[0], blocks[1])
        values, vectors = np.linalg.eig(zero_matrix)
        target = int(np.argmax(np.abs(values)))
        if abs(values[target].imag) > 0:
            # a complex pair becomes the real zeros {1.3, |z|}, in the pair's real basis
            basis = np.column_stack([vectors[:, target].real, vectors[:, target].imag])
            moved = basis @ np.diag([1.3, abs(values[target])]) @ np.linalg.inv(basis)
        else:
            shifted = values.real.copy()
            shifted[target] = 1.3
            moved = (vectors @ np.diag(shifted) @ np.linalg.inv(vectors)).real
        new_second = -blocks[0] @ moved
        new_blocks = np.array([blocks[0], new_second])
        return A, np.concatenate(list(new_blocks[::-1]), axis=0), C
    raise ParameterError("variant must be 'unstable', 'unstable_real' or 'nonminimum_phase', got "
                         f'{kind!r}')


def _parse_switch(item, A, B, C) -> PlantSwitch:
    if isinstance(item, PlantSwitch):
        return item
    if isinstance(item, str) and '@' in item:
        kind, _, step = item.partition('@')
        variant = robot_variant(A, B, C, kind.strip())
        return PlantSwitch(int(step), *variant, label=kind.strip())
    if isinstance(item, Mapping):
        step = _checked_switch_step(item)
        if 'variant' in item:
            variant = robot_variant(A, B, C, str(item['variant']))
            return PlantSwitch(step, *variant, label=str(item['variant']))
        return PlantSwitch(step, item.get('A'), item.get('B'), item.get('C'),
                           str(item.get('label', '')))
    raise ParameterError(f'cannot read schedule entry {item!r}')


#: The keys of a schedule entry in a plant file (an ARMAX plant's also takes ``D``).
_SWITCH_KEYS = frozenset({'step', 'A', 'B', 'C', 'label', 'variant'})


def _checked_switch_step(item: Mapping, keys: frozenset = _SWITCH_KEYS) -> int:
    """The ``step`` of a schedule entry, which must have only ``keys``."""
    unknown = set(item) - keys
    if unknown:
        raise ParameterError(f'schedule entry {dict(item)!r}: unknown key(s) '
                             f'{", ".join(sorted(map(str, unknown)))}; an entry takes '
                             f'{", ".join(sorted(keys))}')
    step = item.get('step')
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)):
        raise ParameterError(f'schedule entry {dict(item)!r}: step must be an integer sample '
                             f'index, got {step!r}')
    return int(step)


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
    size, width = inputs.shape
    augmented = np.zeros((size + width, size + width))
    augmented[:size, :size] = state * dt
    augmented[:size, size:] = inputs * dt
    exponential = scipy.linalg.expm(augmented)
    return exponential[:size, :size], exponential[:size, size:]


def jet(seed: int = 0, snr_db: float = 30.0, dt: float = 0.05, process_fraction: float = 0.5,
        schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """Example 1's jet (Mach 0.8, 40,000 ft; Stevens and Lewis, 2003), ZOH at ``dt``.

    States (beta, yaw rate, roll rate, bank angle), inputs (rudder, aileron).

    Parameters
    ----------
    seed : int
        Seeds the noise.
    snr_db : float
        Per output, against a unit-variance white input on both surfaces.
    dt : float
        The sample time, seconds.
    process_fraction : float
        Share of each output's noise variance (at most) from process noise entering
        with the inputs; the rest is measurement noise.
    schedule : sequence of PlantSwitch or str
        Switches such as ``'nonminimum_phase@1500'`` (:func:`robot_variant`).

    Returns
    -------
    StateSpacePlant
    """
    model = example1_jet()
    A, B = zero_order_hold(model.A, model.B, dt)
    G, H = _noise_for_snr(A, B, model.C, snr_db, process_fraction)
    switches = [_parse_switch(item, A, B, model.C) for item in schedule]
    return StateSpacePlant(A, B, model.C, G, H, dt=dt, seed=seed, schedule=switches, name='jet',
                           input_names=['rudder', 'aileron'], output_names=['y1', 'y2'])


def _armax_plant(model: ArmaxModel, noise_cov: NDArray, seed: int, name: str,
                 schedule: Sequence[Any] = ()) -> StateSpacePlant:
    form = model.innovations_form()
    root = np.linalg.cholesky(noise_cov)
    switches = [_parse_switch(item, form.A_o, form.B_o, form.C_o) for item in schedule]
    return StateSpacePlant(form.A_o, form.B_o, form.C_o, form.L_o @ root, root, dt=model.dt,
                           seed=seed, schedule=switches, name=name)


def armax_example(seed: int = 0, snr_db: float = 20.0,
                  schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """Example 2's ARMAX process as an innovations-form plant, at ``snr_db`` per output.

    The innovations covariance is diagonal and sized as in :func:`example2_data`
    (against a unit-amplitude PRBS on both inputs).

    Parameters
    ----------
    seed : int
        Seeds the innovations.
    snr_db : float
        Per output.
    schedule : sequence of PlantSwitch or str
        Switches (:func:`robot_variant` kinds, ``'<kind>@<step>'``).

    Returns
    -------
    StateSpacePlant
        With ``dt = 1`` s, as the example's.
    """
    from .armax_data import simulate_armax_snr
    from .signals import prbs

    example = example2_armax()
    model = ArmaxModel(example.A, example.B, example.D)
    sizing = simulate_armax_snr(model, prbs(4000, 2, np.random.default_rng(0)), snr_db,
                                np.random.default_rng(0))
    return _armax_plant(model, sizing.model.noise_cov, seed, 'armax_example', schedule)


def make_plant(name: str, **options) -> StateSpacePlant:
    """Build a plant by name (:data:`PLANT_NAMES`) or from a YAML file path.

    Parameters
    ----------
    name : str
        ``'two_link_robot'``, ``'jet'``, ``'armax_example'``, ``'two_link_arm'``, or
        a ``.yaml``/``.yml`` plant file (:func:`load_plant_file`).
    **options
        Passed on to the builder (``seed``, ``snr_db``, ``schedule``, ...).

    Returns
    -------
    StateSpacePlant

    Raises
    ------
    ParameterError
        For an unknown name.
    """
    from .arm import two_link_arm
    builders = {'two_link_robot': two_link_robot, 'jet': jet, 'armax_example': armax_example,
                'two_link_arm': two_link_arm}
    if name in builders:
        return builders[name](**options)
    if name.endswith(('.yaml', '.yml')):
        from .plant_files import load_plant_file
        return load_plant_file(name, **options)
    raise ParameterError(f'unknown plant {name!r}; choose one of {", ".join(PLANT_NAMES)} '
                         'or give a .yaml file')
