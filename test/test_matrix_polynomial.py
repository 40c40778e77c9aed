import numpy as np
import pytest
import scipy.linalg

from blockroots_ros.core import (
    ConjugatePairError,
    ShapeError,
    SingularVandermondeError,
    block_companion,
    block_vandermonde,
    evaluate_left,
    evaluate_right,
    latent_roots,
    monic_coefficients,
    solvents_from_eigenvalues,
)
from conftest import match_error, random_roots


def random_solvents(rng, order, degree, complex_pairs=0):
    roots = random_roots(rng, order * degree, complex_pairs)
    vectors = []
    groups = solvents_from_eigenvalues(roots, order)  # default grouping, then mix vectors
    for _ in groups:
        vectors.append(rng.normal(size=(order, order)))
    return np.array([vector @ group @ np.linalg.inv(vector) for vector, group in
                     zip(vectors, groups)])


@pytest.mark.parametrize('order', [1, 2, 3])
@pytest.mark.parametrize('degree', [2, 3, 4])
@pytest.mark.parametrize('side', ['right', 'left'])
def test_solvents_satisfy_their_polynomial(rng, order, degree, side):
    pairs = 1 if order >= 2 else 0
    solvents = random_solvents(rng, order, degree, pairs)
    coefficients = monic_coefficients(solvents, side)
    assert coefficients.shape == (degree, order, order)
    assert coefficients.dtype == np.float64
    evaluate = evaluate_right if side == 'right' else evaluate_left
    scale = max(np.abs(coefficients).max(), 1.0) * max(np.abs(solvents).max(), 1.0) ** degree
    for matrix in solvents:
        residual = np.abs(evaluate(coefficients, matrix)).max()
        assert residual <= 1e-9 * scale
    assert match_error(latent_roots(coefficients),
                       np.concatenate([np.linalg.eigvals(s) for s in solvents])) < 1e-7


@pytest.mark.parametrize('order, degree', [(1, 2), (2, 2), (2, 3), (3, 2), (3, 4)])
def test_vandermonde_round_trip(rng, order, degree):
    solvents = random_solvents(rng, order, degree)
    coefficients = monic_coefficients(solvents, 'right')
    right = block_vandermonde(solvents, 'right')
    block_diagonal = scipy.linalg.block_diag(*solvents)
    controllable = block_companion(coefficients, 'controllable')
    # The block controllable companion is block-diagonalised by the right Vandermonde.
    np.testing.assert_allclose(controllable @ right, right @ block_diagonal, atol=1e-8)
    left_coefficients = monic_coefficients(solvents, 'left')
    left = block_vandermonde(solvents, 'left')
    observable = block_companion(left_coefficients, 'observable')
    np.testing.assert_allclose(left @ observable, block_diagonal @ left, atol=1e-8)
    # V_L is the block transpose of V_R.
    blocks = right.reshape(degree, order, degree, order)
    np.testing.assert_allclose(left, blocks.transpose(2, 1, 0, 3).reshape(right.shape))


def test_vandermonde_layout():
    first, second = np.diag([1.0, 2.0]), np.diag([3.0, 4.0])
    right = block_vandermonde([first, second], 'right')
    np.testing.assert_array_equal(right[:2, 2:], np.eye(2))
    np.testing.assert_array_equal(right[2:, :2], first)
    left = block_vandermonde([first, second], 'left')
    np.testing.assert_array_equal(left[:2, 2:], first)
    np.testing.assert_array_equal(left[2:, :2], np.eye(2))


def test_complex_scalar_solvents_in_pairs_give_real_polynomial():
    value = 0.5 + 0.4j
    coefficients = monic_coefficients(np.array([value, np.conj(value)]).reshape(2, 1, 1))
    np.testing.assert_allclose(coefficients.ravel(), [-1.0, abs(value) ** 2], atol=1e-14)


def test_repeated_solvents_are_singular():
    solvent = np.array([[0.5, 0.1], [0.0, 0.3]])
    with pytest.raises(SingularVandermondeError, match='singular'):
        monic_coefficients([solvent, solvent])


def test_complex_solvent_without_conjugate():
    with pytest.raises(ConjugatePairError, match='conjugate'):
        monic_coefficients(np.array([0.5 + 0.4j, 0.2]).reshape(2, 1, 1))


@pytest.mark.parametrize('bad, message', [
    (np.zeros((2, 2, 3)), r'shape \(l, m, m\)'),
    (np.zeros((0, 2, 2)), r'l >= 1'),
    (np.full((2, 2, 2), np.nan), 'NaN or Inf'),
])
def test_bad_solvent_stacks(bad, message):
    with pytest.raises(ValueError, match=message):
        monic_coefficients(bad)


def test_bad_side_and_form():
    with pytest.raises(ValueError, match='side'):
        block_vandermonde(np.eye(2)[None], side='up')
    with pytest.raises(ValueError, match='form'):
        block_companion(np.eye(2)[None], form='diagonal')
    with pytest.raises(ShapeError, match=r'X must have shape \(2, 2\)'):
        evaluate_right(np.eye(2)[None], np.eye(3))
