import numpy as np
import pytest

from blockroots_ros.core import DesignError, KalmanFilter, ShapeError, kalman_gain
from blockroots_ros.core.plants import two_link_robot

control = pytest.importorskip('control')


def random_system(rng, size, outputs, inputs=1):
    A = rng.normal(size=(size, size))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    B = rng.normal(size=(size, inputs))
    C = rng.normal(size=(outputs, size))
    G = rng.normal(size=(size, size))
    return A, B, C, G @ G.T / size + 0.01 * np.eye(size), np.eye(outputs) * 0.5


@pytest.mark.parametrize('size, outputs', [(2, 1), (4, 2), (6, 3)])
def test_kalman_gain_equals_dlqe(rng, size, outputs):
    A, _, C, Q, R = random_system(rng, size, outputs)
    result = kalman_gain(A, C, Q, R)
    L, P, _ = control.dlqe(A, np.eye(size), C, Q, R)
    np.testing.assert_allclose(result.L, L, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(result.P, P, rtol=1e-8, atol=1e-10)
    # P is the fixed point of eq. 35.
    gain = result.L
    fixed_point = A @ result.P @ A.T + Q - gain @ C @ result.P @ A.T
    np.testing.assert_allclose(fixed_point, result.P, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize('scale', [1e-12, 1e-6, 1e6])
def test_scaling_the_noise_scales_p_and_keeps_l(rng, scale):
    """Eq. 35 is homogeneous in (Q, R, S): the gain of scaled noise is the same."""
    A, _, C, Q, R = random_system(rng, 4, 2)
    S = 0.1 * rng.normal(size=(4, 2))
    reference = kalman_gain(A, C, Q, R, S)
    scaled = kalman_gain(A, C, scale * Q, scale * R, scale * S)
    np.testing.assert_allclose(scaled.L, reference.L, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(scaled.P / scale, reference.P, rtol=1e-8, atol=1e-10)


def test_the_robot_at_80_db_has_a_steady_state_gain():
    """Seed 27 at 80 dB (|R| = 3.9e-10): scipy's solver failed on the unscaled
    equation ('Reordering of (A, B) failed'), so the plant had no innovations model."""
    plant = two_link_robot(seed=27, snr_db=80.0)
    Q, R, S = plant.noise_covariances
    result = kalman_gain(plant.A, plant.C, Q, R, S)
    innovation = plant.C @ result.P @ plant.C.T + R
    correlation = plant.A @ result.P @ plant.C.T + S
    fixed_point = plant.A @ result.P @ plant.A.T + Q - correlation @ np.linalg.solve(
        innovation, correlation.T)  # eq. 35 with the cross term
    np.testing.assert_allclose(fixed_point, result.P, rtol=1e-7, atol=1e-20)
    assert np.abs(np.linalg.eigvals(plant.A - result.L @ plant.C)).max() < 1.0
    assert plant.innovations_model().noise_cov.shape == (2, 2)


def test_time_varying_filter_converges_to_steady_state(rng):
    A, B, C, Q, R = random_system(rng, 4, 2)
    steady = kalman_gain(A, C, Q, R)
    kalman = KalmanFilter(A, B, C, Q, R, P0=10 * np.eye(4))
    for _ in range(300):
        kalman.step(np.zeros(2), np.zeros(1))
    np.testing.assert_allclose(kalman.P, steady.P, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(kalman.L, steady.L, rtol=1e-8, atol=1e-10)


def test_recursion_equals_batch_conditional_mean(rng):
    """Algorithm 1 against its batch counterpart: Gaussian conditioning on all of y."""
    size, outputs, steps = 3, 2, 6
    A, B, C, Q, R = random_system(rng, size, outputs)
    mean0 = rng.normal(size=size)
    P0 = np.eye(size) * 2.0
    controls = rng.normal(size=(steps, 1))
    # x_k = A^k x_0 + sum_j A^(k-1-j) (B u_j + w_j); stack z = [x_0, w_0.., v_0..]
    dimension = size + steps * size + steps * outputs
    covariance = np.zeros((dimension, dimension))
    covariance[:size, :size] = P0
    for k in range(steps):
        w = size + k * size
        covariance[w:w + size, w:w + size] = Q
        v = size + steps * size + k * outputs
        covariance[v:v + outputs, v:v + outputs] = R
    mean = np.zeros(dimension)
    mean[:size] = mean0

    def state_map(k):
        row = np.zeros((size, dimension))
        row[:, :size] = np.linalg.matrix_power(A, k)
        offset = np.zeros(size)
        for j in range(k):
            power = np.linalg.matrix_power(A, k - 1 - j)
            row[:, size + j * size: size + (j + 1) * size] = power
            offset += power @ B @ controls[j]
        return row, offset

    rows, offsets = [], []
    for k in range(steps):
        row, offset = state_map(k)
        output_row = C @ row
        output_row[:, size + steps * size + k * outputs:
                   size + steps * size + (k + 1) * outputs] = np.eye(outputs)
        rows.append(output_row)
        offsets.append(C @ offset)
    H = np.vstack(rows)
    h = np.concatenate(offsets)
    final_row, final_offset = state_map(steps)
    sample = rng.multivariate_normal(mean, covariance)
    measurements = H @ sample + h
    cross = final_row @ covariance @ H.T
    innovation = H @ covariance @ H.T
    batch_mean = final_row @ mean + final_offset + cross @ np.linalg.solve(
        innovation, measurements - H @ mean - h)
    batch_cov = final_row @ covariance @ final_row.T - cross @ np.linalg.solve(innovation,
                                                                               cross.T)
    kalman = KalmanFilter(A, B, C, Q, R, x0=mean0, P0=P0)
    for k in range(steps):
        kalman.step(measurements[k * outputs:(k + 1) * outputs], controls[k])
    np.testing.assert_allclose(kalman.x, batch_mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(kalman.P, batch_cov, rtol=1e-9, atol=1e-9)


def test_bad_input(rng):
    A, B, C, Q, R = random_system(rng, 3, 2)
    with pytest.raises(ShapeError, match=r'R must have shape \(2, 2\)'):
        kalman_gain(A, C, Q, np.eye(3))
    with pytest.raises(ValueError, match='Q must be symmetric'):
        kalman_gain(A, C, Q + np.triu(np.ones((3, 3)), 1), R)
    with pytest.raises(ValueError, match='R must be positive definite'):
        kalman_gain(A, C, Q, np.zeros((2, 2)))
    kalman = KalmanFilter(A, B, C, Q, R)
    with pytest.raises(ShapeError, match=r'y must have shape \(2,\)'):
        kalman.step(np.zeros(3), np.zeros(1))
    with pytest.raises(ValueError, match='NaN or Inf'):
        kalman.step(np.array([np.nan, 0.0]), np.zeros(1))


def test_riccati_failure_is_a_design_error():
    A = np.diag([2.0, 0.5])
    C = np.array([[0.0, 1.0]])  # the unstable mode is unobservable
    with pytest.raises(DesignError, match='Riccati'):
        kalman_gain(A, C, np.zeros((2, 2)), np.eye(1))
