import numpy as np
import pytest

from blockroots_ros.config import config_path, load_parameters
from blockroots_ros.core.arm import ARM, OUTPUT, _step, compare_with_example3, hold_torque
from blockroots_ros.core.arm import linearize_arm
from blockroots_ros.sim import run


def test_hold_torque_keeps_the_arm_at_rest():
    state = np.concatenate([ARM.q0, np.zeros(2)])
    for _ in range(200):
        state = _step(state, hold_torque())
    np.testing.assert_allclose(state, np.concatenate([ARM.q0, np.zeros(2)]), atol=1e-9)


def test_linearisation_is_stable_and_lightly_damped():
    _, _, A_d, _ = linearize_arm()
    moduli = np.sort(np.abs(np.linalg.eigvals(A_d)))
    assert moduli.max() < 1 and moduli.max() > 0.98  # a slow, lightly damped pendulum pair


def test_arm_compared_with_example3():
    """Same structure as Example 3 (two complex pole pairs inside the circle); our
    parameters make it slower and less damped, with another DC gain."""
    facts = compare_with_example3()
    for key in ('arm_poles', 'example3_poles'):
        poles = facts[key]
        assert np.all(np.abs(poles) < 1)
        assert np.sum(np.abs(poles.imag) > 1e-6) == 4  # two conjugate pairs
    print({key: np.round(value, 4).tolist() for key, value in facts.items()})
    assert np.abs(facts['arm_poles']).max() > np.abs(facts['example3_poles']).max()


def _responses(amplitude, steps=300):
    _, _, A_d, B_d = linearize_arm()
    rng = np.random.default_rng(1)
    state = np.concatenate([ARM.q0, np.zeros(2)])
    linear = np.zeros(4)
    nonlinear_out, linear_out = [], []
    for _ in range(steps):
        u = rng.choice([-1.0, 1.0], size=2) * amplitude
        state = _step(state, hold_torque() + u)
        linear = A_d @ linear + B_d @ u
        nonlinear_out.append(OUTPUT @ (state[:2] - ARM.q0))
        linear_out.append(OUTPUT @ linear[:2])
    return np.array(nonlinear_out), np.array(linear_out)


def test_arm_is_nonlinear_where_it_matters():
    small, small_linear = _responses(1e-3)
    large, large_linear = _responses(0.5)
    small_error = np.abs(small - small_linear).max() / np.abs(small_linear).max()
    large_error = np.abs(large - large_linear).max() / np.abs(large_linear).max()
    print(f'linearisation error: {small_error:.2e} at 1 mN m, {large_error:.2%} at 0.5 N m')
    assert small_error < 1e-3
    assert large_error > 0.05
    assert np.abs(large).max() < 1.0  # bounded swings about the operating point


@pytest.mark.parametrize('anfis', [False, True])
def test_self_tuning_on_the_arm(anfis):
    summary = run(load_parameters(config_path('two_link_arm'), {'seed': 0, 'anfis': anfis}),
                  1500)
    assert summary['stable']
    assert summary['xi_final'] < 0.05
    assert len(summary['prediction_error_rms']) == 2


def test_an_arm_that_would_overflow_raises_a_diverged_error_and_does_not_step():
    from blockroots_ros.core import DivergedError
    from blockroots_ros.core.arm import two_link_arm
    arm = two_link_arm(seed=0)
    arm.physical[2:] = 1e300  # joint speeds, rad/s
    before = arm.physical.copy()
    with pytest.raises(DivergedError, match='two_link_arm: the arm simulation overflowed at '
                       'step 0') as error:
        arm.step([0.0, 0.0])
    assert isinstance(error.value, FloatingPointError)  # what it raised before
    np.testing.assert_array_equal(arm.physical, before)
    assert arm.k == 0
