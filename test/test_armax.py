import numpy as np
import pytest

from blockroots_ros.core import (
    ArmaxModel,
    NonFiniteError,
    ParameterError,
    RecursiveArmax,
    ShapeError,
    example2_model,
    fit_armax,
    relative_parameter_error,
)
from blockroots_ros.core.paper_examples import example2_armax, example3_robot
from blockroots_ros.core.self_tuning import DesiredRoots, SelfTuningController


def test_theta_is_eq42_order_and_round_trips():
    example = example2_armax()
    model = ArmaxModel(example.A_hat, example.B_hat, example.D_hat)
    printed_theta_A = [0.4932, -0.4055, 0.2963, -0.6029, -0.1022, -0.2968, 0.1975, 0.3040]
    np.testing.assert_array_equal(model.theta[:8], printed_theta_A)
    again = ArmaxModel.from_theta(model.theta, 2, 2, 2)
    for name in 'ABD':
        np.testing.assert_array_equal(getattr(again, name), getattr(model, name))


def test_residuals_invert_simulate(rng):
    model = example2_model()
    u = rng.normal(size=(400, 2))
    e = rng.normal(size=(400, 2)) * 0.1
    y = model.simulate(u, e)
    np.testing.assert_allclose(model.residuals(y, u), e, atol=1e-10)
    np.testing.assert_allclose(model.predict(y, u), y - e, atol=1e-10)


def test_innovations_form_reproduces_eq38(rng):
    model = example2_model()
    form = model.innovations_form()
    u = rng.normal(size=(200, 2))
    e = rng.normal(size=(200, 2))
    x = np.zeros(4)
    y = np.zeros((200, 2))
    for k in range(200):
        y[k] = form.C_o @ x + e[k]
        x = form.A_o @ x + form.B_o @ u[k] + form.L_o @ e[k]  # eq. 37
    np.testing.assert_allclose(y, model.simulate(u, e), atol=1e-10)


def test_printed_gains_are_d_minus_a():
    robot = example3_robot()
    model = ArmaxModel(robot.A_hat, robot.B_hat, robot.D_hat)
    np.testing.assert_allclose(model.innovations_form().L_o, robot.L_o, atol=1e-12)
    example = example2_armax()
    printed = np.array([[0.2293, 0.6001], [0.0060, 1.5234], [0.4224, 0.7168],
                        [-0.6947, 0.4478]])
    # Example 2 prints L_o in the reversed block order [D_1 - A_1; D_2 - A_2] (NOTES.md)
    reversed_order = np.concatenate([example.D_hat[0] - example.A_hat[0],
                                     example.D_hat[1] - example.A_hat[1]])
    np.testing.assert_allclose(reversed_order, printed, atol=1e-4)


def test_example2_notes_facts():
    model = example2_model()
    assert model.is_minimum_phase() and model.is_stable()
    from blockroots_ros.core import spectral_radius
    assert spectral_radius(model.D) == pytest.approx(0.91, abs=0.01)
    flipped = model.D.copy()
    flipped[0, 1, 1] = 0.9
    assert spectral_radius(flipped) == pytest.approx(0.99, abs=0.01)


def test_relative_parameter_error():
    assert relative_parameter_error([1.0, 0.0], [1.0, 0.1]) == pytest.approx(0.01)
    with pytest.raises(ShapeError, match=r'theta_hat must have shape \(2,\)'):
        relative_parameter_error([1.0, 0.0], [1.0])
    with pytest.raises(ParameterError, match='theta is all zero, so xi .* is undefined'):
        relative_parameter_error([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(NonFiniteError, match='theta holds 1 NaN'):
        relative_parameter_error([np.nan, 1.0], [1.0, 0.0])
    # an estimate that blew up is reported, not refused
    assert relative_parameter_error([1.0, 0.0], [np.inf, 0.0]) == np.inf


@pytest.mark.parametrize('kwargs, error, message', [
    ({'A': np.zeros((2, 2, 3))}, ShapeError, r'A must have shape \(l, p, p\)'),
    ({'B': np.zeros((1, 2, 2))}, ShapeError, r'B must have shape \(2, 2, any\)'),
    ({'D': np.full((2, 2, 2), np.nan)}, NonFiniteError, 'D holds 8 NaN'),
    ({'noise_cov': -np.eye(2)}, ValueError, 'positive semi-definite; its smallest eigenvalue '
     'is -1'),
    ({'noise_cov': [[1.0, 0.0], [0.0, -1e-9]]}, ValueError, 'smallest eigenvalue is -1e-09'),
    ({'dt': 0.0}, ValueError, 'dt must be a positive'),
    ({'dt': True}, ValueError, 'dt must be a positive number of seconds, got True'),
    ({'dt': '0.05'}, ValueError, "dt must be a positive number of seconds, got '0.05'"),
    ({'D': [[[True, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]]]}, TypeError,
     'D must be a real numeric array, got a bool'),
])
def test_bad_models(kwargs, error, message):
    arguments = {'A': np.zeros((2, 2, 2)), 'B': np.zeros((2, 2, 2)), 'D': np.zeros((2, 2, 2))}
    arguments.update(kwargs)
    with pytest.raises(error, match=message):
        ArmaxModel(**arguments)


def test_a_singular_noise_covariance_with_round_off_is_accepted(rng):
    # E' E / N of two collinear residuals of size 1e6 (a diverging loop: fit_armax made
    # one such at sample 2933 of an unstable_real run): rank one in exact arithmetic, in
    # floating point an eigenvalue of about -eps |E|^2 / N as often as +eps
    negative = 0
    for _ in range(10):
        residual = 1e6 * rng.standard_normal(500)
        errors = np.column_stack([residual, 0.7941 * residual])
        covariance = errors.T @ errors / 500
        negative += np.linalg.eigvalsh(covariance).min() < 0
        model = ArmaxModel(np.zeros((2, 2, 2)), np.zeros((2, 2, 2)), np.zeros((2, 2, 2)),
                           noise_cov=covariance)
        np.testing.assert_array_equal(model.noise_cov, covariance)
    assert negative > 0


def test_bad_data_shapes():
    model = example2_model()
    with pytest.raises(ShapeError, match=r'u must have shape \(N, 2\)'):
        model.simulate(np.zeros((10, 3)), np.zeros((10, 2)))
    with pytest.raises(ShapeError, match='same length'):
        model.residuals(np.zeros((10, 2)), np.zeros((9, 2)))


@pytest.mark.parametrize('build', ['fit_armax', 'RecursiveArmax', 'reset', 'SelfTuningController'])
def test_a_model_of_other_dimensions_is_refused_by_name(rng, build):
    """Every place that takes a model checks its p, m and l the same way."""
    first_order = ArmaxModel(np.zeros((1, 2, 2)), np.zeros((1, 2, 2)), np.zeros((1, 2, 2)))
    name = 'model' if build == 'SelfTuningController' else 'initial'
    with pytest.raises(ShapeError, match=f'{name} must have p = 2, m = 2, l = 2, got p = 2, '
                                         'm = 2, l = 1'):
        if build == 'fit_armax':
            fit_armax(rng.normal(size=(200, 2)), rng.normal(size=(200, 2)), 2,
                      initial=first_order)
        elif build == 'RecursiveArmax':
            RecursiveArmax(2, 2, 2, initial=first_order)
        elif build == 'reset':
            RecursiveArmax(2, 2, 2).reset(first_order)
        else:
            SelfTuningController(2, 2, 2, DesiredRoots.from_eigenvalues([0.8, 0.7, 0.6, 0.5], 2),
                                 method='fixed', model=first_order)
