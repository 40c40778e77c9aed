"""The adaptive block observer (eq. 39-40) against the batch residuals and the Kalman gain."""

import numpy as np
import pytest

from blockroots_ros.core import (AdaptiveBlockObserver, ArmaxModel, NonFiniteError,
                                 ParameterError, ShapeError, StepOrderError, example2_model,
                                 kalman_gain, spectral_radius)

SIZES = [(1, 1, 1), (2, 2, 2), (3, 2, 2), (2, 3, 3)]  # (p, m, l)


def monic_coefficients_with_radius(rng, outputs, order, radius):
    """``(l, p, p)`` coefficients of ``I + X_1 q^-1 + ...`` whose roots have ``radius``."""
    coefficients = rng.normal(size=(order, outputs, outputs))
    # scaling X_i by s^i scales every root by s
    scale = radius / spectral_radius(coefficients)
    return coefficients * scale ** np.arange(1, order + 1)[:, None, None]


def random_model(rng, outputs, inputs, order):
    """A model with stable ``A``, minimum-phase ``D`` and a random noise covariance."""
    A = monic_coefficients_with_radius(rng, outputs, order, 0.9)
    D = monic_coefficients_with_radius(rng, outputs, order, 0.7)
    B = rng.normal(size=(order, outputs, inputs))
    factor = rng.normal(size=(outputs, outputs))
    return ArmaxModel(A, B, D, noise_cov=factor @ factor.T + 0.1 * np.eye(outputs))


def run_observer(model, y, u):
    observer = AdaptiveBlockObserver(model.outputs, model.order)
    innovations, states = [], []
    for output, control in zip(y, u):
        states.append(observer.correct(output, model))
        innovations.append(observer.innovation.copy())
        observer.predict(control)
    return np.array(innovations), np.array(states), observer


@pytest.mark.parametrize('outputs, inputs, order', SIZES)
def test_a_fixed_model_gives_its_batch_residuals(rng, outputs, inputs, order):
    """With a fixed model the recursion is Algorithm 2's e = D^-1 (A y - B u), sample by sample.

    The data need not come from the model: any y and u give the same prediction errors.
    """
    model = random_model(rng, outputs, inputs, order)
    y = rng.normal(size=(300, outputs))
    u = rng.normal(size=(300, inputs))
    innovations, _, _ = run_observer(model, y, u)
    np.testing.assert_allclose(innovations, model.residuals(y, u), rtol=0, atol=1e-9)


@pytest.mark.parametrize('outputs, inputs, order', SIZES)
def test_on_the_models_own_data_the_innovations_are_its_noise(rng, outputs, inputs, order):
    model = random_model(rng, outputs, inputs, order)
    u = rng.normal(size=(300, inputs))
    e = rng.normal(size=(300, outputs)) * 0.1
    y = model.simulate(u, e)
    innovations, states, _ = run_observer(model, y, u)
    np.testing.assert_allclose(innovations, e, rtol=0, atol=1e-9)
    # C_o x_bar(k) is the one-step prediction y_hat(k | k-1)
    form = model.innovations_form()
    np.testing.assert_allclose(states @ form.C_o.T, model.predict(y, u), rtol=0, atol=1e-9)


@pytest.mark.parametrize('outputs, inputs, order', SIZES)
def test_d_minus_a_is_the_steady_state_kalman_gain(rng, outputs, inputs, order):
    """Eq. 39: the innovations form's noise is w = L_o e, v = e, so the Riccati equation
    (eq. 34-35 with S = E[w v^T]) has P = 0 and the gain L = S R^-1 = L_o = D - A."""
    model = random_model(rng, outputs, inputs, order)
    form = model.innovations_form()
    covariance = model.noise_cov
    result = kalman_gain(form.A_o, form.C_o, form.L_o @ covariance @ form.L_o.T, covariance,
                         S=form.L_o @ covariance)
    np.testing.assert_allclose(result.L, form.L_o, rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.P, 0.0, rtol=0, atol=1e-8)
    # and the observer's error dynamics A_o - L_o C_o have the roots of D (minimum phase)
    error_dynamics = np.linalg.eigvals(form.A_o - form.L_o @ form.C_o)
    assert np.abs(error_dynamics).max() == pytest.approx(spectral_radius(model.D), abs=1e-9)
    assert spectral_radius(model.D) == pytest.approx(0.7, abs=1e-9)


def test_the_observer_takes_the_model_of_each_step():
    """Adaptive: each correct() uses the model it is given, and form reports it."""
    first = example2_model()
    second = ArmaxModel(0.5 * first.A, first.B, 0.5 * first.D)
    observer = AdaptiveBlockObserver(2, 2)
    observer.correct([1.0, -1.0], first)
    np.testing.assert_array_equal(observer.form.L_o, first.innovations_form().L_o)
    x = observer.predict([0.3, 0.2])
    form = first.innovations_form()
    np.testing.assert_allclose(x, form.B_o @ [0.3, 0.2] + form.L_o @ [1.0, -1.0], atol=1e-15)
    observer.correct([0.5, 0.5], second)
    np.testing.assert_array_equal(observer.form.L_o, second.innovations_form().L_o)
    np.testing.assert_allclose(observer.innovation, np.array([0.5, 0.5]) - x[-2:], atol=1e-15)


def test_a_lost_sample_runs_the_model_open_loop(rng):
    model = example2_model()
    form = model.innovations_form()
    observer = AdaptiveBlockObserver(2, 2)
    observer.correct([1.0, 2.0], model)
    x = observer.predict([0.1, -0.1])
    for lost in ([np.nan, 0.0], [0.0, np.inf]):
        state = observer.correct(lost, model)
        np.testing.assert_array_equal(observer.innovation, np.zeros(2))
        np.testing.assert_array_equal(state, x)
        x = observer.predict([0.2, 0.0])
        np.testing.assert_allclose(x, form.A_o @ state + form.B_o @ [0.2, 0.0], atol=1e-15)
    assert observer.missing_samples == 2
    observer.reset()
    assert observer.missing_samples == 0 and not observer.x.any()


def test_bad_input_and_calls_out_of_order():
    model = example2_model()
    observer = AdaptiveBlockObserver(2, 2)
    with pytest.raises(StepOrderError, match=r'predict\(\) needs a correct\(\) with y\(k\)'):
        observer.predict([0.0, 0.0])
    with pytest.raises(ShapeError, match=r'y must have shape \(2,\), got \(3,\)'):
        observer.correct([0.0, 0.0, 0.0], model)
    with pytest.raises(ShapeError, match='the model must have p = 2, l = 2, got p = 2, l = 1'):
        observer.correct([0.0, 0.0], ArmaxModel(model.A[:1], model.B[:1], model.D[:1]))
    observer.correct([0.0, 0.0], model)
    with pytest.raises(ShapeError, match=r'u must have shape \(2,\), got \(1,\)'):
        observer.predict([0.0])
    with pytest.raises(NonFiniteError, match='u holds 1 NaN or Inf'):
        observer.predict([0.0, np.nan])
    observer.predict([0.0, 0.0])
    with pytest.raises(StepOrderError, match=r'predict\(\) needs a correct\(\)'):
        observer.predict([0.0, 0.0])  # one predict per correct


@pytest.mark.parametrize('outputs, order, message', [
    (True, 2, 'outputs must be a positive integer, got True'),
    ('2', 2, "outputs must be a positive integer, got '2'"),
    (2, 2.5, 'order must be a positive integer, got 2.5'),
    (2, 0, 'order must be a positive integer, got 0'),
])
def test_the_observer_refuses_sizes_of_the_wrong_kind(outputs, order, message):
    with pytest.raises(ParameterError, match=f'^{message}$'):
        AdaptiveBlockObserver(outputs, order)
