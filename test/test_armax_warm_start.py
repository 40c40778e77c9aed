"""The warm start's and the batch checks' fits and rules, without an estimator."""

import numpy as np
import pytest
import scipy.stats

from blockroots_ros.core.armax import ArmaxModel
from blockroots_ros.core.armax_data import example2_data
from blockroots_ros.core.armax_fit import armax_loss, fit_armax
from blockroots_ros.core.armax_warm_start import (
    BATCH_CHECK_LEVEL,
    MAX_D_RADIUS,
    PROVISIONAL_D_RADIUS,
    check_fit,
    check_rejects,
    check_statistic,
    default_warmup,
    judge_warm_start,
    warm_start_fit,
    with_d_inside,
)
from blockroots_ros.core.polynomial_filter import spectral_radius


@pytest.fixture(scope='module')
def data():
    return example2_data(np.random.default_rng(7), samples=600)


@pytest.fixture(scope='module')
def fit(data):
    return fit_armax(data.y, data.u, 2)


def with_d_root(result, modulus):
    """``result`` whose ``D`` has its largest root at ``modulus``."""
    D = result.model.D
    scaled = D * (modulus / spectral_radius(D)) ** np.arange(1, D.shape[0] + 1)[:, None, None]
    model = ArmaxModel(result.model.A, result.model.B, scaled, result.model.noise_cov)
    return result._replace(model=model)


@pytest.mark.parametrize('p, m, order, expected', [(2, 2, 2, 240), (1, 1, 1, 60), (4, 1, 2, 360)])
def test_default_warmup_is_20_d_over_p_and_enough_for_a_fit(rng, p, m, order, expected):
    warmup = default_warmup(p, m, order)
    assert warmup == expected == 20 * (order * p * (2 * p + m)) // p
    y, u = rng.standard_normal((warmup, p)), rng.standard_normal((warmup, m))
    assert warm_start_fit(y, u, order, 1.0) is not None  # enough samples for fit_armax


def test_the_warm_start_fit_is_the_batch_fit_and_none_when_the_samples_are_too_few(data):
    result = warm_start_fit(data.y, data.u, 2, 0.5)
    reference = fit_armax(data.y, data.u, 2)
    assert result.model.dt == 0.5
    assert result.loss <= reference.loss * (1 + 1e-9)  # restarts find no worse an optimum
    assert warm_start_fit(data.y[:5], data.u[:5], 2, 1.0) is None


@pytest.mark.parametrize('converged, bars, d_modulus, last_try, verdict', [
    (True, 1e-3, 0.9, False, 'take'),
    (True, 1e-3, 0.99, False, 'provisional'),   # D at the boundary: go on from A, B
    (False, 1e-3, 0.9, False, 'take'),          # creeping, but its error bars are tight
    (False, 0.2, 0.9, False, 'retry'),          # not converged and loose
    (False, 0.2, 0.99, False, 'retry'),         # loose and at the boundary: A, B not kept
    (False, 0.2, 0.99, True, 'take'),           # the last try is taken whatever it is
    (True, 1e-3, 0.99, True, 'take'),
])
def test_judge_warm_start(fit, converged, bars, d_modulus, last_try, verdict):
    theta = fit.model.theta
    covariance = np.eye(theta.size) * bars * (theta @ theta) / theta.size
    result = with_d_root(fit, d_modulus)._replace(converged=converged, covariance=covariance)
    assert judge_warm_start(result, last_try) == verdict


def test_with_d_inside_scales_the_roots_of_d_and_recomputes_the_residuals(data, fit):
    boundary = with_d_root(fit, 0.995)
    inside = with_d_inside(boundary, data.y, data.u)
    np.testing.assert_allclose(spectral_radius(inside.model.D), PROVISIONAL_D_RADIUS, rtol=1e-9)
    np.testing.assert_array_equal(inside.model.A, fit.model.A)
    np.testing.assert_allclose(inside.residuals, inside.model.residuals(data.y, data.u),
                               rtol=0, atol=0)


def test_check_statistic_is_the_likelihood_ratio_and_rejects_only_beyond_the_level(data, fit):
    threshold = scipy.stats.chi2.ppf(BATCH_CHECK_LEVEL, fit.model.theta.size)
    assert check_statistic(fit.model, fit, data.y, data.u) == pytest.approx(0.0, abs=1e-9)
    worse = ArmaxModel(fit.model.A, 0.8 * fit.model.B, fit.model.D, fit.model.noise_cov)
    statistic = check_statistic(worse, fit, data.y, data.u)
    expected = (data.y.shape[0] - 2) * np.log(armax_loss(worse, data.y, data.u) / fit.loss)
    np.testing.assert_allclose(statistic, expected, rtol=1e-12)
    assert statistic > threshold and check_rejects(statistic, threshold, fit)
    assert not check_rejects(statistic, threshold, with_d_root(fit, MAX_D_RADIUS + 0.005))
    assert not check_rejects(0.5 * threshold, threshold, fit)
    assert not check_rejects(float('nan'), threshold, fit)


def test_an_estimate_whose_residuals_blow_up_is_rejected_by_any_finite_threshold(data, fit):
    unstable = ArmaxModel(fit.model.A, fit.model.B, 10.5 * np.ones_like(fit.model.D),
                          fit.model.noise_cov)
    assert check_statistic(unstable, fit, data.y, data.u) == np.inf


def test_check_fit_starts_from_the_estimate_and_gives_none_when_it_fails(data, fit):
    result = check_fit(data.y, data.u, 2, 1.0, fit.model)
    assert result.loss <= fit.loss * (1 + 1e-9)
    assert check_fit(data.y[:5], data.u[:5], 2, 1.0, fit.model) is None
