"""The Cramer-Rao bound on xi (core.identifiability)."""

import numpy as np
import pytest

from blockroots_ros.core import (
    ArmaxModel,
    InsufficientDataError,
    ShapeError,
    example2_data,
    fit_armax,
    parameter_error_bound,
    relative_parameter_error,
)


def finite_difference_information(model, y, u, step=1e-6):
    """``sum de' Lambda^-1 de`` with ``de/dtheta`` by central differences of the residuals."""
    theta = model.theta
    columns = []
    for index in range(theta.size):
        shift = np.zeros_like(theta)
        shift[index] = step
        plus = ArmaxModel.from_theta(theta + shift, model.outputs, model.inputs, model.order)
        minus = ArmaxModel.from_theta(theta - shift, model.outputs, model.inputs, model.order)
        columns.append((plus.residuals(y, u) - minus.residuals(y, u))[model.order:] / (2 * step))
    jacobian = np.stack(columns, axis=-1)  # (N - l, p, d)
    weight = np.linalg.inv(model.noise_cov)
    return np.einsum('npi,pq,nqj->ij', jacobian, weight, jacobian)


def test_information_is_that_of_the_prediction_error_gradient(rng):
    data = example2_data(rng, samples=400)
    result = parameter_error_bound(data.model, data.y, data.u)
    expected = finite_difference_information(data.model, data.y, data.u)
    np.testing.assert_allclose(result.information, expected, rtol=1e-5,
                               atol=1e-6 * np.abs(expected).max())
    np.testing.assert_allclose(result.covariance @ result.information, np.eye(expected.shape[0]),
                               atol=1e-6)
    theta = data.model.theta
    assert result.xi == pytest.approx(np.trace(np.linalg.inv(expected)) / (theta @ theta),
                                      rel=1e-4)
    assert 0 < result.worst_share <= 1 and result.condition >= 1


def test_maximum_likelihood_reaches_the_bound():
    """Over 30 realisations of Example 2, the ML fits' mean xi is the bound's (Ljung, ch. 9)."""
    errors, bounds = [], []
    for seed in range(30):
        data = example2_data(np.random.default_rng(500 + seed), samples=1000)
        fit = fit_armax(data.y, data.u, 2)
        errors.append(relative_parameter_error(data.model.theta, fit.model.theta))
        bounds.append(parameter_error_bound(data.model, data.y, data.u).xi)
    ratio = np.mean(errors) / np.mean(bounds)
    print(f'mean xi {np.mean(errors):.3g}, bound {np.mean(bounds):.3g}, ratio {ratio:.2f}')
    assert 0.6 <= ratio <= 1.6


@pytest.mark.parametrize('samples', [500, 2000])
def test_bound_falls_as_one_over_the_samples(samples):
    data = example2_data(np.random.default_rng(7), samples=4000)
    full = parameter_error_bound(data.model, data.y, data.u).xi
    part = parameter_error_bound(data.model, data.y[:samples], data.u[:samples]).xi
    assert part / full == pytest.approx(4000 / samples, rel=0.25)


def test_jet_at_30_db_cannot_reach_one_percent():
    """The jet's data bound xi far above the 1 % target at the robot's 30 dB."""
    from blockroots_ros.core import prbs
    from blockroots_ros.core.plants import jet
    plant = jet(seed=0, snr_db=30.0)
    u = prbs(1000, 2, np.random.default_rng(10))
    y = plant.run(u)
    assert parameter_error_bound(plant.innovations_model(), y, u).xi > 10.0


def test_bad_input(rng):
    data = example2_data(rng, samples=400)
    with pytest.raises(ShapeError, match='columns'):
        parameter_error_bound(data.model, data.y[:, :1], data.u)
    with pytest.raises(ValueError, match='noise_cov'):
        bare = ArmaxModel(data.model.A, data.model.B, data.model.D)
        parameter_error_bound(bare, data.y, data.u)
    with pytest.raises(InsufficientDataError, match='excite'):
        parameter_error_bound(data.model, data.y, np.ones_like(data.u))
