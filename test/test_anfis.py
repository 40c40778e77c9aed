import numpy as np
import pytest

from blockroots_ros.core import ParameterError, ShapeError, StepOrderError
from blockroots_ros.core.anfis import Anfis, mackey_glass_dataset, ndei


@pytest.mark.parametrize('mf', ['gbell', 'gauss'])
def test_jang_mackey_glass_prediction(mf):
    """Jang (1993): tau = 17, 4 inputs, 2 MFs each (16 rules), 500/500 points, NDEI 0.007."""
    X_train, y_train, X_test, y_test = mackey_glass_dataset()
    model = Anfis(4, 2, mf)
    assert len(model.rules) == 16
    history = model.fit(X_train, y_train, epochs=500, step_size=0.01)
    score = ndei(y_test, model.predict(X_test))
    print(f'{mf}: test NDEI {score:.4f} (paper 0.007), train RMSE {history.rmse.min():.5f}')
    assert score <= 1.5 * 0.007
    assert history.rmse.min() < history.rmse[0]


@pytest.mark.parametrize('mf', ['gbell', 'gauss'])
def test_premise_gradient_matches_finite_differences(rng, mf):
    X = rng.uniform(-1, 1, size=(60, 2))
    y = np.sin(2 * X[:, 0]) * X[:, 1]
    model = Anfis(2, 3, mf)
    model.initialise(X)
    model.premise = model.premise * (1 + 0.1 * rng.standard_normal(model.premise.shape))
    model.consequents = rng.normal(size=model.consequents.shape)
    gradient, _ = model._premise_gradient(X, y)

    def loss():
        return 0.5 * np.sum((model.predict(X) - y) ** 2)

    numeric = np.zeros_like(gradient)
    for index in np.ndindex(model.premise.shape):
        base = model.premise[index]
        model.premise[index] = base + 1e-6
        upper = loss()
        model.premise[index] = base - 1e-6
        lower = loss()
        model.premise[index] = base
        numeric[index] = (upper - lower) / 2e-6
    np.testing.assert_allclose(gradient, numeric, rtol=1e-4, atol=1e-7)


def test_forward_pass_consequents_are_least_squares(rng):
    X = rng.uniform(-1, 1, size=(80, 2))
    y = X[:, 0] ** 2 - X[:, 1]
    model = Anfis(2, 2)
    model.fit(X, y, epochs=1)
    *_, normalised, regressor = model._layers(X)
    design = (normalised[:, :, None] * regressor[:, None, :]).reshape(80, -1)
    residual = design @ model.consequents.ravel() - y
    np.testing.assert_allclose(design.T @ residual, 0.0, atol=1e-9)


def test_online_rls_consequents_equal_the_batch_least_squares(rng):
    X = rng.uniform(-1, 1, size=(400, 2))
    y = np.tanh(X[:, 0] + 0.5 * X[:, 1])
    online = Anfis(2, 2)
    online.initialise(X)
    premise = online.premise.copy()
    for x, target in zip(X, y):
        online.partial_fit(x, target, step_size=0.0)  # consequents only
    batch = Anfis(2, 2)
    batch.initialise(X)
    batch.premise = premise
    *_, normalised, regressor = batch._layers(X)
    batch._least_squares(normalised, regressor, y)
    np.testing.assert_allclose(online.consequents, batch.consequents, rtol=1e-3, atol=1e-4)


def test_online_learning_improves_the_fit(rng):
    X = rng.uniform(-1, 1, size=(2000, 2))
    y = np.sin(np.pi * X[:, 0]) * np.cos(X[:, 1])
    final = {}
    for step_size in (0.0, 1e-2):
        model = Anfis(2, 3)
        model.initialise(X)
        errors = [abs(model.partial_fit(x, t, step_size=step_size)) for x, t in zip(X, y)]
        assert np.mean(errors[-200:]) < 0.5 * np.mean(errors[:200])
        final[step_size] = np.sqrt(np.mean((model.predict(X) - y) ** 2))
    assert final[1e-2] < 0.8 * final[0.0]  # the premise (backward pass) learning helps


def test_bad_input():
    with pytest.raises(ValueError, match="'gbell' or 'gauss'"):
        Anfis(2, 2, 'triangle')
    with pytest.raises(ValueError, match='rules must be'):
        Anfis(2, 2, rules=[[0, 2]])
    model = Anfis(3, 2)
    with pytest.raises(ShapeError, match=r'X must have shape \(N, 3\)'):
        model.fit(np.zeros((10, 2)), np.zeros(10))
    with pytest.raises(StepOrderError, match='not been fitted'):
        model.predict(np.zeros((1, 3)))
    with pytest.raises(StepOrderError, match=r'call initialise\(X\) .* first'):
        model.partial_fit(np.zeros(3), 0.0)


@pytest.mark.parametrize('arguments, message', [
    ({'n_inputs': True}, 'n_inputs must be a positive integer, got True'),
    ({'n_inputs': 2.0}, 'n_inputs must be a positive integer, got 2.0'),
    ({'n_inputs': 2, 'n_mfs': 0}, 'n_mfs must be a positive integer, got 0'),
    ({'n_inputs': 2, 'forgetting': 0.0}, r'forgetting must be a number in \(0, 1\], got 0.0'),
    ({'n_inputs': 2, 'forgetting': '1'}, r"forgetting must be a number in \(0, 1\], got '1'"),
])
def test_anfis_refuses_settings_of_the_wrong_kind(arguments, message):
    with pytest.raises(ParameterError, match=f'^{message}$'):
        Anfis(**arguments)


@pytest.mark.parametrize('arguments, message', [
    ({'enabled': 'no'}, "enabled must be True or False, got 'no'"),
    ({'n_mfs': 2.5}, 'n_mfs must be a positive integer, got 2.5'),
    ({'step_size': 0.0}, 'step_size must be a positive number, got 0.0'),
])
def test_the_anfis_identifier_refuses_settings_of_the_wrong_kind(arguments, message):
    from blockroots_ros.core import AnfisArmax, RecursiveArmax
    with pytest.raises(ParameterError, match=f'^{message}$'):
        AnfisArmax(RecursiveArmax(2, 2, 2), **arguments)
    identifier = AnfisArmax(RecursiveArmax(2, 2, 2), enabled=True)
    with pytest.raises(ParameterError, match='^enabled must be True or False, got 1$'):
        identifier.enabled = 1
    assert identifier.enabled is True
