"""Batch maximum-likelihood (prediction-error) identification of MIMO ARMAX models.

Algorithm 2 of the paper, made to converge: the prediction errors and their
derivatives come from MIMO IIR filtering through ``D^-1``; the start is the
consistent Hannan-Rissanen estimate; steps are Gauss-Newton steps damped by
Levenberg-Marquardt, and a step that would make ``D`` non-minimum-phase is
refused. The criterion is ``det`` of the residual covariance, the Gaussian
likelihood with unknown noise covariance.
"""

import warnings
from typing import Literal, NamedTuple, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, _residuals, check_model_dimensions
from .exceptions import ConvergenceWarning, InsufficientDataError, ShapeError
from .polynomial_filter import inverse_polynomial_filter, spectral_radius
from .validation import (as_real_array, check_choice, check_instance, check_integer,
                         check_number, check_sample_time, is_positive_finite, shape_text)

__all__ = ['ArmaxFitResult', 'fit_armax', 'hannan_rissanen', 'armax_loss', 'check_fit_data']

#: ``D`` is kept with all roots inside this radius during the search.
MINIMUM_PHASE_RADIUS = 0.999


class ArmaxFitResult(NamedTuple):
    """Result of :func:`fit_armax`.

    Attributes
    ----------
    model : ArmaxModel
        The estimate, with ``noise_cov`` the residual covariance.
    covariance : (d, d) ndarray
        Asymptotic covariance of ``model.theta``,
        ``(sum_k J_k^T R^-1 J_k)^-1`` with ``J_k = de(k)/dtheta``.
    loss : float
        ``det`` of the residual covariance at the estimate.
    iterations : int
    converged : bool
        Whether the relative change of the loss fell below the tolerance.
    residuals : (N, p) ndarray
        One-step prediction errors at the estimate.
    """

    model: ArmaxModel
    covariance: NDArray[np.float64]
    loss: float
    iterations: int
    converged: bool
    residuals: NDArray[np.float64]


def check_fit_data(y: ArrayLike, u: ArrayLike, order: int
                   ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate identification data; return float arrays ``(y, u)``.

    Parameters
    ----------
    y : (N, p) array_like
    u : (N, m) array_like
    order : int
        ``l``, a positive integer.

    Returns
    -------
    y : (N, p) ndarray
    u : (N, m) ndarray

    Raises
    ------
    ShapeError, NonFiniteError
        For wrong shapes or NaN/Inf.
    ParameterError
        For an order that is not a positive integer.
    InsufficientDataError
        If there are too few samples for ``order`` or ``u`` is not
        persistently exciting of order ``order`` (e.g. constant).
    """
    order = check_integer('order', order, 'a positive integer', 1)
    outputs = as_real_array('y', y)
    inputs = as_real_array('u', u)
    if outputs.ndim == 1:
        outputs = outputs[:, None]
    if inputs.ndim == 1:
        inputs = inputs[:, None]
    if outputs.ndim != 2 or inputs.ndim != 2:
        raise ShapeError(f'y and u must be (N, p) and (N, m), got {shape_text(outputs.shape)} '
                         f'and {shape_text(inputs.shape)}')
    if outputs.shape[0] != inputs.shape[0]:
        raise ShapeError(f'y and u must have the same length, got {outputs.shape[0]} and '
                         f'{inputs.shape[0]}')
    samples, p = outputs.shape
    m = inputs.shape[1]
    needed = 10 * order * (2 * p + m) + order
    if samples < needed:
        raise InsufficientDataError(
            f'{samples} samples are too few for an ARMAX model of order {order} with p = {p}, '
            f'm = {m}: need at least {needed}')
    lagged = np.column_stack([inputs[order - lag:samples - lag] for lag in range(order)])
    singular_values = np.linalg.svd(lagged, compute_uv=False)
    if singular_values[-1] <= 1e-6 * singular_values[0]:
        rank = int(np.sum(singular_values > 1e-6 * singular_values[0]))
        raise InsufficientDataError(
            f'u does not excite the system: it is not persistently exciting of order {order} '
            f'(lagged input matrix rank {rank} of {order * m})')
    return outputs, inputs


def _lags(x: NDArray, count: int, first: int = 1) -> NDArray:
    """``out[k, i] = x[k - first - i]`` (zero before the start), shape (N, count, width)."""
    samples = x.shape[0]
    out = np.zeros((samples, count) + x.shape[1:])
    for index in range(count):
        delay = first + index
        if delay < samples:
            out[delay:, index] = x[:samples - delay]
    return out


def _kron_regressor(lags: NDArray, outputs: int) -> NDArray:
    """``I_p kron x^T`` for every lag, in eq. 42's order: shape (N, p, l p w)."""
    samples, count, width = lags.shape
    regressor = np.zeros((samples, outputs, count, outputs, width))
    for row in range(outputs):
        regressor[:, row, :, row, :] = lags
    return regressor.reshape(samples, outputs, count * outputs * width)


def _split(theta: NDArray, p: int, m: int, order: int):
    a_end = order * p * p
    b_end = a_end + order * p * m
    return (theta[:a_end].reshape(order, p, p), theta[a_end:b_end].reshape(order, p, m),
            theta[b_end:].reshape(order, p, p))


def _jacobian(D: NDArray, y: NDArray, u: NDArray, e: NDArray, order: int) -> NDArray:
    """``de(k)/dtheta`` of Algorithm 2, shape (N, p, d), by MIMO IIR filtering through D^-1.

    de/dtheta_A = D^-1 [I kron y^T(k-i)], de/dtheta_B = -D^-1 [I kron u^T(k-i)],
    de/dtheta_D = -D^-1 [I kron e^T(k-i)].
    """
    p = y.shape[1]
    regressor = np.concatenate([
        _kron_regressor(_lags(y, order), p),
        -_kron_regressor(_lags(u, order), p),
        -_kron_regressor(_lags(e, order), p),
    ], axis=2)
    return inverse_polynomial_filter(D, regressor)


class _Covariance(NamedTuple):
    information: NDArray  # F = sum_k J_k^T Lambda^-1 J_k
    covariance: NDArray  # F^-1 on the directions the data determine
    variances: NDArray  # trace(F^-1) split by direction
    condition: float  # cond(S F S), S = diag(F)^-1/2
    determined: bool  # every direction is


def _parameter_covariance(jacobian: NDArray, innovation_covariance: NDArray) -> _Covariance:
    """``F^-1`` for ``J = de/dtheta`` of shape (N, p, d) and innovations ``Lambda``.

    Computed from the singular values of the weighted Jacobian, not from ``F``
    (whose condition is their ratio squared: the jet's passes ``1 / eps``, and
    a pseudo-inverse of ``F`` then drops its worst directions and reports far
    too small a covariance), with every parameter's column scaled to unit norm
    (the y, u and e lags differ in scale by orders of magnitude). Directions
    below the rank tolerance get no variance, as a pseudo-inverse gives them.
    Raises :class:`InsufficientDataError` if ``Lambda`` is singular to working
    precision.
    """
    try:
        root = np.linalg.cholesky(np.linalg.inv(innovation_covariance))  # Lambda^-1 = R R^T
    except np.linalg.LinAlgError as error:
        # e.g. a diverging loop's record, where one unstable mode drives both outputs
        raise InsufficientDataError(
            'the innovation covariance is singular to working precision (condition '
            f'{np.linalg.cond(innovation_covariance):.3g}): the outputs do not vary '
            'independently') from error
    size = jacobian.shape[-1]
    weighted = np.einsum('qp,nqj->npj', root, jacobian).reshape(-1, size)
    information = weighted.T @ weighted
    norms = np.linalg.norm(weighted, axis=0)
    safe = np.where(norms > 0, norms, 1.0)
    _, singular_values, right = np.linalg.svd(weighted / safe, full_matrices=False)
    kept = singular_values > np.finfo(float).eps * max(weighted.shape) * singular_values[0]
    directions = right.T[:, kept] / safe[:, None]
    variances = np.sum(directions ** 2, axis=0) / singular_values[kept] ** 2
    covariance = (directions / singular_values[kept] ** 2) @ directions.T
    return _Covariance(information, covariance, variances,
                       float((singular_values[0] / singular_values[-1]) ** 2)
                       if singular_values[-1] > 0 else float('inf'),
                       bool(kept.all()))  # a zero column has a zero singular value


def _loss(e: NDArray, start: int) -> tuple:
    used = e[start:]
    covariance = used.T @ used / used.shape[0]
    return float(np.linalg.det(covariance)), covariance


def armax_loss(model: ArmaxModel, y: ArrayLike, u: ArrayLike) -> float:
    """``det`` of the residual covariance of ``model`` on ``(y, u)``, as :func:`fit_armax` uses.

    The first ``l`` samples, whose predictions lack past data, are left out.

    Parameters
    ----------
    model : ArmaxModel
    y : (N, p) array_like
    u : (N, m) array_like

    Returns
    -------
    float
        The ML criterion of Algorithm 2: smaller is likelier.
    """
    check_instance('model', model, ArmaxModel)
    return _loss(model.residuals(y, u), model.order)[0]


def _stabilise(D: NDArray, radius: float = 0.95) -> NDArray:
    """Scale the roots of ``D`` into ``radius`` if any lies outside it."""
    current = spectral_radius(D)
    if current < radius:
        return D
    factor = radius / current
    return D * factor ** np.arange(1, D.shape[0] + 1)[:, None, None]


def hannan_rissanen(y: ArrayLike, u: ArrayLike, order: int,
                    arx_order: Optional[int] = None, dt: float = 1.0) -> ArmaxModel:
    """Consistent ARMAX start: long ARX, its residuals as innovations, then least squares.

    Parameters
    ----------
    y : (N, p) array_like
    u : (N, m) array_like
    order : int
        ``l``.
    arx_order : int, optional
        Order of the long ARX model; by default about ``sqrt(N)``, at least
        ``4 l`` and small enough to leave three rows per parameter.
    dt : float

    Returns
    -------
    ArmaxModel
        With ``D`` scaled to be minimum phase if the estimate is not.
    """
    outputs, inputs = check_fit_data(y, u, order)
    if arx_order is not None:
        arx_order = check_integer('arx_order', arx_order, 'None or an integer of at least order',
                                  order)
    return _hannan_rissanen(outputs, inputs, order, arx_order, check_sample_time(dt))


def _hannan_rissanen(y, u, order, arx_order, dt):
    samples, p = y.shape
    m = u.shape[1]
    if arx_order is None:
        ceiling = max(order, (samples - order) // (3 * (p + m)))
        arx_order = int(np.clip(round(np.sqrt(samples)), 4 * order, max(4 * order, ceiling)))
        arx_order = min(arx_order, ceiling)
    long_regressor = np.concatenate([-_lags(y, arx_order).reshape(samples, -1),
                                     _lags(u, arx_order).reshape(samples, -1)], axis=1)
    coefficients, *_ = np.linalg.lstsq(long_regressor[arx_order:], y[arx_order:], rcond=None)
    innovations = np.zeros_like(y)
    innovations[arx_order:] = y[arx_order:] - long_regressor[arx_order:] @ coefficients
    regressor = np.concatenate([-_lags(y, order).reshape(samples, -1),
                                _lags(u, order).reshape(samples, -1),
                                _lags(innovations, order).reshape(samples, -1)], axis=1)
    start = arx_order + order
    solution, *_ = np.linalg.lstsq(regressor[start:], y[start:], rcond=None)
    # column r of the solution is [A_1[r,:] .. A_l[r,:], B_1[r,:] .., D_1[r,:] ..]
    a_rows = solution[:order * p].reshape(order, p, p).transpose(0, 2, 1)
    b_rows = solution[order * p:order * (p + m)].reshape(order, m, p).transpose(0, 2, 1)
    d_rows = solution[order * (p + m):].reshape(order, p, p).transpose(0, 2, 1)
    return ArmaxModel(a_rows, b_rows, _stabilise(d_rows), dt=dt)


def fit_armax(
    y: ArrayLike,
    u: ArrayLike,
    order: int,
    method: Literal['gauss-newton', 'steepest-descent'] = 'gauss-newton',
    max_iterations: Optional[int] = None,
    tolerance: float = 1e-9,
    initial: Optional[ArmaxModel] = None,
    dt: float = 1.0,
    restarts: int = 0,
    seed: int = 0,
    warn: bool = True,
) -> ArmaxFitResult:
    """Maximum-likelihood MIMO ARMAX estimate (Algorithm 2).

    Minimises ``det(1/N sum_k e(k) e(k)^T)`` over ``theta`` (eq. 42).

    Parameters
    ----------
    y : (N, p) array_like
    u : (N, m) array_like
    order : int
        ``l = n_a = n_b = n_d``.
    method : {'gauss-newton', 'steepest-descent'}
        ``'gauss-newton'``: ``theta <- theta - (J^T W J + mu diag)^-1 J^T W e``
        with ``W`` the inverse residual covariance and Levenberg-Marquardt
        damping ``mu``. ``'steepest-descent'``: ``theta <- theta - lambda grad``
        with a backtracking line search; much slower.
    max_iterations : int, optional
        100 for Gauss-Newton, 2000 for steepest descent.
    tolerance : float
        Stop when the relative change of the loss is below this.
    initial : ArmaxModel, optional
        Start here instead of the Hannan-Rissanen estimate.
    dt : float
    restarts : int
        Extra searches from the start with every parameter scaled by a
        random factor ``1 + 0.3 N(0, 1)`` (``D`` pulled back inside the unit
        circle); the lowest loss wins. The likelihood of a plant with near
        pole-zero cancellations can have local minima that every
        Hannan-Rissanen start falls into.
    seed : int
        Seeds the restarts.
    warn : bool
        Warn if the search does not converge. ``False`` for a caller that reads
        ``converged`` itself; unlike a warnings filter, this touches no state of
        other threads.

    Returns
    -------
    ArmaxFitResult

    Raises
    ------
    ShapeError, NonFiniteError, InsufficientDataError
        For bad data (see :func:`check_fit_data`); InsufficientDataError also if
        the residuals' covariance is singular to working precision (outputs that
        move together, as in a diverging loop's record).

    Warns
    -----
    ConvergenceWarning
        If the loss has not settled within ``max_iterations`` (and ``warn``).
    """
    check_choice('method', method, ('gauss-newton', 'steepest-descent'))
    outputs, inputs = check_fit_data(y, u, order)
    if max_iterations is not None:
        max_iterations = check_integer('max_iterations', max_iterations,
                                       'None or a positive integer', 1)
    tolerance = check_number('tolerance', tolerance, 'a positive number', is_positive_finite)
    dt = check_sample_time(dt)
    restarts = check_integer('restarts', restarts, 'a non-negative integer', 0)
    seed = check_integer('seed', seed, 'a non-negative integer', 0)
    p, m = outputs.shape[1], inputs.shape[1]
    if initial is None:
        start_model = _hannan_rissanen(outputs, inputs, order, None, dt)
    else:
        check_model_dimensions('initial', initial, p, m, order)
        start_model = ArmaxModel(initial.A, initial.B, _stabilise(initial.D), dt=dt)
    if max_iterations is None:
        max_iterations = 100 if method == 'gauss-newton' else 2000
    search = _search_gauss_newton if method == 'gauss-newton' else _search_steepest_descent
    theta, e, loss, iterations, converged = search(
        start_model.theta, outputs, inputs, order, max_iterations, tolerance)
    rng = np.random.default_rng(seed)
    for _ in range(restarts):
        scaled = start_model.theta * (1.0 + 0.3 * rng.standard_normal(start_model.theta.size))
        A0, B0, D0 = _split(scaled, p, m, order)
        candidate_start = np.concatenate([A0.ravel(), B0.ravel(), _stabilise(D0).ravel()])
        try:
            candidate = search(candidate_start, outputs, inputs, order, max_iterations, tolerance)
        except InsufficientDataError:
            continue
        if candidate[2] < loss:
            theta, e, loss, iterations, converged = candidate
    if not converged and warn:
        warnings.warn(f'fit_armax ({method}) did not converge in {max_iterations} iterations; '
                      f'loss {loss:.6g}', ConvergenceWarning, stacklevel=2)
    A, B, D = _split(theta, p, m, order)
    _, residual_covariance = _loss(e, order)
    jacobian = _jacobian(D, outputs, inputs, e, order)[order:]
    covariance = _parameter_covariance(jacobian, residual_covariance).covariance
    model = ArmaxModel(A, B, D, noise_cov=residual_covariance, dt=dt)
    return ArmaxFitResult(model, covariance, loss, iterations, converged, e)


def _evaluate(theta, y, u, order):
    p, m = y.shape[1], u.shape[1]
    A, B, D = _split(theta, p, m, order)
    if spectral_radius(D) >= MINIMUM_PHASE_RADIUS:
        return None
    e = _residuals(A, B, D, y, u)
    loss, covariance = _loss(e, order)
    if not np.isfinite(loss) or loss <= 0:
        return None
    return e, loss, covariance


def _normal_equations(theta, y, u, e, covariance, order):
    p, m = y.shape[1], u.shape[1]
    _, _, D = _split(theta, p, m, order)
    jacobian = _jacobian(D, y, u, e, order)[order:]
    weight = np.linalg.inv(covariance)
    weighted = np.einsum('pq,nqj->npj', weight, jacobian)
    gradient = np.einsum('npi,np->i', weighted, e[order:])
    hessian = np.einsum('npi,npj->ij', jacobian, weighted)
    return gradient, hessian


def _search_gauss_newton(theta, y, u, order, max_iterations, tolerance):
    evaluated = _evaluate(theta, y, u, order)
    if evaluated is None:
        raise InsufficientDataError('the start estimate has a non-minimum-phase D')
    e, loss, covariance = evaluated
    damping = 1e-4
    for iteration in range(1, max_iterations + 1):
        gradient, hessian = _normal_equations(theta, y, u, e, covariance, order)
        scale = np.diag(hessian).copy()
        scale[scale <= 0] = 1.0
        while damping < 1e12:
            try:
                step = -np.linalg.solve(hessian + damping * np.diag(scale), gradient)
            except np.linalg.LinAlgError:
                damping *= 10.0
                continue
            candidate = _evaluate(theta + step, y, u, order)
            if candidate is not None and candidate[1] < loss:
                break
            damping *= 10.0  # refused: loss went up or D left the unit disc
        else:
            return theta, e, loss, iteration, True  # no descent step exists: at the optimum
        theta = theta + step
        previous = loss
        e, loss, covariance = candidate
        damping = max(damping / 10.0, 1e-10)
        if (previous - loss) / previous < tolerance:
            return theta, e, loss, iteration, True
    return theta, e, loss, max_iterations, False


def _search_steepest_descent(theta, y, u, order, max_iterations, tolerance):
    evaluated = _evaluate(theta, y, u, order)
    if evaluated is None:
        raise InsufficientDataError('the start estimate has a non-minimum-phase D')
    e, loss, covariance = evaluated
    step_size = 1.0
    for iteration in range(1, max_iterations + 1):
        gradient, _ = _normal_equations(theta, y, u, e, covariance, order)
        gradient = gradient / (y.shape[0] - order)
        slope = float(gradient @ gradient)
        while step_size > 1e-14:
            candidate = _evaluate(theta - step_size * gradient, y, u, order)
            # Armijo condition on log det
            if candidate is not None and np.log(candidate[1]) <= np.log(loss) - \
                    1e-4 * step_size * slope:
                break
            step_size *= 0.5
        else:
            return theta, e, loss, iteration, True
        theta = theta - step_size * gradient
        previous = loss
        e, loss, covariance = candidate
        step_size *= 2.0
        if (previous - loss) / previous < tolerance:
            return theta, e, loss, iteration, True
    return theta, e, loss, max_iterations, False
