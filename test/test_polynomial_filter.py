import numpy as np
import pytest

from blockroots_ros.core import (
    ShapeError,
    inverse_polynomial_filter,
    latent_roots,
    polynomial_filter,
    spectral_radius,
)
from blockroots_ros.core.polynomial_filter import (
    determinant_adjugate,
    inverse_polynomial_filter_recursive,
)


def stable_polynomial(rng, order, size, radius=0.9):
    coefficients = rng.normal(size=(order, size, size)) * 0.4
    while spectral_radius(coefficients) > radius:
        coefficients *= 0.9 ** np.arange(1, order + 1)[:, None, None]
    return coefficients


@pytest.mark.parametrize('size', [1, 2, 3, 4])
@pytest.mark.parametrize('order', [1, 2, 3])
def test_inverse_filter_equals_the_recursion(rng, size, order):
    coefficients = stable_polynomial(rng, order, size)
    x = rng.normal(size=(300, size, 3))
    fast = inverse_polynomial_filter(coefficients, x)
    slow = inverse_polynomial_filter_recursive(coefficients, x)
    np.testing.assert_allclose(fast, slow, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(polynomial_filter(coefficients, fast), x, atol=1e-11)


def test_determinant_and_adjugate(rng):
    coefficients = stable_polynomial(rng, 2, 3)
    factors = determinant_adjugate(coefficients)
    for z in (0.3, -0.7 + 0.2j, 1.1):
        value = np.eye(3) + sum(c * z ** (i + 1) for i, c in enumerate(coefficients))
        determinant = np.polyval(factors.determinant[::-1], z)
        adjugate = sum(a * z ** i for i, a in enumerate(factors.adjugate))
        np.testing.assert_allclose(determinant, np.linalg.det(value), rtol=1e-10)
        np.testing.assert_allclose(adjugate @ value, determinant * np.eye(3), atol=1e-10)


def test_non_monic_filter_is_a_delay(rng):
    B = rng.normal(size=(2, 2, 3))
    u = rng.normal(size=(50, 3))
    out = polynomial_filter(B, u, monic=False)
    expected = np.zeros((50, 2))
    expected[1:] += u[:-1] @ B[0].T
    expected[2:] += u[:-2] @ B[1].T
    np.testing.assert_allclose(out, expected, atol=1e-13)


def test_spectral_radius_matches_latent_roots(rng):
    coefficients = rng.normal(size=(2, 2, 2))
    assert spectral_radius(coefficients) == pytest.approx(
        np.abs(latent_roots(coefficients)).max(), rel=1e-12)
    with pytest.raises(ShapeError, match=r'coefficients must have shape \(l, p, p\) with '
                                         r'l >= 1, got \(4, 4\)'):
        spectral_radius(np.eye(4))  # a matrix is not a stack of coefficients


def test_bad_sequence_shape():
    with pytest.raises(ShapeError, match=r'x must have shape \(N, 2, ...\)'):
        inverse_polynomial_filter(np.zeros((1, 2, 2)), np.zeros((10, 3)))
