import warnings

import numpy as np
import pytest

from blockroots_ros.core import (
    ArmaxModel,
    ConvergenceWarning,
    InsufficientDataError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    armax_loss,
    example2_data,
    fit_armax,
    hannan_rissanen,
    prbs,
    relative_parameter_error,
    simulate_armax_snr,
)
from blockroots_ros.core.armax_fit import _jacobian, _parameter_covariance
from blockroots_ros.core.paper_examples import example2_armax


@pytest.fixture(scope='module')
def example2_fits():
    fits = []
    for seed in range(5):
        data = example2_data(np.random.default_rng(seed))
        fits.append((data, fit_armax(data.y, data.u, 2)))
    return fits


def test_example2_reaches_the_likelihood_optimum(example2_fits):
    errors = []
    for data, result in example2_fits:
        assert result.converged
        errors.append(relative_parameter_error(data.model.theta, result.model.theta))
        # the optimum: no worse than the true parameters on the same data
        assert result.loss <= armax_loss(data.model, data.y, data.u)
        assert result.model.is_minimum_phase()
    print('Example 2 xi per seed: ' + ', '.join(f'{x:.3%}' for x in errors))
    assert np.median(errors) <= 0.003


def test_example2_table_beside_the_paper(example2_fits):
    example = example2_armax()
    data, result = example2_fits[0]
    rows = ['       true     paper     ours']
    for name in 'ABD':
        true = getattr(data.model, name).ravel()
        paper = getattr(example, name + '_hat').ravel()
        ours = getattr(result.model, name).ravel()
        rows += [f'{name}  {t:8.4f}  {p:8.4f}  {o:8.4f}' for t, p, o in zip(true, paper, ours)]
    print('\n'.join(rows))
    # NOTES.md: the printed D_1(2,2) = +0.9205 has the wrong sign; we estimate about -0.9
    assert result.model.D[0, 1, 1] == pytest.approx(-0.9, abs=0.05)
    assert example.D_hat[0, 1, 1] == pytest.approx(0.9205)


def test_covariance_gives_honest_error_bars():
    estimates, covariances = [], []
    for seed in range(50):
        data = example2_data(np.random.default_rng(1000 + seed))
        result = fit_armax(data.y, data.u, 2)
        estimates.append(result.model.theta)
        covariances.append(result.covariance)
    sample = np.cov(np.array(estimates).T)
    ratio = np.trace(sample) / np.trace(np.mean(covariances, axis=0))
    print(f'Monte Carlo trace ratio (sample / reported): {ratio:.3f}')
    assert 0.7 <= ratio <= 1.4


def test_jacobian_is_algorithm2_not_finite_differences(rng):
    """The MIMO IIR-filtered derivatives equal a finite-difference check of e(theta)."""
    data = example2_data(rng, samples=300)
    model = hannan_rissanen(data.y, data.u, 2)
    e = model.residuals(data.y, data.u)
    analytic = _jacobian(model.D, data.y, data.u, e, 2)
    theta = model.theta
    numeric = np.zeros_like(analytic)
    for index in range(theta.size):
        step = np.zeros_like(theta)
        step[index] = 1e-6
        plus = ArmaxModel.from_theta(theta + step, 2, 2, 2).residuals(data.y, data.u)
        minus = ArmaxModel.from_theta(theta - step, 2, 2, 2).residuals(data.y, data.u)
        numeric[:, :, index] = (plus - minus) / 2e-6
    np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-7)


def test_steepest_descent_descends_towards_the_same_optimum(rng):
    data = example2_data(rng, samples=600)
    newton = fit_armax(data.y, data.u, 2)
    start = hannan_rissanen(data.y, data.u, 2)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', ConvergenceWarning)
        descent = fit_armax(data.y, data.u, 2, method='steepest-descent', max_iterations=300)
    start_loss = armax_loss(start, data.y, data.u)
    assert newton.loss <= descent.loss <= start_loss
    assert (descent.loss - newton.loss) < 0.5 * (start_loss - newton.loss)


def test_non_convergence_warns(rng):
    data = example2_data(rng, samples=600)
    with pytest.warns(ConvergenceWarning, match='did not converge in 1 iterations'):
        result = fit_armax(data.y, data.u, 2, max_iterations=1)
    assert not result.converged
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # no warning at all: warn=False leaves it to the caller
        quiet = fit_armax(data.y, data.u, 2, max_iterations=1, warn=False)
    assert not quiet.converged and quiet.loss == result.loss


@pytest.mark.parametrize('p, m, order', [(3, 3, 1), (2, 1, 2), (1, 2, 3)])
def test_other_shapes(rng, p, m, order):
    for _ in range(100):
        A = rng.normal(size=(order, p, p)) * 0.5
        D = rng.normal(size=(order, p, p)) * 0.3
        model = ArmaxModel(A, rng.normal(size=(order, p, m)), D)
        if model.is_stable() and model.is_minimum_phase():
            break
    data = simulate_armax_snr(model, prbs(2000, m, rng), 20.0, rng)
    result = fit_armax(data.y, data.u, order)
    xi = relative_parameter_error(data.model.theta, result.model.theta)
    print(f'p={p} m={m} l={order}: xi={xi:.3%}')
    assert result.converged
    assert result.loss <= armax_loss(data.model, data.y, data.u)
    assert xi < 0.01
    assert result.covariance.shape == (result.model.theta.size,) * 2


def test_hannan_rissanen_is_consistent(rng):
    data = example2_data(rng, samples=5000)
    start = hannan_rissanen(data.y, data.u, 2)
    assert relative_parameter_error(data.model.theta, start.theta) < 0.01


@pytest.fixture
def data(rng):
    return example2_data(rng, samples=400)


def test_bad_input_nan(data):
    y = data.y.copy()
    y[10, 1] = np.nan
    with pytest.raises(NonFiniteError, match='y holds 1 NaN or Inf'):
        fit_armax(y, data.u, 2)
    u = data.u.copy()
    u[3, 0] = np.inf
    with pytest.raises(NonFiniteError, match='u holds 1 NaN or Inf'):
        fit_armax(data.y, u, 2)


def test_bad_input_shapes(data):
    with pytest.raises(ShapeError, match='same length'):
        fit_armax(data.y[:-1], data.u, 2)
    with pytest.raises(ShapeError, match=r'y and u must be \(N, p\) and \(N, m\)'):
        fit_armax(data.y[:, :, None], data.u, 2)
    with pytest.raises(ValueError, match='order must be a positive integer'):
        fit_armax(data.y, data.u, 0)
    with pytest.raises(ValueError, match="method must be 'gauss-newton'"):
        fit_armax(data.y, data.u, 2, method='newton')


@pytest.mark.parametrize('keyword, value, message', [
    ('order', True, 'order must be a positive integer, got True'),
    ('order', 2.0, 'order must be a positive integer, got 2.0'),
    ('max_iterations', 0, 'max_iterations must be None or a positive integer, got 0'),
    ('max_iterations', 50.0, 'max_iterations must be None or a positive integer, got 50.0'),
    ('tolerance', -1.0, 'tolerance must be a positive number, got -1.0'),
    ('tolerance', float('nan'), 'tolerance must be a positive number, got nan'),
    ('dt', True, 'dt must be a positive number of seconds, got True'),
    ('restarts', 2.5, 'restarts must be a non-negative integer, got 2.5'),
    ('seed', None, 'seed must be a non-negative integer, got None'),
])
def test_fit_armax_refuses_settings_of_the_wrong_kind(data, keyword, value, message):
    arguments = {'order': 2, keyword: value}
    with pytest.raises(ParameterError, match=f'^{message}$'):
        fit_armax(data.y, data.u, **arguments)


@pytest.mark.parametrize('keyword, value, message', [
    ('order', True, 'order must be a positive integer, got True'),
    ('arx_order', 1, 'arx_order must be None or an integer of at least order, got 1'),
    ('dt', '1', "dt must be a positive number of seconds, got '1'"),
])
def test_hannan_rissanen_refuses_settings_of_the_wrong_kind(data, keyword, value, message):
    arguments = {'order': 2, keyword: value}
    with pytest.raises(ParameterError, match=f'^{message}$'):
        hannan_rissanen(data.y, data.u, **arguments)


def test_too_few_samples(data):
    with pytest.raises(InsufficientDataError, match='too few for an ARMAX model of order 2'):
        fit_armax(data.y[:50], data.u[:50], 2)


def test_constant_input_does_not_excite(data):
    with pytest.raises(InsufficientDataError, match='does not excite the system'):
        fit_armax(data.y, np.ones_like(data.u), 2)


def test_a_singular_innovation_covariance_is_refused(rng):
    """On a diverging robot loop after a jump (240 samples, |y| near 1e13, y2 = -0.12 y1)
    the fit's residual covariance had eigenvalues 0.5 and 1.4e16, and its computed
    inverse was not positive definite: a LinAlgError out of the identifier's warm
    start. A singular covariance is now InsufficientDataError, which the warm start
    answers by trying again with more samples."""
    singular = np.array([[1.0, 2.0], [2.0, 4.0]]) * 1e15  # the outputs move together
    jacobian = rng.standard_normal((240, 2, 24))
    with pytest.raises(InsufficientDataError, match='singular to working precision'):
        _parameter_covariance(jacobian, singular)
    well_posed = _parameter_covariance(jacobian, np.diag([2.0, 0.5]))
    assert np.all(np.linalg.eigvalsh(well_posed.covariance) > 0)
