"""The Cramer-Rao bound on xi, and the evidence that an estimate is unstable
(core.identifiability)."""

import numpy as np
import pytest

from blockroots_ros.core import (
    ArmaxModel,
    InsufficientDataError,
    ShapeError,
    example2_data,
    fit_armax,
    instability_evidence,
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


def robot_model(variant=None):
    from blockroots_ros.config import build_plant, config_path, load_parameters
    schedule = [] if variant is None else [f'{variant}@1']
    parameters = load_parameters(config_path('two_link_robot'), {'schedule': schedule})
    return build_plant(parameters).innovations_model(1)


def outermost_modulus(theta, model):
    other = ArmaxModel.from_theta(theta, model.outputs, model.inputs, model.order)
    return np.abs(np.linalg.eigvals(other.innovations_form().A_o)).max()


def random_unstable_model(rng, outputs, order):
    """A random ARMAX model whose ``A`` has its outermost root at 1.05."""
    A = rng.standard_normal((order, outputs, outputs)) / outputs
    roots = np.linalg.eigvals(ArmaxModel(A, np.zeros((order, outputs, 1)), np.zeros_like(A)
                                         ).innovations_form().A_o)
    radius = np.abs(roots).max() / 1.05  # scale z -> z / radius: A_i -> A_i / radius^i
    A = A / radius ** np.arange(1, order + 1)[:, None, None]
    B = rng.standard_normal((order, outputs, 2))
    return ArmaxModel(A, B, 0.5 * A)


@pytest.mark.parametrize('case', ['unstable_real', 'unstable', (1, 1), (1, 3), (2, 1), (3, 2)])
def test_instability_evidence_is_the_outermost_modulus_over_its_deviation(rng, case):
    """``(|z| - 1) / sigma`` with ``sigma`` from the gradient of ``|z|`` by central
    differences; the ``B`` and ``D`` entries of the covariance do not count. The robot's
    unstable variants (a real root, a complex pair) and random models of ``(p, l)``."""
    model = robot_model(case) if isinstance(case, str) else random_unstable_model(rng, *case)
    theta = model.theta
    factor = 1e-3 * rng.standard_normal((theta.size, theta.size))
    covariance = factor @ factor.T
    a_size = model.order * model.outputs ** 2
    step = 1e-7
    gradient = np.zeros(a_size)
    for index in range(a_size):
        shift = np.zeros_like(theta)
        shift[index] = step
        gradient[index] = (outermost_modulus(theta + shift, model)
                           - outermost_modulus(theta - shift, model)) / (2 * step)
    modulus = outermost_modulus(theta, model)
    sigma = np.sqrt(gradient @ covariance[:a_size, :a_size] @ gradient)
    evidence = instability_evidence(model, covariance)
    print(f'{case}: |z| {modulus:.4f}, sigma {sigma:.3g}, evidence {evidence:.3g}')
    assert modulus > 1.0
    np.testing.assert_allclose(evidence, (modulus - 1.0) / sigma, rtol=1e-5)
    other = covariance.copy()
    other[a_size:, a_size:] *= 100.0
    np.testing.assert_allclose(instability_evidence(model, other), evidence, rtol=1e-12)


def test_instability_evidence_of_a_stable_model_is_negative(rng):
    model = robot_model()
    factor = 1e-3 * rng.standard_normal((model.theta.size, model.theta.size))
    assert instability_evidence(model, factor @ factor.T) < 0
    zero = np.zeros((model.theta.size, model.theta.size))
    assert instability_evidence(model, zero) == -np.inf  # inside, and sure of it
    assert instability_evidence(robot_model('unstable_real'), zero) == np.inf


def test_instability_evidence_needs_the_covariance_of_theta():
    model = robot_model()
    with pytest.raises(ShapeError, match=r'covariance.*\(24, 24\)'):
        instability_evidence(model, np.eye(16))
