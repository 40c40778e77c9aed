import numpy as np
import pytest

from blockroots_ros.core import (InsufficientDataError, ParameterError, example2_data, fit_armax,
                                 whiteness_test)


def test_bound_is_matlab_resid_99_percent(rng):
    result = whiteness_test(rng.normal(size=(1000, 2)), lags=25)
    assert result.autocorrelation_bound == pytest.approx(2.5758 / np.sqrt(1000), rel=1e-4)
    np.testing.assert_allclose(result.autocorrelation[0], 1.0)


def test_white_noise_passes_and_coloured_noise_fails(rng):
    passed = 0
    for _ in range(40):
        result = whiteness_test(rng.normal(size=(1000, 1)), lags=10)
        passed += bool(result.ljung_box_pvalue[0] > 0.01)
    assert passed >= 36
    white = rng.normal(size=1001)
    coloured = white[1:] + 0.5 * white[:-1]
    result = whiteness_test(coloured, lags=10)
    assert not result.white[0] and result.ljung_box_pvalue[0] < 1e-6


def test_cross_correlation_finds_input_leakage(rng):
    u = rng.normal(size=(1000, 1))
    e = rng.normal(size=(1000, 1))
    leaky = e.copy()
    leaky[2:] += 0.3 * u[:-2]
    assert whiteness_test(e, 10, u).independent.all()
    result = whiteness_test(leaky, 10, u)
    assert not result.independent.all()
    assert np.argmax(np.abs(result.cross_correlation[:, 0, 0])) == 10 + 2  # lag +2


def test_ml_residuals_of_example2_are_white(rng):
    data = example2_data(rng)
    result = fit_armax(data.y, data.u, 2)
    test = whiteness_test(result.residuals[2:], 25, data.u[2:])
    assert np.all(test.ljung_box_pvalue > 0.001)


def test_errors(rng):
    with pytest.raises(InsufficientDataError, match='too few'):
        whiteness_test(rng.normal(size=(20, 1)), lags=25)
    with pytest.raises(InsufficientDataError, match='constant'):
        whiteness_test(np.ones((100, 1)), lags=5)
    with pytest.raises(ValueError, match='lags must be a positive integer'):
        whiteness_test(rng.normal(size=(100, 1)), lags=0)


@pytest.mark.parametrize('keyword, value, message', [
    ('lags', True, 'lags must be a positive integer, got True'),
    ('lags', 10.0, 'lags must be a positive integer, got 10.0'),
    ('confidence', '0.99', r"confidence must be a number in \(0.5, 1\), got '0.99'"),
    ('confidence', 1.0, r'confidence must be a number in \(0.5, 1\), got 1.0'),
])
def test_whiteness_test_refuses_settings_of_the_wrong_kind(keyword, value, message):
    residuals = np.random.default_rng(0).standard_normal((200, 2))
    with pytest.raises(ParameterError, match=f'^{message}$'):
        whiteness_test(residuals, **{keyword: value})
