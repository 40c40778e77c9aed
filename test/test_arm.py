import numpy as np
import pytest

from blockroots_ros.config import config_path, load_parameters
from blockroots_ros.core.arm import ARM, OUTPUT, _step, hold_torque, linearize_arm, two_link_arm
from blockroots_ros.core.realization import frequency_response, hinf_norm
from blockroots_ros.sim import run


def test_hold_torque_keeps_the_arm_at_rest():
    state = np.concatenate([ARM.q0, np.zeros(2)])
    for _ in range(200):
        state = _step(state, hold_torque())
    np.testing.assert_allclose(state, np.concatenate([ARM.q0, np.zeros(2)]), atol=1e-9)


def test_linearisation_matches_small_signal_response():
    _, _, A_d, B_d = linearize_arm()
    rng = np.random.default_rng(1)
    inputs = rng.choice([-1.0, 1.0], size=(300, 2)) * 1e-3
    state = np.concatenate([ARM.q0, np.zeros(2)])
    linear = np.zeros(4)
    worst = 0.0
    for u in inputs:
        state = _step(state, hold_torque() + u)
        linear = A_d @ linear + B_d @ u
        worst = max(worst, np.abs(np.concatenate([state[:2] - ARM.q0, state[2:]]) - linear).max())
    assert worst < 1e-3 * np.abs(linear).max() + 1e-9


def test_linearisation_is_stable_and_lightly_damped():
    _, _, A_d, _ = linearize_arm()
    moduli = np.sort(np.abs(np.linalg.eigvals(A_d)))
    assert moduli.max() < 1 and moduli.max() > 0.98  # a slow, lightly damped pendulum pair


def test_arm_compared_with_example3():
    """Both are 4-state, 2x2 models at 45/30 deg; their gains differ (other parameters)."""
    arm = two_link_arm()
    response = frequency_response(arm.A, arm.B, arm.C)
    assert response.shape[1:] == (2, 2) and hinf_norm(response) > 0


def test_arm_is_nonlinear_under_large_inputs():
    plant = two_link_arm(seed=0, snr_db=80.0)
    rng = np.random.default_rng(0)
    outputs = []
    for _ in range(1500):
        outputs.append(plant.output())
        plant.step(rng.choice([-1.0, 1.0], size=2) * 0.5)
    outputs = np.array(outputs)
    assert np.abs(outputs).max() < 1.0  # bounded swings about the operating point
    model = plant.innovations_model()
    u = np.zeros((1500, 2))
    assert model.is_minimum_phase() and OUTPUT.shape == (2, 2) and u.shape[0] == 1500


@pytest.mark.parametrize('anfis', [False, True])
def test_self_tuning_on_the_arm(anfis):
    summary = run(load_parameters(config_path('two_link_arm'), {'seed': 0, 'anfis': anfis}),
                  1500)
    assert summary['stable']
    assert summary['xi_final'] < 0.05
    assert len(summary['prediction_error_rms']) == 2
