"""Desired block roots: from eigenvalues (default grouping or latent vectors) or solvents."""

import numpy as np
import pytest

from blockroots_ros.core import (ConjugatePairError, DesiredRoots, NonFiniteError, ParameterError,
                                 ShapeError, SingularVandermondeError, UnstableRootsError,
                                 latent_roots, monic_coefficients, solvent_eigenvalues)
from conftest import match_error, random_roots


@pytest.mark.parametrize('order, degree', [(1, 4), (2, 2), (3, 2), (2, 3)])
@pytest.mark.parametrize('complex_pairs', [0, 1])
def test_eigenvalues_left_to_the_controller_keep_the_poles(rng, order, degree, complex_pairs):
    poles = random_roots(rng, order * degree, complex_pairs)
    desired = DesiredRoots.from_eigenvalues(poles, order)
    assert desired.solvents is None and desired.order == order
    assert match_error(desired.eigenvalues, poles) < 1e-12


@pytest.mark.parametrize('order, degree', [(1, 4), (2, 2), (3, 2), (2, 3)])
@pytest.mark.parametrize('complex_pairs', [0, 1])
def test_unit_latent_vectors_give_real_solvents_with_the_poles(rng, order, degree,
                                                               complex_pairs):
    """Remark 2's default grouping: (l, m, m) solvents whose eigenvalues are the poles
    (real ones for m > 1; scalar conjugate pairs for m = 1), and a real lambda-matrix
    whose latent roots they are too."""
    poles = random_roots(rng, order * degree, complex_pairs)
    desired = DesiredRoots.from_eigenvalues(poles, order, latent='unit')
    assert desired.solvents.shape == (degree, order, order)
    assert order == 1 or np.isrealobj(desired.solvents)
    assert match_error(solvent_eigenvalues(desired.solvents), poles) < 1e-9
    coefficients = monic_coefficients(desired.solvents)
    assert np.isrealobj(coefficients)
    assert match_error(latent_roots(coefficients), poles) < 1e-8
    np.testing.assert_allclose(desired.unit_solvents(), desired.solvents, rtol=0, atol=1e-12)


def test_solvents_round_trip_and_are_copied_as_given(rng):
    solvents = np.array([[[0.8, 0.1], [0.0, 0.7]], [[0.5, -0.2], [0.1, 0.4]]])
    desired = DesiredRoots.from_solvents(solvents)
    np.testing.assert_array_equal(desired.solvents, solvents)
    assert desired.order == 2
    assert match_error(desired.eigenvalues, np.concatenate(
        [np.linalg.eigvals(block) for block in solvents])) < 1e-12


@pytest.mark.parametrize('poles, order, error, message', [
    ([0.9, 0.8, 1.2, 0.5], 2, UnstableRootsError, r'unit circle.*1\.2'),
    ([0.9, 0.8, 0.7], 2, ShapeError, '3 desired poles cannot form solvents of size 2'),
    ([0.5 + 0.1j, 0.4, 0.3, 0.2], 2, ConjugatePairError, 'conjugate'),
    # three complex pairs cannot fill real 3 x 3 solvents (each needs one real root)
    ([0.5 + 0.1j, 0.5 - 0.1j, 0.4 + 0.2j, 0.4 - 0.2j, 0.3 + 0.3j, 0.3 - 0.3j], 3,
     ConjugatePairError, 'cannot group these roots into real 3x3 solvents: with m odd each '
                         'solvent needs a real root'),
])
def test_bad_eigenvalues_are_refused_by_name(poles, order, error, message):
    with pytest.raises(error, match=message):
        DesiredRoots.from_eigenvalues(poles, order)


def test_an_unknown_latent_choice_is_refused():
    with pytest.raises(ParameterError, match="latent must be 'minimum_gain' or 'unit', got "
                                             "'robust'"):
        DesiredRoots.from_eigenvalues([0.9, 0.8, 0.7, 0.6], 2, latent='robust')


@pytest.mark.parametrize('solvents, error, message', [
    (np.zeros((2, 2, 3)), ShapeError, r'desired solvents must have shape \(l, m, m\)'),
    (np.full((2, 2, 2), np.nan), NonFiniteError, 'desired solvents hold NaN or Inf'),
    (np.array([np.eye(2) * 0.5, np.eye(2) * 1.1]), UnstableRootsError, 'unit circle'),
    (np.array([np.eye(2) * 0.5, np.eye(2) * 0.5]), SingularVandermondeError, 'singular'),
])
def test_bad_solvents_are_refused_by_name(solvents, error, message):
    with pytest.raises(error, match=message):
        DesiredRoots.from_solvents(solvents)


@pytest.mark.parametrize('order, message', [
    (True, 'order must be a positive integer .the solvent size m., got True'),
    (2.0, 'order must be a positive integer .the solvent size m., got 2.0'),
    (0, 'order must be a positive integer .the solvent size m., got 0'),
    (-1, 'order must be a positive integer .the solvent size m., got -1'),
])
def test_a_solvent_size_of_the_wrong_kind_is_refused(order, message):
    """``True`` would have been solvents of size 1, and -1 gone through the modulo test."""
    from blockroots_ros.core import group_eigenvalues, solvents_from_eigenvalues
    poles = [0.9, 0.8, 0.7, 0.6]
    for build in (DesiredRoots.from_eigenvalues, solvents_from_eigenvalues, group_eigenvalues):
        with pytest.raises(ParameterError, match=f'^{message}$'):
            build(poles, order)
