import itertools

import numpy as np
import pytest
import scipy.linalg

from blockroots_ros.core import (
    block_vandermonde,
    ConjugatePairError,
    DesignError,
    NonFiniteError,
    NotBlockObservableError,
    ShapeError,
    SingularVandermondeError,
    controllability_transform,
    feedback_gain,
    feedforward_gain,
    observability_transform,
    observable_realization,
    observer_gain,
    pole_distance,
    solvent_eigenvalues,
    solvents_from_eigenvalues,
)
from blockroots_ros.core.paper_examples import example1_jet, example3_robot
from conftest import match_error, random_roots

control = pytest.importorskip('control')


# ---------------------------------------------------------------- Example 1 (jet)

def test_example1_observer_gain():
    jet = example1_jet()
    L = observer_gain(jet.A, jet.C, [jet.S1, jet.S2])
    T = observability_transform(jet.A, jet.C)
    np.testing.assert_allclose(np.linalg.solve(T, L), jet.L_o, rtol=0, atol=0.01)
    # The printed (rounded) solvents carry eigenvalues within 2e-4 of the design.
    assert match_error(np.linalg.eigvals(jet.A - L @ jet.C), [-40, -10, -3, -2]) < 1e-4


def test_example1_observer_from_printed_vectors_places_exactly():
    jet = example1_jet()
    latent_vectors = jet.C @ jet.V
    groups = [list(group) for group in jet.groups]
    solvents = solvents_from_eigenvalues(
        jet.eigenvalues, 2, vectors=[latent_vectors[:, g] for g in groups], groups=groups)
    L = observer_gain(jet.A, jet.C, solvents)
    assert match_error(np.linalg.eigvals(jet.A - L @ jet.C), [-40, -10, -3, -2]) < 1e-10


def test_example1_eq21_as_printed_places_the_same_roots_with_another_gain():
    jet = example1_jet()
    right = observer_gain(jet.A, jet.C, [jet.S1, jet.S2], side='right')
    left = observer_gain(jet.A, jet.C, [jet.S1, jet.S2], side='left')
    assert np.abs(left - right).max() > 1.0
    assert match_error(np.linalg.eigvals(jet.A - left @ jet.C),
                       solvent_eigenvalues([jet.S1, jet.S2])) < 1e-9


# ---------------------------------------------------------------- Example 3 (robot)

@pytest.fixture
def robot_model():
    robot = example3_robot()
    return robot, observable_realization(robot.A_hat, robot.B_hat)


def test_example3_paper_feedback_gain(robot_model):
    robot, form = robot_model
    F = feedback_gain(form.A, form.B, [robot.S1, robot.S2], method='paper')
    np.testing.assert_allclose(F, robot.F_FB, rtol=0, atol=1e-3)
    # ...but eq. 45 on the observer form does not place the block roots (NOTES.md).
    placed = np.linalg.eigvals(form.A - form.B @ F)
    assert match_error(placed, [0.2114, 0.8594, 0.712 + 0.052j, 0.712 - 0.052j]) < 1e-3
    assert match_error(placed, robot.eigenvalues) > 0.1


def test_example3_paper_method_with_C_maps_back(rng, robot_model):
    robot, form = robot_model
    T = rng.normal(size=(4, 4))
    A, B, C = T @ form.A @ np.linalg.inv(T), T @ form.B, form.C @ np.linalg.inv(T)
    F = feedback_gain(A, B, [robot.S1, robot.S2], method='paper', C=C)
    expected = feedback_gain(form.A, form.B, [robot.S1, robot.S2], method='paper')
    np.testing.assert_allclose(F @ observability_transform(A, C), expected, atol=1e-8)


def test_example3_feedforward_gain(robot_model):
    robot, form = robot_model
    F_FF = feedforward_gain(form.A, form.B, form.C, robot.F_FB)
    np.testing.assert_allclose(F_FF, robot.F_FF, rtol=0, atol=2e-3)


def test_example3_controllable_method_places_the_roots(robot_model, record_property):
    robot, form = robot_model
    K = feedback_gain(form.A, form.B, [robot.S1, robot.S2])
    placed = np.linalg.eigvals(form.A - form.B @ K)
    assert match_error(placed, solvent_eigenvalues([robot.S1, robot.S2])) < 1e-8
    assert match_error(placed, robot.eigenvalues) < 1e-3  # the printed S_i are rounded
    norm = float(np.linalg.norm(K))
    record_property('example3_gain_norm', norm)
    print(f'Example 3 correct feedback gain: |K|_F = {norm:.4g}')
    assert 1e3 < norm < 1e5  # "gains of order 1e4" (NOTES.md)
    # unit DC gain with the feedforward of eq. 48
    F_FF = feedforward_gain(form.A, form.B, form.C, K)
    closed = form.A - form.B @ K
    dc = form.C @ np.linalg.solve(np.eye(4) - closed, form.B @ F_FF)
    np.testing.assert_allclose(dc, np.eye(2), atol=1e-6)


# ---------------------------------------------------------------- properties

def random_case(rng, order, degree, complex_pairs):
    size = order * degree
    A = rng.normal(size=(size, size)) / np.sqrt(size)
    B = rng.normal(size=(size, order))
    roots = random_roots(rng, size, complex_pairs)
    solvents = solvents_from_eigenvalues(roots, order)
    vectors = [rng.normal(size=(order, order)) for _ in range(degree)]
    if order > 1:
        solvents = np.array([v @ s @ np.linalg.inv(v) for v, s in zip(vectors, solvents)])
    return A, B, roots, solvents


def placement_tolerance(closed_loop):
    """1e-8, or the eigen-solver's own accuracy on this matrix if that is coarser.

    A backward-stable eigen-solver returns eigenvalues within about
    ``eps * kappa * |M|`` of the exact ones, ``kappa`` their condition number;
    no gain, however exact, can be checked more finely than that.
    """
    values, left, right = scipy.linalg.eig(closed_loop, left=True)
    kappa = max(np.linalg.norm(left[:, i]) * np.linalg.norm(right[:, i])
                / abs(left[:, i].conj() @ right[:, i]) for i in range(values.size))
    return max(1e-8, 100 * np.finfo(float).eps * kappa * np.linalg.norm(closed_loop))


@pytest.mark.parametrize('order', [1, 2, 3])
@pytest.mark.parametrize('degree', [2, 3, 4])
@pytest.mark.parametrize('complex_pairs', [0, 1])
@pytest.mark.parametrize('side', ['right', 'left'])
def test_feedback_and_observer_place_roots(rng, order, degree, complex_pairs, side):
    """eig(A - B K) and eig(A - L C) are the requested roots, within 1e-8 relative.

    Checked wherever cond(T) < 1e6 and the solvents' block Vandermonde has
    cond < 1e4; above those the result degrades gracefully (see the benchmark).
    """
    checked = 0
    for _ in range(6):
        A, B, roots, solvents = random_case(rng, order, degree, complex_pairs)
        if np.linalg.cond(block_vandermonde(solvents, side)) >= 1e4:
            continue
        if np.linalg.cond(controllability_transform(A, B)) < 1e6:
            K = feedback_gain(A, B, solvents, side=side)
            assert K.shape == (order, order * degree)
            closed = A - B @ K
            assert match_error(np.linalg.eigvals(closed), roots) < placement_tolerance(closed)
            checked += 1
        C = B.T  # p = m outputs
        if np.linalg.cond(observability_transform(A, C)) < 1e6:
            L = observer_gain(A, C, solvents, side=side)
            assert L.shape == (order * degree, order)
            closed = A - L @ C
            assert match_error(np.linalg.eigvals(closed), roots) < placement_tolerance(closed)
            checked += 1
    assert checked >= 6, 'too few well-conditioned random systems were drawn'


@pytest.mark.parametrize('degree', [2, 3, 4, 5])
@pytest.mark.parametrize('complex_pairs', [0, 1, 2])
def test_single_input_equals_python_control(rng, degree, complex_pairs):
    if 2 * complex_pairs > degree:
        pytest.skip('more complex roots than states')
    A, B, roots, solvents = random_case(rng, 1, degree, complex_pairs)
    K = feedback_gain(A, B, solvents)
    np.testing.assert_allclose(K.ravel(), np.ravel(control.acker(A, B, roots)), rtol=1e-7,
                               atol=1e-9)
    np.testing.assert_allclose(K.ravel(), np.ravel(control.place(A, B, roots)), rtol=1e-6,
                               atol=1e-8)
    C = B.T
    L = observer_gain(A, C, solvents)
    np.testing.assert_allclose(L.ravel(), np.ravel(control.acker(A.T, C.T, roots)), rtol=1e-7,
                               atol=1e-9)


def test_feedforward_gives_unit_dc_gain(rng):
    A, B, roots, solvents = random_case(rng, 2, 2, 0)
    C = rng.normal(size=(2, 4))
    K = feedback_gain(A, B, solvents)
    F_FF = feedforward_gain(A, B, C, K)
    dc = C @ np.linalg.solve(np.eye(4) - A + B @ K, B) @ F_FF
    np.testing.assert_allclose(dc, np.eye(2), atol=1e-9)


# ---------------------------------------------------------------- bad input

@pytest.fixture
def good():
    robot = example3_robot()
    form = observable_realization(robot.A_hat, robot.B_hat)
    return form.A, form.B, form.C, np.array([robot.S1, robot.S2])


def test_bad_shapes(good):
    A, B, C, solvents = good
    with pytest.raises(ShapeError, match='A must be a square matrix'):
        feedback_gain(A[:3], B, solvents)
    with pytest.raises(ShapeError, match=r'B must have shape \(4, any\), got \(3, 2\)'):
        feedback_gain(A, B[:3], solvents)
    with pytest.raises(ShapeError, match=r'solvents must have shape \(2, 2, 2\)'):
        observer_gain(A, C, solvents[:1])
    with pytest.raises(ShapeError, match=r'K must have shape \(2, 4\), got \(2, 3\)'):
        feedforward_gain(A, B, C, np.zeros((2, 3)))
    with pytest.raises(ShapeError, match='as many outputs as inputs'):
        feedforward_gain(A, B, C[:1], np.zeros((2, 4)))


def test_non_finite(good):
    A, B, C, solvents = good
    A = A.copy()
    A[0, 0] = np.nan
    with pytest.raises(NonFiniteError, match='A holds 1 NaN or Inf'):
        observer_gain(A, C, solvents)
    with pytest.raises(NonFiniteError, match='solvents holds'):
        feedback_gain(good[0], B, np.full((2, 2, 2), np.inf))


def test_not_block_observable(good):
    _, _, _, solvents = good
    A = np.diag([0.1, 0.2, 0.3, 0.4])
    C = np.array([[1.0, 1.0, 0, 0], [2.0, 2.0, 0, 0]])
    with pytest.raises(NotBlockObservableError, match='not block observable'):
        observer_gain(A, C, solvents)


def test_repeated_solvents(good):
    A, B, C, solvents = good
    with pytest.raises(SingularVandermondeError, match='repeat'):
        feedback_gain(A, B, [solvents[0], solvents[0]])
    with pytest.raises(SingularVandermondeError, match='repeat'):
        observer_gain(A, C, [solvents[0], solvents[0]])
    with pytest.raises(SingularVandermondeError, match='left block Vandermonde .* repeat'):
        feedback_gain(A, B, [solvents[0], solvents[0]], method='paper', C=C)


def test_complex_roots_without_conjugate(good):
    A, B, _, _ = good
    with pytest.raises(ConjugatePairError, match='conjugate'):
        solvents_from_eigenvalues([0.5 + 0.1j, 0.2, 0.3, 0.4], 2)
    single = np.array([[[0.5 + 0.2j]], [[0.3]]])
    with pytest.raises(ConjugatePairError, match='conjugate'):
        feedback_gain(np.diag([0.1, 0.2]), np.ones((2, 1)), single)


def test_singular_dc_gain():
    A = np.diag([0.5, 0.5])
    B = np.eye(2)
    C = np.array([[1.0, 0.0], [1.0, 0.0]])
    with pytest.raises(DesignError, match='DC gain'):
        feedforward_gain(A, B, C, np.zeros((2, 2)))


def test_unknown_method(good):
    A, B, _, solvents = good
    with pytest.raises(ValueError, match="method must be 'controllable' or 'paper'"):
        feedback_gain(A, B, solvents, method='ackermann')


# ---------------------------------------------------------------- pole_distance

def _brute_force_pole_distance(got, wanted):
    """The largest distance of the pairing with the least total distance, by enumeration."""
    best = min(itertools.permutations(range(len(wanted))),
               key=lambda order: sum(abs(got[i] - wanted[j]) for i, j in enumerate(order)))
    return max(abs(got[i] - wanted[j]) for i, j in enumerate(best))


@pytest.mark.parametrize('size', [1, 2, 4, 6])
def test_pole_distance_is_the_largest_gap_of_the_best_pairing(rng, size):
    wanted = rng.uniform(-1, 1, size) + 1j * rng.uniform(-1, 1, size)
    got = rng.permutation(wanted) + 0.05 * (rng.standard_normal(size)
                                            + 1j * rng.standard_normal(size))
    np.testing.assert_allclose(pole_distance(got, wanted),
                               _brute_force_pole_distance(got, wanted), rtol=1e-12, atol=0)


def test_pole_distance_counts_multiplicities(rng):
    wanted = np.array([0.9, 0.9, 0.5 + 0.2j, 0.5 - 0.2j])
    assert pole_distance(rng.permutation(wanted), wanted) == 0.0
    # the same values with another multiplicity are not the same set
    np.testing.assert_allclose(pole_distance([0.9, 0.5, 0.5 + 0.2j, 0.5 - 0.2j], wanted), 0.4,
                               rtol=1e-12)


def test_pole_distance_of_a_placement(rng):
    A = rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 1))
    desired = [0.9, 0.8, 0.5 + 0.3j, 0.5 - 0.3j]
    K = np.atleast_2d(control.acker(A, B, desired))
    assert pole_distance(np.linalg.eigvals(A - B @ K), desired) < 1e-8


@pytest.mark.parametrize('achieved, desired, error, message', [
    ([0.5, 0.6], [0.5], ShapeError, r'desired poles must have shape \(2,\), got \(1,\)'),
    ([[0.5, 0.6]], [0.5, 0.6], ShapeError, r'achieved poles must have shape \(any,\)'),
    ([0.5, np.nan], [0.5, 0.6], NonFiniteError, 'achieved poles holds 1 NaN'),
])
def test_pole_distance_refuses_bad_input(achieved, desired, error, message):
    with pytest.raises(error, match=message):
        pole_distance(achieved, desired)


def nearly_uncontrollable(rng, gap):
    """Two modes 0.7 and 0.7 + gap driven through nearly equal rows of B."""
    A = np.diag([0.5, 0.6, 0.7, 0.7 + gap])
    B = rng.normal(size=(4, 2))
    B[3] = B[2] * (1 + gap)
    return A, B


@pytest.mark.parametrize('gap, warns', [(1e-2, False), (1e-4, False), (1e-6, True)])
def test_an_inaccurate_placement_is_warned_about(rng, gap, warns):
    """The residual of T^-1 (A - B K) T against the desired companion matrix is checked;
    a nearly uncontrollable pair (condition number 4e8 at 1e-6) loses that many digits."""
    import warnings

    from blockroots_ros.core import IllConditionedWarning

    A, B = nearly_uncontrollable(rng, gap)
    solvents = solvents_from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        K = feedback_gain(A, B, solvents)
        L = observer_gain(A.T, B.T, solvents)  # the dual pair is as ill-conditioned
    messages = [str(item.message) for item in caught
                if issubclass(item.category, IllConditionedWarning)]
    if not warns:
        assert messages == []
        assert match_error(np.linalg.eigvals(A - B @ K), [0.95, 0.9, 0.86, 0.82]) < 1e-6
        return
    assert len(messages) == 2
    assert all(item.filename == __file__ for item in caught)  # stacklevel: the caller's line
    assert 'feedback_gain: the closed loop misses the coefficients of the desired block ' \
           'roots by' in messages[0]
    assert 'in controllable form, whose transform has condition number' in messages[0]
    assert messages[1].startswith('observer_gain:') and 'in observable form' in messages[1]
    assert np.linalg.norm(K) > 1e5 and np.linalg.norm(L) > 1e5
