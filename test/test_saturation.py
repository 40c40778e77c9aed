import numpy as np
import pytest

from blockroots_ros.core import ShapeError
from blockroots_ros.core.saturation import (
    PROTECT_TIE_BREAK,
    UnstableModes,
    protect_unstable_modes,
    scale_into_limits,
    unstable_left_basis,
)

LOW, HIGH = np.array([-1.0, -2.0]), np.array([1.0, 2.0])


def random_system(rng, unstable, size=4, inputs=2):
    """``(A, B)`` with the given eigenvalues outside the unit circle, the rest inside."""
    stable = rng.uniform(-0.9, 0.9, size - len(unstable))
    blocks = []
    for value in unstable:
        if np.iscomplex(value):
            if value.imag > 0:
                blocks.append(np.array([[value.real, value.imag], [-value.imag, value.real]]))
        else:
            blocks.append(np.array([[value.real]]))
    blocks += [np.array([[value]]) for value in stable]
    diagonal = np.zeros((size, size))
    start = 0
    for block in blocks:
        diagonal[start:start + len(block), start:start + len(block)] = block
        start += len(block)
    basis = rng.standard_normal((size, size))
    A = basis @ diagonal @ np.linalg.inv(basis)
    return A, rng.standard_normal((size, inputs))


@pytest.mark.parametrize('u, expected', [
    ([0.5, 1.0], [0.5, 1.0]),       # within the limits: unchanged
    ([2.0, 1.0], [1.0, 0.5]),       # the first input limits the scale
    ([-0.5, -8.0], [-0.125, -2.0]),  # the second
])
def test_scale_into_limits_keeps_the_direction(u, expected):
    np.testing.assert_allclose(scale_into_limits(u, LOW, HIGH), expected, rtol=1e-12)


def test_scale_into_limits_clips_to_limits_that_exclude_zero():
    scaled = scale_into_limits([1.0, 8.0], [0.5, -2.0], [1.0, 2.0])
    np.testing.assert_allclose(scaled, [0.5, 2.0], rtol=1e-12)  # s = 1/4, then clipped up


@pytest.mark.parametrize('unstable', [[1.05], [1.2, -1.1], [1.02 + 0.3j, 1.02 - 0.3j]])
def test_unstable_left_basis_spans_the_left_unstable_subspace(rng, unstable):
    A, _ = random_system(rng, unstable)
    W = unstable_left_basis(A)
    assert W.shape == (len(unstable), 4)
    np.testing.assert_allclose(np.linalg.norm(W, axis=1), 1.0, rtol=1e-12)
    M = W @ A @ np.linalg.pinv(W)  # W A = M W on an invariant subspace
    np.testing.assert_allclose(M @ W, W @ A, atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(M)),
                               np.sort_complex(np.array(unstable, dtype=complex)), atol=1e-9)


def test_a_stable_system_has_no_unstable_modes(rng):
    A, B = random_system(rng, [])
    assert unstable_left_basis(A) is None
    assert UnstableModes.of(A, B) is None


def test_the_scaled_input_stands_while_the_unstable_mode_does_not_grow(rng):
    A, B = random_system(rng, [1.05])
    modes = UnstableModes.of(A, B)
    x = rng.standard_normal(4)
    # a u that pulls z = W x back: a large multiple of the z-decreasing direction
    z = modes.W @ x
    u = -30.0 * np.sign(z[0]) * np.sign(modes.WB[0]) * np.array([1.0, 2.0])
    scaled = scale_into_limits(u, LOW, HIGH)
    assert np.linalg.norm(modes.WA @ x + modes.WB @ scaled) <= np.linalg.norm(z)
    result = protect_unstable_modes(x, u, modes, LOW, HIGH)
    assert not result.protected
    np.testing.assert_allclose(result.u, scaled, rtol=1e-12)


@pytest.mark.parametrize('unstable', [[1.05], [1.2, -1.1], [1.02 + 0.3j, 1.02 - 0.3j]])
def test_the_protected_input_holds_the_unstable_modes_back_most(rng, unstable):
    A, B = random_system(rng, unstable)
    modes = UnstableModes.of(A, B)
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 201), np.linspace(-2, 2, 201)), -1)
    grid = grid.reshape(-1, 2)
    protected = 0
    for _ in range(20):
        x = 3.0 * rng.standard_normal(4)
        u = 50.0 * rng.standard_normal(2)  # far beyond the limits
        result = protect_unstable_modes(x, u, modes, LOW, HIGH)
        assert np.all(result.u >= LOW) and np.all(result.u <= HIGH)
        following = np.linalg.norm(modes.WA @ x + modes.WB @ result.u)
        scaled = scale_into_limits(u, LOW, HIGH)
        if not result.protected:
            np.testing.assert_allclose(result.u, scaled, rtol=1e-12)
            continue
        protected += 1
        assert following < np.linalg.norm(modes.WA @ x + modes.WB @ scaled)
        # no input within the limits pulls z back further (a grid as the oracle),
        # up to the tie-break's pull towards u
        best = np.linalg.norm(modes.WA @ x + grid @ modes.WB.T, axis=1).min()
        slack = 2 * PROTECT_TIE_BREAK * np.linalg.norm(modes.WB) * np.linalg.norm(u)
        assert following <= best + 0.02 * np.linalg.norm(modes.WB) + slack
    assert protected >= 10  # the draws exercise the protected input (12, 19 and 16 of 20)


def test_among_equal_holds_the_nearest_input_to_u_is_taken():
    # one unstable mode reached by the first input only: the second is free to follow u
    A = np.diag([1.1, 0.5])
    B = np.array([[1.0, 0.0], [0.0, 1.0]])
    modes = UnstableModes.of(A, B)
    x = np.array([0.5, 0.0])  # z(k+1) = 0.55 + u_1: u_1 = -0.55 holds it at 0
    result = protect_unstable_modes(x, [5.0, -1.5], modes, LOW, HIGH)
    assert result.protected  # scaled, u_1 = 1.0 would push z to 1.55
    # the tie-break moves u_1 from -0.55 towards 5 by about rho^2 (5 + 0.55) = 5.5e-6
    np.testing.assert_allclose(result.u, [-0.55, -1.5], atol=1e-5)


@pytest.mark.parametrize('term, protected, expected', [
    (None, False, [-0.2, 2.0]),  # z(k+1) = 0.55 - 0.2 = 0.35 <= z(k) = 0.5: scaled u stands
    ([0.3, 0.0], True, [-0.85, 2.0]),  # 0.55 + 0.3 - 0.2 = 0.65 > 0.5: u_1 holds z at 0
    ([-0.3, 0.0], False, [-0.2, 2.0]),  # 0.05: the innovation pulls z back itself
])
def test_the_innovation_term_is_part_of_the_prediction(term, protected, expected):
    # x_bar(k+1) = A x + B u + L_o e(k) (eq. 40); the unstable mode is z = x_1
    modes = UnstableModes.of(np.diag([1.1, 0.5]), np.eye(2))
    result = protect_unstable_modes([0.5, 0.0], [-0.4, 4.0], modes, LOW, HIGH, term)
    assert result.protected == protected
    np.testing.assert_allclose(result.u, expected, atol=1e-5)


def test_bad_shapes_are_named():
    A = np.diag([1.1, 0.5])
    with pytest.raises(ShapeError, match=r'A must be a square matrix, got shape \(2, 3\)'):
        UnstableModes.of(np.ones((2, 3)), np.eye(2))
    with pytest.raises(ShapeError, match=r'B must have shape \(2, any\), got \(3, 2\)'):
        UnstableModes.of(A, np.ones((3, 2)))
    modes = UnstableModes.of(A, np.eye(2))
    with pytest.raises(ShapeError, match=r'x must have shape \(2,\), got \(3,\)'):
        protect_unstable_modes(np.zeros(3), [0.0, 0.0], modes, LOW, HIGH)
    with pytest.raises(ShapeError, match=r'u_max must have shape \(2,\), got \(3,\)'):
        protect_unstable_modes(np.zeros(2), [0.0, 0.0], modes, LOW, [1.0, 1.0, 1.0])
    with pytest.raises(ShapeError, match=r'innovation_term must have shape \(2,\), got \(1,\)'):
        protect_unstable_modes(np.zeros(2), [0.0, 0.0], modes, LOW, HIGH, [1.0])
