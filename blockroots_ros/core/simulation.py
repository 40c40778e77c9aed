"""Offline closed-loop runs of a plant and the self-tuning controller, and their summary."""

import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, NamedTuple, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, InnovationsForm, relative_parameter_error
from .placement import pole_distance
from .exceptions import DesignError, DivergedError, ParameterError, ShapeError
from .plants import StateSpacePlant
from .self_tuning import SelfTuningController
from .validation import as_real_array, check_instance, check_integer, is_integer

__all__ = ['square_wave', 'SimulationRecord', 'simulate', 'summarize', 'closed_loop_matrix',
           'loop_matrix', 'reference_dc_gain', 'state_feedback_poles', 'static_error',
           'step_metrics', 'StepMetrics']


def square_wave(steps: int, amplitudes: ArrayLike, periods: ArrayLike,
                start: int = 0) -> NDArray[np.float64]:
    """Square-wave references, ``+a`` for the first half period then ``-a``, zero before ``start``.

    Parameters
    ----------
    steps : int
    amplitudes : (p,) array_like
    periods : (p,) array_like of int
        Full periods, in samples.
    start : int
        The references are zero before this step.

    Returns
    -------
    r : (steps, p) ndarray
    """
    steps = check_integer('steps', steps, 'a non-negative integer', 0)
    if not is_integer(start):
        raise ParameterError(f'start must be an integer, got {start!r}')
    amplitude = as_real_array('amplitudes', amplitudes).reshape(-1)
    period_items = np.ravel(np.asarray(periods, dtype=object))
    if not all(is_integer(item) and item >= 2 for item in period_items):
        raise ParameterError(f'periods must be integers of at least 2 samples, got {periods!r}')
    period = np.array(period_items, dtype=int)
    if amplitude.shape != period.shape:
        raise ParameterError(f'amplitudes and periods must have the same length, got '
                             f'{amplitude.size} and {period.size}')
    k = np.arange(steps)[:, None] - start
    phase = (k % period) < period // 2
    r = np.where(phase, amplitude, -amplitude)
    r[k[:, 0] < 0] = 0.0
    return r


@dataclass
class SimulationRecord:
    """Everything a run produced, sample by sample.

    Attributes
    ----------
    y, u, r : (N, p), (N, m), (N, p) ndarray
    xi : (N,) ndarray
        ``xi(k)`` of the estimate against the plant's own innovations ARMAX.
    closed : (N,) bool ndarray
        Whether the loop was closed at each step.
    pole_steps : (M,) ndarray
        Steps at which the poles were recorded.
    achieved_poles : (M, n) complex ndarray
        ``eig(A_o - B_o K)`` of the true plant (its block observable form) with the
        gains in use at that step; NaN while the loop is open.
    diverged_at : int or None
        The step at which the plant or the controller overflowed (the loop
        diverged); the record stops before it. ``None`` for a run to the end.
    """

    plant: str
    dt: float
    desired_poles: NDArray
    y: NDArray
    u: NDArray
    r: NDArray
    xi: NDArray
    closed: NDArray
    pole_steps: NDArray
    achieved_poles: NDArray
    gain_updates: int = 0
    rejected_designs: Dict[str, int] = field(default_factory=dict)
    last_rejection: str = ''
    closed_at: Optional[int] = None
    switch_steps: List[int] = field(default_factory=list)
    final: Dict[str, Any] = field(default_factory=dict)
    prediction_error: Optional[NDArray] = None
    diverged_at: Optional[int] = None


def loop_matrix(A: NDArray, B: NDArray, C: NDArray, form: InnovationsForm,
                K: NDArray) -> NDArray:
    """Plant ``(A, B, C)`` with the adaptive observer of ``form`` and gain ``K`` (2n states).

    ``[x; x_bar](k+1) = [[A, -B K], [L_o C, A_o - B_o K - L_o C_o]] [x; x_bar]``.

    Parameters
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    C : (p, n) ndarray
        The true plant.
    form : InnovationsForm
        The estimated model's block observable innovations form (eq. 39-40), on
        which the observer runs.
    K : (m, l p) ndarray
        The feedback gain acting on ``x_bar``.

    Returns
    -------
    (n + l p, n + l p) ndarray
    """
    top = np.hstack([A, -B @ K])
    bottom = np.hstack([form.L_o @ C, form.A_o - form.B_o @ K - form.L_o @ form.C_o])
    return np.vstack([top, bottom])


def reference_dc_gain(A: NDArray, B: NDArray, C: NDArray, form: InnovationsForm, K: NDArray,
                      F: NDArray) -> NDArray[np.float64]:
    """The DC gain from ``r`` to ``y`` of plant ``(A, B, C)``, the adaptive observer and the gains.

    With ``u = -K x_bar + F r`` (eq. 43) the loop of :func:`loop_matrix` is driven by
    ``[B F; B_o F] r``; for a constant ``r`` its output settles at ``G r`` with
    ``G = [C 0] (I - M)^-1 [B F; B_o F]``. On the true plant with gains designed on
    the true model, eq. 48 makes ``G = I``; otherwise ``(G - I) r`` is the
    noise-free steady-state error the model's errors leave.

    Parameters
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    C : (p, n) ndarray
        The plant.
    form : InnovationsForm
        The model's block observable form (the observer's).
    K : (m, n) ndarray
    F : (m, p) ndarray
        ``K_FB`` and ``K_FF``.

    Returns
    -------
    G : (p, p) ndarray

    Raises
    ------
    DesignError
        If the loop has a pole at 1 (no steady state).
    """
    loop = loop_matrix(A, B, C, form, K)
    drive = np.vstack([B @ F, form.B_o @ F])
    output = np.hstack([C, np.zeros((C.shape[0], form.A_o.shape[0]))])
    try:
        return output @ np.linalg.solve(np.eye(loop.shape[0]) - loop, drive)
    except np.linalg.LinAlgError as error:
        raise DesignError('the loop has a pole at 1: no steady state') from error


def static_error(dc_gain: NDArray, reference: NDArray) -> NDArray[np.float64]:
    """Per output, the worst noise-free steady-state error over the levels of ``reference``.

    ``|((G - I) r)_i|`` for each distinct row ``r`` of ``reference``, as a fraction of
    output ``i``'s step size (the range of its reference); NaN where that range is 0.

    Parameters
    ----------
    dc_gain : (p, p) ndarray
        ``G`` of :func:`reference_dc_gain`.
    reference : (N, p) ndarray
    """
    levels = np.unique(np.asarray(reference, dtype=float), axis=0)
    offsets = np.abs(levels @ (np.asarray(dc_gain) - np.eye(levels.shape[1])).T).max(axis=0)
    spans = levels.max(axis=0) - levels.min(axis=0)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(spans > 0, offsets / spans, np.nan)


def closed_loop_matrix(plant: StateSpacePlant, controller: SelfTuningController) -> NDArray:
    """The true loop of plant and adaptive observer with the current gains (2n states).

    Parameters
    ----------
    plant : StateSpacePlant
        The true plant, in its current regime.
    controller : SelfTuningController
        Its current model and design (:func:`loop_matrix`).

    Returns
    -------
    (2 n, 2 n) ndarray
    """
    return loop_matrix(plant.A, plant.B, plant.C, controller.model.innovations_form(),
                       controller.design.K)


def state_feedback_poles(model: ArmaxModel, K: NDArray) -> NDArray:
    """``eig(A_o - B_o K)`` of an ARMAX model's block observable form.

    Parameters
    ----------
    model : ArmaxModel
    K : (m, l p) ndarray

    Returns
    -------
    (l p,) complex ndarray
    """
    form = model.innovations_form()
    return np.linalg.eigvals(form.A_o - form.B_o @ K)


def simulate(plant: StateSpacePlant, controller: SelfTuningController, reference: NDArray,
             steps: Optional[int] = None, pole_interval: int = 10) -> SimulationRecord:
    """Run the loop for ``steps`` samples (the length of ``reference`` by default).

    Each sample is ``y(k) = plant.output()``, ``u(k) = controller.step(y(k), r(k))``,
    ``plant.step(u(k))``; ``xi(k)`` is measured against the plant's own
    innovations-form ARMAX at ``k``, and every ``pole_interval`` steps the poles of
    the true plant with the gains in use are recorded.

    Parameters
    ----------
    plant : StateSpacePlant
    controller : SelfTuningController
    reference : (N, p) array_like
        ``r(k)``.
    steps : int, optional
        At most ``N``.
    pole_interval : int, optional
        Samples between pole records (at least 1).

    Returns
    -------
    SimulationRecord

    Raises
    ------
    ShapeError
        If ``reference`` is not ``(N, p)`` or ``steps`` exceeds ``N``.
    ParameterError
        If ``pole_interval`` is below 1.

    Warns
    -----
    UserWarning
        If the plant's schedule switches after the last sample of the run, or if
        the loop diverges until the plant or the controller overflows
        (:class:`~blockroots_ros.core.exceptions.DivergedError`): the run stops
        there, and the record holds the samples before it (``diverged_at``).
    """
    check_instance('plant', plant, StateSpacePlant)
    check_instance('controller', controller, SelfTuningController)
    reference = as_real_array('reference', reference, (None, plant.p))
    steps = reference.shape[0] if steps is None else int(steps)
    if not 0 <= steps <= reference.shape[0]:
        raise ShapeError(f'steps must lie in 0..{reference.shape[0]} (the reference has '
                         f'{reference.shape[0]} samples), got {steps}')
    check_integer('pole_interval', pole_interval, 'an integer of at least 1', 1)
    y = np.zeros((steps, plant.p))
    u = np.zeros((steps, plant.m))
    prediction_error = np.full((steps, plant.p), np.nan)
    never = [step for step in plant.switch_steps() if step >= plant.k + steps]
    if never:
        warnings.warn(f'plant switches at steps {never} come after the last sample of this run '
                      f'({plant.k + steps - 1}); they never happen', UserWarning, stacklevel=2)
    xi = np.full(steps, np.nan)
    closed = np.zeros(steps, dtype=bool)
    pole_steps: List[int] = []
    poles: List[NDArray] = []
    diverged_at = None
    for k in range(steps):
        y[k] = plant.output()
        try:
            u[k] = controller.step(y[k], reference[k])
            plant.step(u[k])
        except DivergedError as error:
            diverged_at = k
            warnings.warn(f'the loop diverged: {error}; the run stops at step {k} of {steps}',
                          UserWarning, stacklevel=2)
            break
        if controller.method != 'fixed':
            prediction_error[k] = controller.estimator.last_prediction_error
        closed[k] = controller.closed_loop
        xi[k] = relative_parameter_error(plant.innovations_model(k).theta, controller.model.theta)
        if k % pole_interval == 0 or k == steps - 1:
            pole_steps.append(k)
            if controller.design is None or not controller.closed_loop:
                poles.append(np.full(controller.n, np.nan + 0j))  # no gains applied yet
            else:
                poles.append(state_feedback_poles(plant.innovations_model(k),
                                                  controller.design.K))
    done = steps if diverged_at is None else diverged_at
    record = SimulationRecord(
        plant=plant.name, dt=plant.dt, desired_poles=controller.desired.eigenvalues,
        y=y[:done], u=u[:done], r=reference[:done], xi=xi[:done], closed=closed[:done],
        pole_steps=np.array(pole_steps, dtype=int),
        achieved_poles=np.array(poles).reshape(len(poles), controller.n),
        gain_updates=controller.counters.gain_updates,
        rejected_designs=controller.rejected_designs,
        last_rejection=controller.counters.last_rejection, closed_at=controller.closed_at,
        switch_steps=plant.switch_steps(), prediction_error=prediction_error[:done],
        diverged_at=diverged_at)
    if controller.design is not None:
        full = closed_loop_matrix(plant, controller)
        radius = float(np.abs(np.linalg.eigvals(full)).max())
        record.final = {
            'loop_spectral_radius': radius,
            'gain_norm': float(np.linalg.norm(controller.design.K)),
        }
        if radius < 1.0 and controller.closed_loop:
            record.final['reference_dc_gain'] = reference_dc_gain(
                plant.A, plant.B, plant.C, controller.model.innovations_form(),
                controller.design.K, controller.design.F)
    record.final['feedforward_updates'] = controller.counters.feedforward_updates
    record.final['saturated_steps'] = controller.counters.saturated_steps
    record.final['protected_steps'] = controller.counters.protected_steps
    record.final['solvent_choices'] = controller.counters.solvent_choices
    record.final['solvent_searches'] = controller.counters.solvent_searches
    record.final['identifier_restarts'] = controller.estimator.restarts
    return record


class StepMetrics(NamedTuple):
    """Per output, the worst over the reference steps (NaN where there is no full step).

    Attributes
    ----------
    steady_error : (p,) ndarray
        ``|mean(y - r)|`` over the settled part of a step, over the step size.
    overshoot : (p,) ndarray
        How far ``y`` passes the new level in the step's direction, over the step size.
    """

    steady_error: NDArray[np.float64]
    overshoot: NDArray[np.float64]


def step_metrics(y: NDArray, r: NDArray, start: int, settle_fraction: float = 0.25
                 ) -> StepMetrics:
    """Per reference step after ``start``: steady-state error and overshoot, as step fractions.

    The steady-state error of a step is ``|mean(y - r)|`` over the last
    ``settle_fraction`` of the segment, divided by the step size; the overshoot
    is how far ``y`` passes the new level in the step's direction, divided by
    the step size.

    Parameters
    ----------
    y, r : (N, p) ndarray
        Outputs and references.
    start : int
        Only steps that begin at or after this sample count.
    settle_fraction : float, optional
        The share of each step, at its end, over which the error is averaged.

    Returns
    -------
    StepMetrics
        ``(steady_error, overshoot)``, each ``(p,)``: the worst over the steps of
        each output (NaN where no full step).
    """
    outputs = r.shape[1]
    steady = np.full(outputs, np.nan)
    overshoot = np.full(outputs, np.nan)
    for channel in range(outputs):
        changes = np.flatnonzero(np.diff(r[:, channel]) != 0) + 1
        edges = [edge for edge in changes if edge >= start]
        for begin, end in zip(edges[:-1], edges[1:]):
            size = r[begin, channel] - r[begin - 1, channel]
            if size == 0:
                continue
            segment = y[begin:end, channel]
            target = r[begin, channel]
            tail = segment[int(len(segment) * (1 - settle_fraction)):]
            error = abs(np.mean(tail) - target) / abs(size)
            passed = max(0.0, float(np.max((segment - target) * np.sign(size)))) / abs(size)
            steady[channel] = np.nanmax([steady[channel], error])
            overshoot[channel] = np.nanmax([overshoot[channel], passed])
    return StepMetrics(steady, overshoot)


def summarize(record: SimulationRecord, extra: Optional[Dict[str, Any]] = None
              ) -> Dict[str, Any]:
    """The ``summary.json`` of a run.

    Keys: ``plant, steps, dt, xi_final`` (``None`` for a run of no samples),
    ``xi_1000`` (``None`` for a run of fewer than 1000 samples), ``tracking_rms``
    (per output, last third),
    ``steady_state_error`` and ``overshoot`` (per output, worst step of the last
    third, as fractions of the step size; the mean of the last quarter of each step,
    so noise and dither enter it), ``static_error`` (per output, the noise-free
    steady-state error of the true loop with the final gains over the reference
    levels of the last third, as a fraction of the step size; :func:`static_error`;
    ``None`` while the loop is open or unstable), ``desired_poles, achieved_poles``
    (true plant with the final gains), ``pole_error``, ``stable`` (that loop's, and
    the run did not diverge), ``diverged_at`` (the step at which the run stopped
    because the loop diverged, or ``None``), ``gain_updates, rejected_designs,
    closed_at, switch_steps``, ``feedforward_updates`` (the rejected re-designs that
    computed ``K_FF`` again for the kept ``K_FB``), ``identifier_restarts`` (the
    estimator's restarts: detected changes and ``request_restart``), ``saturated_steps``,
    ``protected_steps`` (the saturated steps on which ``saturation='protect_unstable'``
    took the input that holds the unstable modes back), ``solvent_choices`` and
    ``solvent_searches`` (the full searches among the choices); these six are ``None``
    when the record does not say (the ROS demo's gives its saturation counts only with
    ``estimate_delay`` 1 or more, from the controller's ``gains`` of step N; a log from
    before 2026-12-22 has no solvent counts).

    Parameters
    ----------
    record : SimulationRecord
    extra : dict, optional
        More keys (``seed``, ``wall_time_s``, ...), written over the computed ones.

    Returns
    -------
    dict
        JSON-ready: floats, lists and ``None``, no arrays; a value that overflowed
        (the tracking error of a loop that diverged) is ``None``.
    """
    check_instance('record', record, SimulationRecord)
    steps = record.y.shape[0]
    third = steps - max(steps // 3, 1) if steps else 0  # the last third, at least 1 sample
    error = record.y[third:] - record.r[third:]
    tracking_rms = np.full(record.y.shape[1], np.nan)  # no samples, no error
    if steps:
        with np.errstate(over='ignore'):  # a diverged run's: None below
            tracking_rms = np.sqrt(np.mean(error ** 2, axis=0))
    steady, overshoot = step_metrics(record.y, record.r, third)
    achieved = (record.achieved_poles[-1] if len(record.achieved_poles) else
                np.full(len(record.desired_poles), np.nan + 0j))
    summary = {
        'plant': record.plant,
        'steps': int(steps),
        'dt': record.dt,
        'xi_final': float(record.xi[-1]) if steps else None,
        'xi_1000': float(record.xi[999]) if steps >= 1000 else None,  # no k = 1000 yet
        'tracking_rms': _floats(tracking_rms),
        'steady_state_error': _floats(steady),
        'static_error': (None if 'reference_dc_gain' not in record.final else
                         _floats(static_error(record.final['reference_dc_gain'],
                                              record.r[third:]))),
        'overshoot': _floats(overshoot),
        'desired_poles': _complex_list(record.desired_poles),
        'achieved_poles': _complex_list(achieved),
        'pole_error': (float(pole_distance(achieved, record.desired_poles))
                       if np.all(np.isfinite(achieved)) else None),
        'stable': bool(record.final.get('loop_spectral_radius', np.inf) < 1.0
                       and record.diverged_at is None),
        'diverged_at': record.diverged_at,
        'loop_spectral_radius': record.final.get('loop_spectral_radius'),
        'gain_norm': record.final.get('gain_norm'),
        'gain_updates': int(record.gain_updates),
        'rejected_designs': dict(record.rejected_designs),
        'feedforward_updates': record.final.get('feedforward_updates'),
        'last_rejection': record.last_rejection,
        'closed_at': record.closed_at,
        'switch_steps': list(record.switch_steps),
        'saturated_steps': record.final.get('saturated_steps'),
        'protected_steps': record.final.get('protected_steps'),
        'solvent_choices': record.final.get('solvent_choices'),
        'solvent_searches': record.final.get('solvent_searches'),
        'identifier_restarts': record.final.get('identifier_restarts'),
    }
    if record.prediction_error is not None and np.any(np.isfinite(record.prediction_error)):
        tail = record.prediction_error[third:]
        summary['prediction_error_rms'] = _floats(np.sqrt(np.nanmean(tail ** 2, axis=0)))
    if extra:
        summary.update(extra)
    return summary


def _floats(values: Sequence[float]) -> List[Optional[float]]:
    return [None if not np.isfinite(value) else float(value) for value in values]


def _complex_list(values: NDArray) -> List[List[Optional[float]]]:
    """Complex numbers as ``[re, im]`` pairs (JSON has no complex type).

    A value that is not finite (a pole not placed: NaN + 0j) is ``[None, None]``.
    """
    return [[float(np.real(value)), float(np.imag(value))] if np.isfinite(value) else
            [None, None] for value in values]
