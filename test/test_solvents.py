import numpy as np
import pytest

from blockroots_ros.core import (
    ConjugatePairError,
    ShapeError,
    SingularVandermondeError,
    UnstableRootsError,
    check_stable,
    group_eigenvalues,
    solvent,
    solvents_from_eigenvalues,
)
from blockroots_ros.core.paper_examples import example1_jet
from conftest import match_error


@pytest.mark.parametrize('order', [1, 2, 3, 4])
def test_solvent_has_the_latent_structure(rng, order):
    eigenvalues = rng.uniform(-1, 1, size=order)
    vectors = rng.normal(size=(order, order))
    root = solvent(eigenvalues, vectors)
    np.testing.assert_allclose(root @ vectors, vectors * eigenvalues, atol=1e-10)


def test_complex_pair_gives_real_solvent(rng):
    value = 0.3 + 0.6j
    vector = rng.normal(size=3) + 1j * rng.normal(size=3)
    vectors = np.column_stack([vector, vector.conj(), rng.normal(size=3)])
    root = solvent([value, np.conj(value), -0.2], vectors)
    assert root.dtype == np.float64
    assert match_error(np.linalg.eigvals(root), [value, np.conj(value), -0.2]) < 1e-12


def test_solvent_errors(rng):
    with pytest.raises(ConjugatePairError, match=r'eigenvalues\[0\].*conjugate is missing'):
        solvent([0.3 + 0.6j, 0.1], np.eye(2))
    vector = np.array([1.0, 1j])
    with pytest.raises(ConjugatePairError, match='latent vectors of a conjugate pair'):
        solvent([0.3 + 0.6j, 0.3 - 0.6j], np.column_stack([vector, vector + 1.0]))
    with pytest.raises(SingularVandermondeError, match='linearly dependent'):
        solvent([0.1, 0.2], np.ones((2, 2)))
    with pytest.raises(ShapeError, match=r'vectors must have shape \(2, 2\), got \(2, 3\)'):
        solvent([0.1, 0.2], np.ones((2, 3)))


def test_example1_solvents_from_printed_vectors():
    jet = example1_jet()
    latent_vectors = jet.C @ jet.V  # v_i = C V_i (NOTES.md), not T_c1 V_i
    groups = [list(group) for group in jet.groups]
    solvents = solvents_from_eigenvalues(
        jet.eigenvalues, 2, vectors=[latent_vectors[:, group] for group in groups],
        groups=groups)
    errors = [np.linalg.norm(computed - printed) / np.linalg.norm(printed)
              for computed, printed in zip(solvents, (jet.S1, jet.S2))]
    print(f'Example 1 solvent errors from printed V: S1 {errors[0]:.2%}, S2 {errors[1]:.2%}')
    assert errors[0] < 0.03 and errors[1] < 0.03
    assert errors[0] < 0.002  # about 0.1 % (NOTES.md)
    # Theorem 1's v_i = T_c1 V_i does not reproduce the printed solvents (NOTES.md).
    from blockroots_ros.core import controllability_transform
    first_row = np.linalg.inv(controllability_transform(jet.A, jet.B))[2:, :]
    wrong = solvent(jet.eigenvalues[[1, 3]], (first_row @ jet.V)[:, [1, 3]])
    assert np.linalg.norm(wrong - jet.S1) / np.linalg.norm(jet.S1) > 0.1


def test_printed_solvent_eigenvalues_are_rounded_differently():
    jet = example1_jet()
    eigenvalues = np.sort(np.linalg.eigvals(jet.S1).real)
    np.testing.assert_allclose(eigenvalues, [-10.0, -2.0], atol=2e-3)
    assert match_error(np.linalg.eigvals(jet.S2), [-40, -3]) < 1e-3


def test_default_grouping_keeps_pairs_together():
    roots = [0.5, 0.2 + 0.3j, -0.1, 0.2 - 0.3j]
    groups = group_eigenvalues(roots, 2)
    assert len(groups) == 2
    np.testing.assert_allclose(groups[0], [0.2 + 0.3j, 0.2 - 0.3j])
    solvents = solvents_from_eigenvalues(roots, 2)
    assert solvents.dtype == np.float64
    np.testing.assert_allclose(solvents[0], [[0.2, -0.3], [0.3, 0.2]], atol=1e-15)
    np.testing.assert_allclose(solvents[1], np.diag([0.5, -0.1]), atol=1e-15)


def test_grouping_errors():
    with pytest.raises(ConjugatePairError, match='m odd'):
        group_eigenvalues([0.1 + 0.2j, 0.1 - 0.2j, 0.3 + 0.1j, 0.3 - 0.1j, 0.2 + 0.4j,
                           0.2 - 0.4j], 3)
    with pytest.raises(ShapeError, match='multiple of m = 2'):
        group_eigenvalues([0.1, 0.2, 0.3], 2)
    with pytest.raises(ShapeError, match='groups must split'):
        solvents_from_eigenvalues([0.1, 0.2, 0.3, 0.4], 2, groups=[[0, 1], [1, 2]])


def test_check_stable():
    check_stable('roots', [0.99, -0.5 + 0.5j])
    with pytest.raises(UnstableRootsError, match='inside the unit circle.*1.2'):
        check_stable('roots', [0.5, 1.2])
