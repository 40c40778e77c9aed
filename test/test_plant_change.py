"""The change detector's window statistic and the least-squares re-fit after a change."""

import numpy as np
import pytest

from blockroots_ros.core import (ChangeDetector, ParameterError, example2_model,
                                 false_alarm_probability, refit_after_change, spectral_radius)
from blockroots_ros.core.plant_change import false_alarm_warning


@pytest.mark.parametrize('outputs, window', [(1, 5), (2, 20), (3, 7)])
def test_the_statistic_is_the_window_mean_of_the_normalised_errors(rng, outputs, window):
    factor = rng.normal(size=(outputs, outputs))
    covariance = factor @ factor.T + 0.5 * np.eye(outputs)
    errors = rng.normal(size=(3 * window, outputs))
    detector = ChangeDetector(window)
    values = np.einsum('kp,pq,kq->k', errors, np.linalg.inv(covariance), errors)
    for k, error in enumerate(errors):
        signalled = detector.add(error, covariance, threshold=np.inf)
        assert not signalled
        if k + 1 < window:
            assert np.isnan(detector.statistic)  # nothing until the window is full
        else:
            assert detector.statistic == pytest.approx(values[k + 1 - window:k + 1].mean(),
                                                       rel=1e-10)
    detector.clear()
    assert np.isnan(detector.statistic)


def test_white_innovations_give_mean_p_and_spread_sqrt_of_p_over_ten(rng):
    """With the window of 20, the mean is p and the standard deviation sqrt(2 p / 20)."""
    outputs, window = 2, 20
    detector = ChangeDetector(window)
    statistics = []
    for error in rng.normal(size=(40000, outputs)):
        detector.add(error, np.eye(outputs), threshold=np.inf)
        statistics.append(detector.statistic)
    statistics = np.array(statistics[window - 1::window])  # disjoint windows
    assert statistics.mean() == pytest.approx(outputs, abs=0.05)
    assert statistics.std() == pytest.approx(np.sqrt(outputs / 10), rel=0.05)


@pytest.mark.parametrize('outputs, window, threshold', [(2, 20, 2.8), (1, 5, 3.0),
                                                       (3, 10, 4.5)])
def test_the_false_alarm_probability_is_how_often_white_innovations_pass(rng, outputs, window,
                                                                          threshold):
    """Against the detector itself, on disjoint windows of white innovations."""
    detector = ChangeDetector(window)
    signals = []
    for k, error in enumerate(rng.normal(size=(20000 * window, outputs))):
        signalled = detector.add(error, np.eye(outputs), threshold)
        if (k + 1) % window == 0:
            signals.append(signalled)
            detector.clear()
    expected = false_alarm_probability(threshold, outputs, window)
    assert 0.005 < expected < 0.1  # a rate 20000 windows measure to a few per cent
    spread = np.sqrt(expected * (1 - expected) / len(signals))
    assert np.mean(signals) == pytest.approx(expected, abs=4 * spread)


def test_the_configs_threshold_is_safe_for_two_outputs_and_not_for_six():
    assert false_alarm_probability(8.0, 2, 20) < 1e-15
    assert false_alarm_probability(8.0, 4, 20) < 1e-6
    assert false_alarm_probability(8.0, 6, 20) > 1e-3
    assert false_alarm_probability(6 + 13 * np.sqrt(12 / 20), 6, 20) < 1e-15
    assert false_alarm_warning(8.0, 2, 20) == ''
    message = false_alarm_warning(8.0, 6, 20)
    assert 'with p = 6 outputs and a 20-sample window' in message
    assert 'probability 0.009 per window' in message and 'take about 16.1' in message


def test_only_a_full_window_above_the_threshold_signals():
    detector = ChangeDetector(3)
    covariance = np.eye(2)
    big = np.array([3.0, 0.0])  # e' e = 9
    assert not detector.add(big, covariance, threshold=8.0)
    assert not detector.add(big, covariance, threshold=8.0)
    assert detector.add(big, covariance, threshold=8.0)  # mean 9 > 8 once full
    assert not detector.add(np.zeros(2), covariance, threshold=8.0)  # mean 6
    assert not detector.add(big, np.zeros((2, 2)), threshold=0.0)  # singular Lambda: no signal


@pytest.mark.parametrize('window', [0, -3, 2.5, True])
def test_a_bad_window_is_refused(window):
    with pytest.raises(ParameterError, match='change_window must be a positive integer'):
        ChangeDetector(window)


def arx_record(rng, model, samples):
    """Noise-free ``A(q) y = B(q) u`` and ``u_prev[j] = u(j - 1)`` beside ``y[j]``."""
    order, outputs, inputs = model.order, model.outputs, model.inputs
    u = rng.normal(size=(samples, inputs))
    y = np.zeros((samples, outputs))
    for k in range(samples):
        for lag in range(1, order + 1):
            if k - lag >= 0:
                y[k] += -model.A[lag - 1] @ y[k - lag] + model.B[lag - 1] @ u[k - lag]
    u_prev = np.vstack([np.zeros((1, inputs)), u[:-1]])
    return y, u_prev


def test_the_refit_finds_a_and_b_and_keeps_the_kalman_gain(rng):
    model = example2_model()
    y, u_prev = arx_record(rng, model, 60)
    gain = model.D - model.A  # L_o before the change, by blocks (eq. 39)
    current = np.zeros(model.theta.size)
    refit = refit_after_change(y, u_prev, model.order, gain, current, 0.995)
    np.testing.assert_allclose(refit.theta, model.theta, rtol=0, atol=1e-9)  # D = A + gain
    np.testing.assert_allclose(refit.residuals, 0.0, atol=1e-9)
    assert refit.residuals.shape == (60 - model.order, 2)
    assert refit.P.shape == (model.theta.size,) * 2
    np.testing.assert_allclose(refit.P, refit.P.T, rtol=0, atol=1e-15)


def test_a_gain_that_would_make_d_unstable_keeps_the_current_d(rng):
    model = example2_model()
    y, u_prev = arx_record(rng, model, 60)
    unstable_gain = np.array([[[2.5, 0.0], [0.0, 2.5]], [[0.0, 0.0], [0.0, 0.0]]]) - model.A
    assert spectral_radius(model.A + unstable_gain) > 1
    current = model.theta + 0.01
    refit = refit_after_change(y, u_prev, model.order, unstable_gain, current, 0.995)
    d_size = model.order * 4
    np.testing.assert_array_equal(refit.theta[-d_size:], current[-d_size:])
    np.testing.assert_allclose(refit.theta[:-d_size], model.theta[:-d_size], atol=1e-9)


def test_too_few_samples_for_every_lag_give_no_refit(rng):
    model = example2_model()
    y, u_prev = arx_record(rng, model, 8)  # 6 equations for 8 coefficients per output
    assert refit_after_change(y, u_prev, model.order, model.D - model.A,
                              model.theta, 0.995) is None


def test_a_record_whose_products_overflow_gives_no_refit(rng):
    """A diverged loop's samples: the normal equations overflow, and no refit is made."""
    model = example2_model()
    y, u_prev = arx_record(rng, model, 60)
    assert refit_after_change(y, u_prev, model.order, model.D - model.A, model.theta,
                              0.995) is not None
    y[30:] *= 1e160
    with np.errstate(all='raise'):  # and without a RuntimeWarning on the way
        assert refit_after_change(y, u_prev, model.order, model.D - model.A, model.theta,
                                  0.995) is None
