"""Choosing solvents: the start from the solvents in use (``initial``)."""

import numpy as np
import pytest

from blockroots_ros.core import feedback_gain
from blockroots_ros.core.exceptions import DesignError, ParameterError, ShapeError
from blockroots_ros.core.plants import jet
from blockroots_ros.core.solvent_design import choose_solvents, minimum_gain_solvents

JET_POLES = [0.95, 0.9, 0.86, 0.82]


@pytest.fixture(scope='module')
def jet_form():
    return jet(snr_db=80.0).innovations_model().innovations_form()


@pytest.fixture(scope='module')
def jet_choice(jet_form):
    """The smallest-gain solvents of the jet's model (a full search, seconds)."""
    return minimum_gain_solvents(jet_form.A_o, jet_form.B_o, JET_POLES, objective='gain')


@pytest.fixture(scope='module')
def other_choice(jet_form):
    """Solvents for other eigenvalues (one random start per grouping is enough here)."""
    return minimum_gain_solvents(jet_form.A_o, jet_form.B_o, [0.9, 0.8, 0.7, 0.6],
                                 objective='gain', starts=1)


@pytest.fixture
def rng():
    return np.random.default_rng(11)


def _gain_norm(A, B, solvents):
    return float(np.linalg.norm(feedback_gain(A, B, solvents)))


def test_a_start_from_the_solvents_in_use_keeps_their_gain(jet_form, jet_choice):
    A, B = jet_form.A_o, jet_form.B_o
    best = jet_choice
    # one grouping and no random start: a subset of the starts above, so never better
    # (on some CPUs it misses the best branch by a factor of ten, on others it finds it)
    narrow = minimum_gain_solvents(A, B, JET_POLES, objective='gain', max_groupings=1, starts=0)
    assert narrow.gain_norm >= best.gain_norm * (1 - 1e-6)
    started = minimum_gain_solvents(A, B, JET_POLES, objective='gain', max_groupings=1,
                                    starts=0, initial=best.solvents)
    assert started.gain_norm <= best.gain_norm * (1 + 1e-6)
    placed = np.linalg.eigvals(A - B @ feedback_gain(A, B, started.solvents))
    np.testing.assert_allclose(np.sort(placed.real), sorted(JET_POLES), atol=1e-8)
    np.testing.assert_allclose(placed.imag, 0.0, atol=1e-8)


@pytest.mark.parametrize('relative_change', [1e-4, 1e-3, 1e-2])
def test_a_new_choice_on_a_moved_model_needs_no_more_gain_than_keeping_the_solvents(
        jet_form, jet_choice, rng, relative_change):
    A, B = jet_form.A_o, jet_form.B_o
    chosen = jet_choice
    moved_A = A * (1 + relative_change * rng.standard_normal(A.shape))
    moved_B = B * (1 + relative_change * rng.standard_normal(B.shape))
    kept = _gain_norm(moved_A, moved_B, chosen.solvents)
    again = choose_solvents(moved_A, moved_B, JET_POLES, objective='gain',
                            initial=chosen.solvents)
    assert again.gain_norm <= kept * (1 + 1e-6)
    np.testing.assert_allclose(again.gain_norm, _gain_norm(moved_A, moved_B, again.solvents),
                               rtol=1e-6)


def test_solvents_with_other_eigenvalues_are_ignored(jet_form, other_choice):
    A, B = jet_form.A_o, jet_form.B_o
    without = minimum_gain_solvents(A, B, JET_POLES, objective='gain', starts=1)
    with_other = minimum_gain_solvents(A, B, JET_POLES, objective='gain', starts=1,
                                       initial=other_choice.solvents)
    np.testing.assert_allclose(with_other.solvents, without.solvents, rtol=0, atol=0)


def test_initial_solvents_of_the_wrong_shape_are_refused(jet_form):
    with pytest.raises(ShapeError, match=r'initial must have shape \(2, 2, 2\)'):
        minimum_gain_solvents(jet_form.A_o, jet_form.B_o, JET_POLES,
                              initial=np.zeros((3, 2, 2)))
    with pytest.raises(ShapeError, match='initial'):
        minimum_gain_solvents(jet_form.A_o, jet_form.B_o, JET_POLES,
                              initial=np.zeros((2, 3, 3)))


def test_refine_only_follows_a_moved_model_from_the_solvents_in_use(jet_form, jet_choice, rng):
    A, B = jet_form.A_o, jet_form.B_o
    chosen = jet_choice
    moved_A = A * (1 + 1e-3 * rng.standard_normal(A.shape))
    kept = _gain_norm(moved_A, B, chosen.solvents)
    refined = minimum_gain_solvents(moved_A, B, JET_POLES, objective='gain',
                                    initial=chosen.solvents, refine_only=True)
    assert refined.gain_norm <= kept * (1 + 1e-6)
    assert refined.gain_norm < 0.1 * kept  # the solvents in use needed far more on it
    placed = np.linalg.eigvals(moved_A - B @ feedback_gain(moved_A, B, refined.solvents))
    np.testing.assert_allclose(np.sort(placed.real), sorted(JET_POLES), atol=1e-8)


def test_refine_only_needs_solvents_of_the_requested_eigenvalues(jet_form, other_choice):
    A, B = jet_form.A_o, jet_form.B_o
    with pytest.raises(DesignError, match='refine_only needs initial solvents'):
        minimum_gain_solvents(A, B, JET_POLES, refine_only=True)
    with pytest.raises(DesignError, match='requested eigenvalues'):
        minimum_gain_solvents(A, B, JET_POLES, initial=other_choice.solvents,
                              refine_only=True)


@pytest.mark.parametrize('objective', ['robust', 'balanced', 'gain'])
@pytest.mark.parametrize('poles', [[0.5, 0.4, 0.3], [0.5 + 0.2j, 0.5 - 0.2j, 0.3]])
def test_a_single_input_solvent_is_its_eigenvalue(rng, objective, poles):
    """With m = 1 there is no latent vector to choose, and the gain is Ackermann's."""
    import control
    A = rng.uniform(-0.5, 0.5, (3, 3))
    B = rng.uniform(-1.0, 1.0, (3, 1))
    choice = choose_solvents(A, B, poles, objective=objective)
    assert choice.solvents.shape == (3, 1, 1)
    np.testing.assert_allclose(np.sort_complex(choice.solvents.ravel()), np.sort_complex(poles),
                               atol=1e-12)
    K = feedback_gain(A, B, choice.solvents)
    np.testing.assert_allclose(K.ravel(), np.ravel(control.acker(A, B, poles)), rtol=1e-8,
                               atol=1e-10)
    assert choice.gain_norm == pytest.approx(np.linalg.norm(K), rel=1e-10)


def test_an_unknown_objective_is_refused_with_the_three_choices():
    plant = jet()
    with pytest.raises(ParameterError, match="objective must be 'robust', 'gain' or "
                                             "'balanced', got 'smallest'"):
        choose_solvents(plant.A, plant.B, [0.95, 0.9, 0.86, 0.82], objective='smallest')


@pytest.mark.parametrize('keyword, value, message', [
    ('starts', 2.5, 'starts must be a non-negative integer, got 2.5'),
    ('seed', None, 'seed must be a non-negative integer, got None'),
    ('seed', True, 'seed must be a non-negative integer, got True'),
    ('max_groupings', 0, 'max_groupings must be a positive integer, got 0'),
])
def test_the_search_refuses_settings_of_the_wrong_kind(keyword, value, message):
    model = jet(snr_db=80.0).innovations_model().innovations_form()
    with pytest.raises(ParameterError, match=f'^{message}$'):
        minimum_gain_solvents(model.A_o, model.B_o, JET_POLES, **{keyword: value})
    if keyword == 'seed':  # the robust choice takes no seed, but it is checked all the same
        with pytest.raises(ParameterError, match=f'^{message}$'):
            choose_solvents(model.A_o, model.B_o, JET_POLES, seed=value)


ROBOT_COMPLEX_POLES = {
    'two pairs': [0.8 + 0.1j, 0.8 - 0.1j, 0.7 + 0.2j, 0.7 - 0.2j],
    'a pair apart': [0.7, 0.8 - 0.1j, 0.6, 0.8 + 0.1j],  # its halves are not neighbours
}


@pytest.fixture(scope='module')
def robot_form():
    from blockroots_ros.core.plants import two_link_robot
    return two_link_robot().innovations_model().innovations_form()


@pytest.mark.parametrize('objective', ['robust', 'balanced', 'gain'])
@pytest.mark.parametrize('name', sorted(ROBOT_COMPLEX_POLES))
def test_complex_poles_are_placed_with_each_pair_inside_one_real_solvent(robot_form, objective,
                                                                          name):
    """m = 2: a real 2x2 solvent holds a conjugate pair whole, or two real poles."""
    import scipy.signal
    from blockroots_ros.core import solvents_from_eigenvalues
    from blockroots_ros.core.placement import pole_distance
    poles = ROBOT_COMPLEX_POLES[name]
    A, B = robot_form.A_o, robot_form.B_o
    choice = choose_solvents(A, B, poles, objective=objective)
    assert choice.solvents.shape == (2, 2, 2) and choice.solvents.dtype == np.float64
    for solvent in choice.solvents:
        roots = np.linalg.eigvals(solvent)
        np.testing.assert_allclose(np.sort_complex(roots), np.sort_complex(roots.conj()),
                                   atol=1e-9)
    K = feedback_gain(A, B, choice.solvents)
    assert pole_distance(np.linalg.eigvals(A - B @ K), poles) < 1e-8
    assert choice.gain_norm == pytest.approx(np.linalg.norm(K), rel=1e-9)
    if objective == 'robust':  # the eigenvectors of robust placement, so its gain
        robust = scipy.signal.place_poles(A, B, poles).gain_matrix
        np.testing.assert_allclose(K, robust, rtol=1e-6, atol=1e-8)
    else:  # the latent vectors' freedom: 12.9 to 248 here against 2584 and 2816 for unit ones
        unit = _gain_norm(A, B, solvents_from_eigenvalues(poles, 2))
        assert choice.gain_norm < 0.1 * unit


def _search_groups(poles, order):
    from blockroots_ros.core.solvent_design import _canonical_group, _groupings
    return [[_canonical_group(group) for group in grouping]
            for grouping in _groupings(np.asarray(poles, dtype=complex), order)]


@pytest.mark.parametrize('objective', ['gain', 'balanced'])
@pytest.mark.parametrize('inputs, degree, poles', [
    (2, 2, [0.95, 0.9, 0.86, 0.82]),
    (2, 2, [0.8 + 0.1j, 0.8 - 0.1j, 0.7 + 0.2j, 0.7 - 0.2j]),
    (2, 3, [0.9, 0.8 + 0.1j, 0.8 - 0.1j, 0.6, 0.5, 0.4]),
    (3, 2, [0.9 + 0.2j, 0.9 - 0.2j, 0.7, 0.6, 0.5 + 0.1j, 0.5 - 0.1j]),
])
def test_the_search_cost_has_an_exact_gradient(rng, objective, inputs, degree, poles):
    """The search's cost is ``log |K_FB|_F`` (plus ``log cond X`` of the unit closed-loop
    eigenvectors for 'balanced'), and its gradient matches central differences on every
    grouping, real roots and conjugate pairs alike."""
    from blockroots_ros.core.solvent_design import _GainEvaluator, _solvents_for
    size = inputs * degree
    A = rng.standard_normal((size, size)) / np.sqrt(size)
    B = rng.standard_normal((size, inputs))
    evaluator = _GainEvaluator(A, B)
    for groups in _search_groups(poles, inputs):
        parameters = rng.standard_normal(degree * inputs * inputs)
        value, gradient = evaluator.cost(groups, parameters, objective == 'balanced')
        K = feedback_gain(A, B, _solvents_for(groups, parameters))
        expected = np.log(np.linalg.norm(K))
        if objective == 'balanced':
            eigenvalues, eigenvectors = np.linalg.eig(A - B @ K)
            np.testing.assert_allclose(np.sort_complex(eigenvalues), np.sort_complex(poles),
                                       atol=1e-8)
            expected += np.log(np.linalg.cond(eigenvectors))
        np.testing.assert_allclose(value, expected, rtol=0, atol=1e-6)
        step = 1e-6
        differences = np.array([
            evaluator.cost(groups, parameters + step * unit, objective == 'balanced')[0]
            - evaluator.cost(groups, parameters - step * unit, objective == 'balanced')[0]
            for unit in np.eye(parameters.size)]) / (2 * step)
        np.testing.assert_allclose(gradient, differences, rtol=1e-5,
                                   atol=1e-6 * np.abs(differences).max())


def test_the_fixed_starts_reach_the_jets_smallest_gain(jet_form):
    """On the jet's own model the unit-vector and plant starts alone find 2.49, as the full
    search does (they stopped at 299 to 960 with finite-difference gradients on one
    OpenBLAS kernel of this machine and reached 2.49 on another)."""
    choice = minimum_gain_solvents(jet_form.A_o, jet_form.B_o, JET_POLES, objective='gain',
                                   starts=0)
    np.testing.assert_allclose(choice.gain_norm, 2.492, rtol=1e-3)
