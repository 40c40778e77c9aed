import json
import subprocess
import sys

import numpy as np
import pytest

from blockroots_ros.config import ConfigError, build_controller, build_plant, config_path
from blockroots_ros.config import DEFAULTS, load_parameters
from blockroots_ros.core import ArmaxModel, NotBlockControllableError, ShapeError
from blockroots_ros.core import ParameterError, UnstableRootsError, relative_parameter_error
from blockroots_ros.core.self_tuning import DesiredRoots, SelfTuningController
from blockroots_ros.core.solvent_design import minimum_gain_solvents, robust_solvents
from blockroots_ros.core.plants import two_link_robot
from blockroots_ros.core.simulation import reference_dc_gain, static_error
from blockroots_ros.sim import run

ROBOT = config_path('two_link_robot')
JET = config_path('jet')


@pytest.fixture(scope='module')
def robot_runs():
    return [run(load_parameters(ROBOT, {'seed': seed}), 3000) for seed in (0, 1, 3)]


def test_robot_loop_is_stable_and_tracks(robot_runs):
    for summary in robot_runs:
        print({key: summary[key] for key in ('seed', 'xi_1000', 'steady_state_error',
                                             'static_error', 'pole_error', 'closed_at')})
        assert summary['stable']
        assert summary['xi_1000'] < 0.01
        assert max(summary['steady_state_error']) < 0.02
        assert max(summary['static_error']) < 0.01  # what is left without noise
        assert summary['closed_at'] is not None and summary['closed_at'] < 1200
        assert summary['gain_updates'] > 1000


def test_summary_has_the_documented_keys(robot_runs):
    keys = {'plant', 'steps', 'xi_final', 'tracking_rms', 'desired_poles', 'achieved_poles',
            'stable', 'gain_updates', 'rejected_designs', 'steady_state_error', 'static_error'}
    assert keys <= set(robot_runs[0])
    assert len(robot_runs[0]['tracking_rms']) == 2
    assert set(robot_runs[0]['rejected_designs']) == {'not_block_controllable',
                                                      'ill_conditioned', 'design_failed'}


@pytest.mark.parametrize('seed, snr_db, bound', [(0, 80.0, 1e-3), (3, 80.0, 1e-3),
                                                  (0, 60.0, 2e-3)])
def test_poles_approach_the_design_once_xi_is_small(seed, snr_db, bound):
    """Once xi is small the true closed-loop poles lie within 1e-3 of the desired ones.

    At 80 dB xi ends below 2e-4 and the pole error is 8e-5 to 1.7e-4 (the issue's
    1e-3); it scales with the noise amplitude: 8.2e-4 at 60 dB, 1e-2 to 0.3 at the
    default 30 dB, where xi never gets that small (the robot's poles are very sensitive to
    its A and B coefficients; see docs/known_limits.md).
    """
    summary = run(load_parameters(ROBOT, {'seed': seed, 'snr_db': snr_db}), 3000)
    assert summary['stable']
    assert summary['xi_final'] < 2e-4
    assert summary['pole_error'] < bound


def test_jet_loop_is_stable_tracks_and_places_its_poles():
    """The jet with its config (80 dB; at 30 dB the data cannot determine it, see
    test_identifiability): stable, xi below 1 % by k = 1000, steady-state error below
    2 % and the true closed-loop poles within 1e-3 of the desired ones.
    """
    summary = run(load_parameters(JET, {'seed': 1}), 1800)
    print({key: summary[key] for key in ('xi_1000', 'steady_state_error', 'pole_error',
                                         'closed_at', 'gain_norm')})
    assert summary['stable'] and summary['closed_at'] is not None
    assert summary['xi_1000'] < 0.01
    assert max(summary['steady_state_error']) < 0.02
    assert summary['pole_error'] < 1e-3


def test_jet_loop_closes_on_solvents_that_need_about_the_plants_own_smallest_gain():
    """Jet seed 14 closes its loop at step 1199 with a full solvent search on its estimate
    (xi 3.9e-4). The search's cost has many local minima: with finite-difference
    gradients, two BLAS threads and one random start per grouping, 6 of 20 search seeds
    missed the smallest-gain branch there (2.9), seed 14 among them (210; the loop then
    hit the input limits at each reference step from sample 1200 to 2100). With the exact
    gradient every search seed finds it, with any number of random starts
    (``benchmarks/solvent_search.py``). The bound is the plant's own smallest gain.
    """
    parameters = load_parameters(JET, {'seed': 14})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    reference = np.tile([0.5, 0.25], (1300, 1))
    with np.errstate(all='ignore'):
        for k in range(1300):
            u = controller.step(plant.output(), reference[k])
            if controller.closed_loop:
                break
            plant.step(u)
    assert controller.closed_loop and controller.counters.solvent_searches == 1
    own = plant.innovations_model(controller.closed_at).innovations_form()
    smallest = minimum_gain_solvents(own.A_o, own.B_o, controller.desired.eigenvalues,
                                     objective='gain').gain_norm
    assert np.linalg.norm(controller.design.K) < 1.5 * smallest


def test_jet_estimate_converges_while_its_warm_start_is_put_off():
    """The jet, seed 6: every warm-start fit up to sample 1199 has a root of ``D`` at the
    stability boundary, so the loop stays open until then. The recursion goes on from
    those fits (``provisional``), and xi(1000) is 0.03 %; it was 18 % when the recursion
    went on alone."""
    parameters = load_parameters(JET, {'seed': 6})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate
    record = simulate(plant, controller, build_reference(parameters, 1000, 2))
    estimator = controller.estimator
    print(f'xi(1000) {record.xi[-1]:.3g}, {estimator.warmup_retries} warm starts put off')
    assert estimator.provisional and not estimator.warm_started
    assert estimator.warmup_retries >= 3
    assert controller.closed_at is None and not record.closed.any()
    assert record.xi[-1] < 0.01


def test_loop_closes_once_solvents_chosen_on_the_ready_estimate_pass():
    """The jet, seed 2: the unit-vector solvents need |K_FB| = 3.3e4 on the ready
    estimate at step 479 (over max_gain_norm), the chosen ones 2.2. The loop closes at the first
    step the estimate is ready, where it used to stay open for the whole run.

    The smallest-gain solvents are chosen again as the estimate moves, mostly by refining
    the solvents in use after the first full search, with a full search again once the
    estimator's xi_hat has halved. When every choice was a fresh search (not started from
    the solvents in use), the one at step 1098 needed |K_FB| 51 where keeping the solvents
    needed 18, and at step 1200 the poles missed the desired ones by 0.022.
    """
    parameters = load_parameters(JET, {'seed': 2})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, summarize
    summary = summarize(simulate(plant, controller, build_reference(parameters, 1200, 2)))
    assert summary['closed_at'] is not None and summary['closed_at'] < 600
    counters = controller.counters
    assert 1 <= counters.solvent_searches <= 3  # at 479 and as xi_hat halves
    assert counters.solvent_searches < counters.solvent_choices
    assert summary['stable']
    assert summary['pole_error'] < 1e-3


@pytest.mark.parametrize('excitation_hold', [1, 3])
def test_jet_loop_stays_open_where_its_data_cannot_determine_it(excitation_hold):
    """The jet at 30 dB (Cramer-Rao bound on xi about 43 after 1000 samples of a white
    PRBS): the warm-start fits run out of iterations with loose error bars and are
    retried, and the loop stays open on its PRBS rather than closing on a bad model.
    With the white PRBS no design on the estimate passes after the first samples; with
    the config's held one designs pass, but the estimator's own xi_hat stays above the
    start-up rule's 1 % (1.35 % at sample 1500, where xi is 1.44; no seed of 0-9
    closes by 3000).
    """
    parameters = load_parameters(JET, {'seed': 0, 'snr_db': 30.0,
                                       'excitation_hold': excitation_hold})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate
    record = simulate(plant, controller, build_reference(parameters, 1500, 2))
    assert record.xi[-1] > 0.5 and controller.estimator.warmup_retries >= 3
    if excitation_hold == 1:
        assert controller.design is not None and controller.design.step < 500
    else:
        assert controller.xi_estimate > controller.controller.close_loop_xi
    assert controller.closed_at is None and not record.closed.any()
    assert np.abs(record.y).max() < 5.0  # open loop on the amplitude-5 PRBS: bounded


@pytest.mark.parametrize('seed', [15, 19])
@pytest.mark.parametrize('batch_checks', [0, 3])
def test_a_batch_check_takes_the_robot_out_of_a_wrong_basin(seed, batch_checks):
    """With a white start-up PRBS, the warm start of 240 samples converges to xi 2 to 3.

    The recursion started there stays in that basin, no design on it passes and the
    loop never closes. A batch check (at 480 samples on seed 15, at 960 on seed 19,
    statistic 287) rejects the estimate and its fit closes the loop. (The robot config
    holds the PRBS 6 samples, and then no seed of 0-39 is in a wrong basin at sample
    1000; these runs use the white PRBS of 1 N m on both joints and the 1 % start-up rule
    it had before 2026-12-15.)
    """
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate
    parameters = load_parameters(ROBOT, {'seed': seed, 'batch_checks': batch_checks,
                                         'excitation_hold': 1, 'close_loop_xi': 0.01,
                                         'excitation': 1.0})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, 1000, 2))
    estimator = controller.estimator
    print(f'seed {seed}, {batch_checks} checks: xi(1000) {record.xi[-1]:.3g}, closed at '
          f'{controller.closed_at}, last statistic {estimator.last_check_statistic:.3g}')
    if batch_checks:
        assert estimator.batch_replacements >= 1
        assert controller.closed_at is not None and record.xi[-1] < 0.01
    else:
        assert controller.closed_at is None and record.xi[-1] > 0.5


@pytest.mark.parametrize('seed', [0, 3, 13])
def test_loop_readapts_after_a_jump_to_a_nonminimum_phase_robot(seed):
    """The change detector restarts the identifier a few samples after the jump.

    The old gains do not stabilise the new plant (seed 0: loop spectral radius 1.09),
    so the loop swings, saturated, while the restarted identifier re-fits and warms up again;
    then it tracks again. With ``saturation: clip`` seed 13 came to rest saturated at
    355 rad instead, with a good model and a stable linear loop.
    """
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, step_metrics
    parameters = load_parameters(ROBOT, {'seed': seed, 'schedule': ['nonminimum_phase@1500']})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, 3000, 2))
    assert controller.estimator.restarts == 1
    assert controller.estimator.warm_started
    assert record.final['loop_spectral_radius'] < 1.0
    assert np.abs(record.y[2500:]).max() < 1.0  # the references are 0.5 and 0.25 rad
    steady, _ = step_metrics(record.y, record.r, 2400)
    assert max(steady) < 0.03


def test_jet_readapts_after_a_jump_to_a_nonminimum_phase_jet():
    """The jet's config has the change detector on, as the default is.

    Without it (``change_threshold: 0``, the jet's setting before) the estimate drifts off
    after the jump (xi 101 at step 3000 on this seed) and the loop swings to 27 rad.
    With it, ``A`` and ``B`` are found again within 100 samples; the warm start on the
    samples after the change later gives a ``D`` about 3.5 % off in xi (docs/known_limits.md).
    Between its batch checks the recursion wanders off for a few samples (xi up to 9.2e-4
    at step 1729 here, 1.1e-3 with OpenBLAS's SkylakeX kernel, 2.4e-4 on both with the
    finite-difference solvent search), so the bound on the maximum is looser than on the
    median.
    """
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, step_metrics
    parameters = load_parameters(JET, {'seed': 1, 'schedule': ['nonminimum_phase@1500']})
    assert parameters['change_threshold'] == 8.0
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, 3000, 2))
    assert controller.estimator.restarts == 1 and controller.estimator.warm_started
    assert np.median(record.xi[1600:2000]) < 1e-4  # against the new plant's own model
    assert record.xi[1600:2000].max() < 3e-3
    assert record.xi[-1] < 0.05
    assert record.final['loop_spectral_radius'] < 1.0
    assert np.abs(record.y[2500:]).max() < 1.0  # the references are 0.5 and 0.25
    steady, _ = step_metrics(record.y, record.r, 2400)
    assert max(steady) < 0.02


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_loop_readapts_after_a_jump_to_an_unstable_robot(seed):
    """The robot's real pole 0.876 turns unstable (1.02) at step 1500.

    The jump moves A by about its own size in the identifier's coordinates, and the
    recursion restarted from P = I does not get there before the loop has left the
    region the 20 N m can pull back from: seeds 1 and 2 diverge. The least-squares re-fits
    from 20 samples after the restart on, every 10 samples, get there. Seed 0 diverged
    with them too, with ``saturation: clip``: the clipped u pushed the unstable mode out
    while it corrected the stable ones. ``protect_unstable`` holds that mode back.
    """
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, step_metrics
    parameters = load_parameters(ROBOT, {'seed': seed, 'schedule': ['unstable_real@1500']})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, 3000, 2))
    assert controller.estimator.restarts == 1 and controller.estimator.refits >= 1
    assert controller.estimator.warm_started
    assert record.final['protected_steps'] > 0
    assert record.final['loop_spectral_radius'] < 1.0
    assert np.abs(record.y[2500:]).max() < 1.0  # the references are 0.5 and 0.25 rad
    steady, _ = step_metrics(record.y, record.r, 2400)
    assert max(steady) < 0.03


def test_robust_solvents_reproduce_the_robust_gain():
    import scipy.signal
    form = two_link_robot().innovations_model().innovations_form()
    poles = [0.85, 0.8, 0.75, 0.7]
    choice = robust_solvents(form.A_o, form.B_o, poles)
    from blockroots_ros.core import feedback_gain
    K = feedback_gain(form.A_o, form.B_o, choice.solvents)
    robust = scipy.signal.place_poles(form.A_o, form.B_o, poles).gain_matrix
    np.testing.assert_allclose(K, robust, rtol=1e-6, atol=1e-8)


def test_minimum_gain_solvents_beat_unit_vectors():
    from blockroots_ros.core import feedback_gain, solvents_from_eigenvalues
    form = two_link_robot().innovations_model().innovations_form()
    poles = [0.85, 0.8, 0.75, 0.7]
    unit = np.linalg.norm(feedback_gain(form.A_o, form.B_o, solvents_from_eigenvalues(poles, 2)))
    chosen = minimum_gain_solvents(form.A_o, form.B_o, poles, objective='gain')
    placed = np.linalg.eigvals(form.A_o - form.B_o @ feedback_gain(form.A_o, form.B_o,
                                                                  chosen.solvents))
    np.testing.assert_allclose(np.sort(placed.real), sorted(poles), atol=1e-8)
    assert chosen.gain_norm < 0.1 * unit


def test_a_new_choice_refines_the_solvents_in_use_and_searches_when_that_fails():
    """After a full search, choices for the same objective refine the solvents in use
    (which never needs more gain than keeping them; the local search may still go on
    downhill from where the last one stopped); one whose refinement needs over three times
    the searched gain searches again, and so does the first choice for new desired roots."""
    from blockroots_ros.core import feedback_gain
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.self_tuning import BlockRootController

    def gain_on(model):
        form = model.innovations_form()
        return np.linalg.norm(feedback_gain(form.A_o, form.B_o, controller.solvents))
    jet_model = jet(snr_db=80.0).innovations_model()
    robot_model = two_link_robot().innovations_model()
    controller = BlockRootController(
        2, 2, 2, DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2),
        solvent_objective='gain', max_gain_norm=np.inf)
    counters = controller.counters
    assert controller.choose_solvents(jet_model)
    searched = gain_on(jet_model)
    assert (counters.solvent_choices, counters.solvent_searches) == (1, 1)
    assert controller.choose_solvents(robot_model)  # far off: the refinement is not enough
    assert (counters.solvent_choices, counters.solvent_searches) == (2, 2)
    on_robot = gain_on(robot_model)
    assert on_robot < 3 * searched
    assert controller.choose_solvents(robot_model)  # the same model: only a refinement
    assert (counters.solvent_choices, counters.solvent_searches) == (3, 2)
    assert gain_on(robot_model) <= on_robot * (1 + 1e-6)  # never more gain than keeping them
    controller.desired = DesiredRoots.from_eigenvalues([0.9, 0.85, 0.8, 0.75], 2)
    assert controller.choose_solvents(jet_model)
    assert (counters.solvent_choices, counters.solvent_searches) == (4, 3)


def test_a_choice_refines_or_searches_again_by_the_gain_and_the_certainty(monkeypatch):
    """The rule of ``choose_solvents``, with the searches replaced by stand-ins that return
    set gains: a refinement is taken up to three times the gain of the last full search;
    above that, or once xi_hat has fallen to 1 / RESEARCH_CERTAINTY of its value at the
    last search, a full search runs; a choice with no xi_hat never counts as more
    certain. (Where real local searches stop on a rough model moves with the rounding of
    the CPU, so the rule is tested apart from them.)"""
    from blockroots_ros.core import solvent_rechoice as design_module
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.self_tuning import RESEARCH_CERTAINTY, BlockRootController
    from blockroots_ros.core.solvent_design import SolventChoice
    model = jet(snr_db=80.0).innovations_model()
    calls = []
    gains = {'search': [], 'refine': []}

    def stand_in(kind):
        def search(A, B, eigenvalues, **options):
            calls.append((kind, options.get('initial') is not None))
            solvents = np.array([np.diag(eigenvalues[:2].real), np.diag(eigenvalues[2:].real)])
            return SolventChoice(solvents, gains[kind].pop(0), [])
        return search
    monkeypatch.setattr(design_module, 'choose_solvents', stand_in('search'))
    monkeypatch.setattr(design_module, 'minimum_gain_solvents', stand_in('refine'))
    controller = BlockRootController(
        2, 2, 2, DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2),
        solvent_objective='gain', max_gain_norm=np.inf)
    counters = controller.counters
    xi_hat = 1e-3
    gains['search'].append(10.0)
    assert controller.choose_solvents(model, xi_hat)
    assert calls == [('search', True)] and counters.solvent_searches == 1
    gains['refine'].append(30.0)  # three times the last search's gain: taken
    assert controller.choose_solvents(model, 0.6 * xi_hat)
    assert calls[1:] == [('refine', True)]
    assert (counters.solvent_choices, counters.solvent_searches) == (2, 1)
    gains['refine'].append(30.1)  # more: a full search, from the solvents in use too
    gains['search'].append(12.0)
    assert controller.choose_solvents(model, 0.6 * xi_hat)
    assert calls[2:] == [('refine', True), ('search', True)]
    assert (counters.solvent_choices, counters.solvent_searches) == (3, 2)
    # the last search was at 0.6 xi_hat: 1 / RESEARCH_CERTAINTY of that searches at once
    gains['search'].append(11.0)
    assert controller.choose_solvents(model, 0.6 * xi_hat / RESEARCH_CERTAINTY)
    assert calls[4:] == [('search', True)]
    assert (counters.solvent_choices, counters.solvent_searches) == (4, 3)
    gains['refine'] += [20.0, 20.0]
    for unknown in (np.inf, np.nan):  # no xi_hat: a refinement
        assert controller.choose_solvents(model, unknown)
    assert calls[5:] == [('refine', True)] * 2
    assert (counters.solvent_choices, counters.solvent_searches) == (6, 3)
    assert gains == {'search': [], 'refine': []}


def test_a_search_on_the_model_known_better_finds_its_smallest_gain():
    """Solvents searched on a rough model can sit on a branch that needs far more gain
    than the model needs once it is known better (jet seed 13 closed on such a branch:
    |K_FB| 217 against 2.5). The search that a more certain estimate starts finds the
    true model's smallest gain, 2.49, and never needs more than keeping the solvents in
    use, which are among its starts."""
    from blockroots_ros.core import feedback_gain
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.self_tuning import RESEARCH_CERTAINTY, BlockRootController

    def gain_on(model):
        form = model.innovations_form()
        return np.linalg.norm(feedback_gain(form.A_o, form.B_o, controller.solvents))
    jet_model = jet(snr_db=80.0).innovations_model()
    theta = jet_model.theta.copy()
    ab_size = 2 * 2 * (2 + 2)  # l p (p + m): the A, B part of theta
    theta[:ab_size] *= 1 + 1e-2 * np.random.default_rng(3).standard_normal(ab_size)
    rough = ArmaxModel.from_theta(theta, 2, 2, 2)
    controller = BlockRootController(
        2, 2, 2, DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2),
        solvent_objective='gain', max_gain_norm=np.inf)
    xi_hat = 1e-3
    assert controller.choose_solvents(rough, xi_hat)
    kept = gain_on(jet_model)
    assert kept > 1e3  # the rough model's branch, on the true model (7.0e5 here)
    assert controller.choose_solvents(jet_model, xi_hat / RESEARCH_CERTAINTY)
    assert controller.counters.solvent_searches == 2
    found = gain_on(jet_model)
    np.testing.assert_allclose(found, 2.492, rtol=1e-3)  # the model's own smallest gain
    assert found <= kept


@pytest.fixture(scope='module')
def jet_in_line_choice():
    """``(model, poles, ready, in_line)``: the jet's 80 dB model, four desired roots, a
    ready status and a controller that chose its solvents in line (smallest gain)."""
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.self_tuning import BlockRootController, EstimatorStatus
    model = jet(snr_db=80.0).innovations_model()
    poles = DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2)
    ready = EstimatorStatus(True, 0.0)
    in_line = BlockRootController(2, 2, 2, poles, solvent_objective='gain')
    in_line.control(np.zeros(4), model, np.zeros(2), ready)
    return model, poles, ready, in_line


def test_solvents_chosen_on_an_executor_keep_the_loop_running_until_they_are_in(
        jet_in_line_choice):
    """With a solvent_executor the choice runs off the control path: the loop stays open
    (and keeps stepping) until it is done, then closes on the same solvents an in-line
    choice finds; a choice made for desired roots since replaced is dropped."""
    import concurrent.futures
    from blockroots_ros.core.self_tuning import BlockRootController
    model, poles, ready, in_line = jet_in_line_choice
    assert in_line.closed_loop and in_line.counters.solvent_choices == 1
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as executor:
        background = BlockRootController(2, 2, 2, poles, solvent_objective='gain',
                                         solvent_executor=executor)
        background.control(np.zeros(4), model, np.zeros(2), ready)
        assert not background.closed_loop and background.counters.solvent_choices == 0
        background._pending_choice.result(timeout=60)  # the step does not wait for it
        background.control(np.zeros(4), model, np.zeros(2), ready)
        assert background.closed_loop and background.counters.solvent_choices == 1
        np.testing.assert_allclose(background.solvents, in_line.solvents, rtol=1e-12)
        np.testing.assert_allclose(background.design.K, in_line.design.K, rtol=1e-9)
        # new desired roots while a choice runs: that choice is not taken
        other = BlockRootController(2, 2, 2, poles, solvent_objective='gain',
                                    solvent_executor=executor)
        other.control(np.zeros(4), model, np.zeros(2), ready)
        pending = other._pending_choice
        other.desired = DesiredRoots.from_eigenvalues([0.9, 0.85, 0.8, 0.75], 2)
        pending.result(timeout=60)
        other.control(np.zeros(4), model, np.zeros(2), ready)
        assert other.counters.solvent_choices == 0 and not other.closed_loop
        other._pending_choice.result(timeout=60)  # the choice for the new roots
        other.control(np.zeros(4), model, np.zeros(2), ready)
        assert other.counters.solvent_choices == 1 and other.closed_loop
        placed = np.sort(np.linalg.eigvals(model.innovations_form().A_o -
                                           model.innovations_form().B_o @ other.design.K).real)
        np.testing.assert_allclose(placed, [0.75, 0.8, 0.85, 0.9], atol=1e-8)


@pytest.mark.parametrize('saturation', ['clip', 'scale', 'protect_unstable'])
def test_saturation_clips_each_input_or_scales_the_whole_vector(saturation):
    """The jet's model is stable, so ``protect_unstable`` scales as ``scale`` does."""
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.self_tuning import BlockRootController, EstimatorStatus
    model = jet(snr_db=80.0).innovations_model()
    controller = BlockRootController(
        2, 2, 2, DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2), dither=0.0,
        u_min=[-1.0, -2.0], u_max=[1.0, 2.0], saturation=saturation)
    x = np.array([30.0, -10.0, 5.0, 2.0])
    controller.adapt(model, EstimatorStatus(True, 0.0))
    assert controller.closed_loop
    wanted = -controller.design.K @ x  # r = 0
    u = controller.output(x, np.zeros(2))
    assert np.all(u >= [-1.0, -2.0]) and np.all(u <= [1.0, 2.0])
    assert np.abs(wanted).max() > 2.0 and controller.counters.saturated_steps == 1
    if saturation == 'clip':
        np.testing.assert_allclose(u, np.clip(wanted, [-1.0, -2.0], [1.0, 2.0]), atol=1e-12)
    else:  # the same direction, as long as the limits allow
        np.testing.assert_allclose(u / np.linalg.norm(u), wanted / np.linalg.norm(wanted),
                                   atol=1e-12)
        assert np.isclose(np.abs(u / [1.0, 2.0]).max(), 1.0)
    assert controller.counters.protected_steps == 0
    with pytest.raises(ValueError, match="saturation must be 'clip', 'scale' or 'protect_unst"):
        controller.saturation = 'wrap'


@pytest.mark.parametrize('limits, message', [
    ({'u_min': True}, r'u_min must be one or 2 numbers \(inf for no limit\), got True'),
    ({'u_max': '20'}, r"u_max must be one or 2 numbers \(inf for no limit\), got '20'"),
    ({'u_max': [1.0, 2.0, 3.0]}, r'u_max must be one or 2 numbers'),
    ({'u_min': [np.nan, -1.0]}, r'u_min must be one or 2 numbers'),
    ({'u_min': [-1.0, 2.0], 'u_max': [1.0, 2.0]}, 'every u_min must be below its u_max'),
])
def test_the_controller_refuses_bad_input_limits(limits, message):
    from blockroots_ros.core.self_tuning import BlockRootController
    desired = DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2)
    with pytest.raises(ParameterError, match=message):
        BlockRootController(2, 2, 2, desired, **limits)
    unlimited = BlockRootController(2, 2, 2, desired, u_max=[np.inf, 5])
    np.testing.assert_array_equal(unlimited.u_min, [-np.inf, -np.inf])
    np.testing.assert_array_equal(unlimited.u_max, [np.inf, 5.0])


@pytest.mark.parametrize('keyword, value, message', [
    ('order', 2.0, 'order must be a positive integer, got 2.0'),
    ('design_interval', True, 'design_interval must be an integer of at least 1, got True'),
    ('design_interval', 2.5, 'design_interval must be an integer of at least 1, got 2.5'),
    ('min_open_loop_steps', '240', 'min_open_loop_steps must be a non-negative integer, got'),
    ('seed', None, 'seed must be a non-negative integer, got None'),
    ('rechoose_change', '0.1', "rechoose_change must be a non-negative number, got '0.1'"),
    ('rechoose_change', float('nan'), 'rechoose_change must be a non-negative number, got nan'),
    ('rechoose_interval', 50.0, 'rechoose_interval must be an integer of at least 1, got 50.0'),
    ('estimate_delay', True, 'estimate_delay must be 0 or 1, got True'),
    ('anfis', 'no', "anfis must be True or False, got 'no'"),
    ('dt', '0.05', "dt must be a positive number of seconds, got '0.05'"),
    ('forgetting', True, r'forgetting must be a number in \[0.5, 1\], got True'),
])
def test_the_engine_refuses_settings_of_the_wrong_kind(keyword, value, message):
    """``True`` is not 1 and ``2.5`` is not 2 here: the engine refuses them."""
    desired = DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2)
    arguments = {'outputs': 2, 'inputs': 2, 'order': 2, 'desired': desired, keyword: value}
    with pytest.raises(ParameterError, match=f'^{message}'):
        SelfTuningController(**arguments)


def test_protect_unstable_predicts_with_the_innovation(rng):
    """``output(x, r, e)`` hands ``L_o e`` of the step's model to the rule (eq. 40)."""
    from blockroots_ros.core.saturation import protect_unstable_modes
    from blockroots_ros.core.self_tuning import BlockRootController, EstimatorStatus
    parameters = load_parameters(ROBOT, {'schedule': ['unstable_real@1']})
    model = build_plant(parameters).innovations_model(1)  # after the jump
    form = model.innovations_form()
    limits = np.array([20.0, 20.0])

    with_e, without_e = (BlockRootController(
        2, 2, 2, DesiredRoots.from_eigenvalues([0.85, 0.8, 0.75, 0.7], 2), dither=0.0,
        u_min=-limits, u_max=limits, saturation='protect_unstable') for _ in range(2))
    differed = 0
    for _ in range(40):
        x, e = 2.0 * rng.standard_normal(4), 2.0 * rng.standard_normal(2)
        for controller in (with_e, without_e):
            controller.adapt(model, EstimatorStatus(True, 0.0))
            assert controller.closed_loop and controller.design.unstable_modes is not None
        wanted = -with_e.design.K @ x  # r = 0
        expected = wanted if np.all(np.abs(wanted) <= limits) else protect_unstable_modes(
            x, wanted, with_e.design.unstable_modes, -limits, limits, form.L_o @ e).u
        u = with_e.output(x, np.zeros(2), e)
        np.testing.assert_allclose(u, expected, atol=1e-12)
        differed += not np.allclose(u, without_e.output(x, np.zeros(2)), atol=1e-9)
    print(f'the innovation changed u on {differed} of 40 draws')
    assert differed >= 3  # the innovation changes the input on some of these draws


@pytest.mark.parametrize('unstable, xi_estimate, closes', [
    (True, 0.3, True),  # the estimator is sure the open loop diverges: close now
    (False, 0.3, False),  # not sure: wait for close_loop_xi as before
    (False, 0.004, True),
])
def test_an_estimate_unstable_beyond_its_error_bars_closes_the_loop(unstable, xi_estimate,
                                                                   closes):
    """An open loop cannot wait on a plant the estimator is sure diverges."""
    from blockroots_ros.core.self_tuning import BlockRootController, EstimatorStatus
    model = build_plant(load_parameters(ROBOT, {'schedule': ['unstable_real@1']})
                        ).innovations_model(1)
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(
        [0.85, 0.8, 0.75, 0.7], 2), close_loop_xi=0.005)
    status = EstimatorStatus(ready=not unstable, xi_estimate=xi_estimate, unstable=unstable)
    for _ in range(3):
        controller.control(np.zeros(4), model, np.zeros(2), status)
    assert controller.closed_loop == closes
    assert (controller.closed_at == 0) if closes else controller.closed_at is None


def test_unstable_evidence_is_the_level_at_which_a_fitted_estimate_counts_as_unstable(rng):
    """``status.unstable`` holds exactly when the fitted estimate's evidence exceeds the level.

    The estimator is warm-started on 240 open-loop samples of the robot's
    ``unstable_real`` variant; its evidence (:func:`instability_evidence` with ``P``) is
    compared with levels below and above it, through the engine's ``unstable_evidence``.
    """
    from blockroots_ros.core.identifiability import instability_evidence
    from blockroots_ros.core.self_tuning import EstimatorStatus
    model = build_plant(load_parameters(ROBOT, {'schedule': ['unstable_real@1']})
                        ).innovations_model(1)
    u = rng.choice([-1.0, 1.0], size=(240, 2))
    e = rng.multivariate_normal(np.zeros(2), model.noise_cov, size=240)
    y = model.simulate(u, e)
    engines = {level: SelfTuningController(2, 2, 2, DesiredRoots.from_eigenvalues(
        [0.85, 0.8, 0.75, 0.7], 2), warmup=240, unstable_evidence=level)
        for level in (1.0, 1e6)}
    for engine in engines.values():
        for k in range(240):
            engine.estimator.update(y[k], u[k - 1] if k else np.zeros(2))
    estimator = engines[1.0].estimator
    evidence = instability_evidence(estimator.model, estimator.P)
    print(f'evidence {evidence:.3g} standard deviations')
    assert estimator.fitted and 4.0 < evidence < 1e6
    assert engines[1.0].status.unstable and not engines[1e6].status.unstable
    for level in (evidence / 2, evidence * 2):
        assert EstimatorStatus.of(estimator, level).unstable == (evidence > level)
    assert EstimatorStatus.of(estimator).unstable  # the default level, 4
    with pytest.raises(ValueError, match='unstable_evidence must be a positive number'):
        EstimatorStatus.of(estimator, -1.0)


def test_an_unstable_jump_before_the_loop_closed_is_caught():
    """Robot seed 122 is still open loop at the jump to ``unstable_real`` at step 1500.

    Its own estimate ``xi_hat`` (0.52 % at step 1499) is above the config's 0.5 %, so the
    loop has not closed, and waiting for the restarted estimator's ``xi_hat`` on a plant
    that diverges open loop lost it (22 rad by step 1695, then diverged). The re-fits after
    the restart are unstable, and the loop closes once one is so beyond its error bars.
    (With 1 N m of start-up PRBS on both joints, the config before 2026-12-20: with the
    config's per joint the loop closes on that seed at step 767, before the jump.)
    """
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, step_metrics
    parameters = load_parameters(ROBOT, {'seed': 122, 'schedule': ['unstable_real@1500'],
                                         'excitation': 1.0})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, 3000, 2))
    estimator = controller.estimator
    assert not record.closed[1499] and controller.closed_at > 1500  # open at the jump
    assert estimator.restarts == 1 and estimator.refits >= 1
    assert controller.closed_at < 1560  # 1540 here, 6 samples after the first re-fit
    assert np.abs(record.y[2500:]).max() < 1.0  # the references are 0.5 and 0.25 rad
    steady, _ = step_metrics(record.y, record.r, 2400)
    assert max(steady) < 0.03


@pytest.mark.parametrize('hold', [1, 3, 6])
def test_excitation_hold_holds_each_open_loop_level_but_not_the_dither(hold):
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.self_tuning import BlockRootController, EstimatorStatus
    desired = DesiredRoots.from_eigenvalues([0.95, 0.9, 0.86, 0.82], 2)

    def controller_with(excitation_hold):
        return BlockRootController(2, 2, 2, desired, dither=0.5, excitation=2.0,
                                   close_loop_xi=0.0, excitation_hold=excitation_hold)

    white, held = controller_with(1), controller_with(hold)
    model = jet(snr_db=80.0).innovations_model()
    x, r = np.zeros(4), np.zeros(2)

    def inputs(controller, ready, samples):
        status = EstimatorStatus(ready, 0.0 if ready else 1.0)  # not ready: stays open
        return np.array([controller.control(x, model, r, status) for _ in range(samples)])

    open_white, open_held = inputs(white, False, 60), inputs(held, False, 60)
    assert not held.closed_loop and np.all(np.abs(open_held) == 2.0)
    # the white sequence's level j, held for samples j hold .. (j + 1) hold - 1
    np.testing.assert_array_equal(open_held, open_white[np.arange(60) // hold])
    if hold > 1:
        assert np.all(open_held[::hold] == open_held[hold - 1::hold])
    # closed loop (x = r = 0): u is the dither, the white PRBS whatever the hold
    closed_white, closed_held = inputs(white, True, 20), inputs(held, True, 20)
    assert held.closed_loop
    np.testing.assert_array_equal(closed_held, closed_white)
    np.testing.assert_allclose(np.abs(closed_held), 0.5, rtol=1e-12)
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match='excitation_hold must be an integer'):
            held.excitation_hold = bad


def _design_on(model):
    desired = DesiredRoots.from_eigenvalues([0.85, 0.8, 0.75, 0.7], 2, latent='unit')
    controller = SelfTuningController(2, 2, 2, desired, method='fixed', model=model)
    return controller.redesign()


@pytest.mark.parametrize('model_error', [0.0, 0.02])
def test_reference_dc_gain_is_where_the_noise_free_loop_settles(rng, model_error):
    """G of reference_dc_gain, on the robot's own state space (not the model's form),
    is where the loop settles when stepped without noise; G = I with the true model
    (eq. 48), and not with a model 2 % off."""
    plant = two_link_robot(seed=3)
    truth = plant.innovations_model()
    theta = truth.theta * (1 + model_error * rng.uniform(-1, 1, truth.theta.size))
    model = ArmaxModel.from_theta(theta, 2, 2, 2, noise_cov=truth.noise_cov)
    design = _design_on(model)
    form = model.innovations_form()
    G = reference_dc_gain(plant.A, plant.B, plant.C, form, design.K, design.F)
    r = np.array([0.5, -0.25])
    x, x_bar = np.zeros(4), np.zeros(4)
    for _ in range(3000):  # eq. 39-40 and 43, noise-free
        u = -design.K @ x_bar + design.F @ r
        y = plant.C @ x
        x, x_bar = plant.A @ x + plant.B @ u, (form.A_o @ x_bar + form.B_o @ u
                                               + form.L_o @ (y - form.C_o @ x_bar))
    np.testing.assert_allclose(plant.C @ x, G @ r, rtol=1e-8, atol=1e-10)
    if model_error == 0.0:
        np.testing.assert_allclose(G, np.eye(2), atol=1e-8)
    else:
        assert np.abs(G - np.eye(2)).max() > 1e-3


def test_static_error_is_the_worst_level_over_the_step_size():
    G = np.diag([1.01, 0.98])
    reference = np.array([[0.5, 0.25], [-0.5, -0.25], [0.5, 0.0], [-0.5, 0.0]])
    # output 1: 0.01 * 0.5 over a step of 1.0; output 2: 0.02 * 0.25 over 0.5
    np.testing.assert_allclose(static_error(G, reference), [0.005, 0.01], rtol=1e-12)
    flat = static_error(G, np.array([[0.5, 0.25], [-0.5, 0.25]]))
    assert flat[0] == pytest.approx(0.005) and np.isnan(flat[1])  # output 2 never steps


def test_use_fixed_model_designs_on_it_from_the_next_step():
    parameters = load_parameters(ROBOT, {'seed': 0})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    truth = plant.innovations_model()
    controller.use_fixed_model(truth)
    assert controller.method == 'fixed' and controller.model is truth
    controller.step(plant.output(), np.array([0.5, 0.25]))
    assert controller.closed_at == 0 and controller.design.model is truth
    first_order = ArmaxModel(np.zeros((1, 2, 2)), np.zeros((1, 2, 2)), np.zeros((1, 2, 2)))
    with pytest.raises(ShapeError, match='model must have p = 2, m = 2, l = 2, got p = 2, '
                                         'm = 2, l = 1'):
        controller.use_fixed_model(first_order)
    assert controller.model is truth
    with pytest.raises(ShapeError, match=r'y must have shape \(2,\), got \(2, 1\)'):
        controller.step(plant.output()[:, None], np.array([0.5, 0.25]))


def _robot_loop(overrides):
    """The robot config's plant, engine and square-wave references."""
    from blockroots_ros.config import build_reference
    parameters = load_parameters(ROBOT, {'seed': 0, **overrides})
    plant = build_plant(parameters)
    return plant, build_controller(parameters, plant), build_reference(parameters, 1200, 2)


def test_adaptation_off_holds_the_gains_in_force_and_on_again_redesigns():
    """Off at step 800 (the loop closed at 480): the design in force stays, K_FB and
    K_FF with it, while the estimate moves and new desired poles come in; on again at
    1000, that step re-designs and places the new poles."""
    plant, controller, reference = _robot_loop({})
    engine = controller.controller
    assert engine.adaptation is True  # the config's default
    new_poles = [0.6, 0.55, 0.5, 0.45]
    for k in range(1100):
        if k == 800:
            assert controller.closed_at is not None and controller.closed_at < 800
            engine.adaptation = False
            held, counts = controller.design, (controller.counters.gain_updates,
                                               controller.counters.feedforward_updates)
            K, F, theta = held.K.copy(), held.F.copy(), controller.estimator.theta.copy()
        if k == 900:
            engine.desired = DesiredRoots.from_eigenvalues(new_poles, 2, latent='unit')
        if k == 1000:
            assert controller.design is held
            np.testing.assert_array_equal(held.K, K)
            np.testing.assert_array_equal(held.F, F)
            assert (controller.counters.gain_updates,
                    controller.counters.feedforward_updates) == counts
            moved = relative_parameter_error(theta, controller.estimator.theta)
            assert moved > 1e-6  # the identifier went on
            engine.adaptation = True
        plant.step(controller.step(plant.output(), reference[k]))
        if k == 1000:
            assert controller.design.step == 1000
            assert controller.counters.gain_updates == counts[0] + 1
            np.testing.assert_allclose(np.sort(controller.design.placed.real), sorted(new_poles),
                                       rtol=0, atol=1e-8)
    print(f'the estimate moved by {moved:.3g} of |theta| while adaptation was off')
    assert controller.closed_loop


def test_adaptation_off_keeps_an_open_loop_open_until_it_is_on_again():
    plant, controller, reference = _robot_loop({'adaptation': False})
    assert controller.controller.adaptation is False
    for k in range(700):
        plant.step(controller.step(plant.output(), reference[k]))
    assert not controller.closed_loop and controller.design is None
    assert controller.estimator.warm_started  # ready long since (the loop closes at 480)
    controller.controller.adaptation = True
    plant.step(controller.step(plant.output(), reference[700]))
    assert controller.closed_at == 700 and controller.design.step == 700
    for bad in (0, 'yes', None):
        with pytest.raises(ValueError, match='adaptation must be'):
            controller.controller.adaptation = bad
    assert controller.controller.adaptation is True


def test_a_background_choice_done_while_adaptation_is_off_is_taken_once_it_is_on(
        jet_in_line_choice):
    import concurrent.futures
    from blockroots_ros.core.self_tuning import BlockRootController
    model, poles, ready, in_line = jet_in_line_choice
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as executor:
        background = BlockRootController(2, 2, 2, poles, solvent_objective='gain',
                                         solvent_executor=executor)
        background.control(np.zeros(4), model, np.zeros(2), ready)  # starts the choice
        background.adaptation = False
        background._pending_choice.result(timeout=60)
        for _ in range(3):
            background.control(np.zeros(4), model, np.zeros(2), ready)
        assert not background.closed_loop and background.counters.solvent_choices == 0
        background.adaptation = True
        background.control(np.zeros(4), model, np.zeros(2), ready)
        assert background.closed_at == 4 and background.counters.solvent_choices == 1
        np.testing.assert_allclose(background.design.K, in_line.design.K, rtol=1e-9)


def test_rejected_designs_keep_the_last_good_gains():
    plant = two_link_robot()
    desired = DesiredRoots.from_eigenvalues([0.85, 0.8, 0.75, 0.7], 2, latent='unit')
    controller = SelfTuningController(2, 2, 2, desired, method='fixed',
                                      model=plant.innovations_model())
    good = controller.redesign()
    assert good is not None
    degenerate = ArmaxModel(np.zeros((2, 2, 2)), np.zeros((2, 2, 2)), np.zeros((2, 2, 2)))
    assert controller.controller.redesign(degenerate) is None
    assert controller.rejected_designs['not_block_controllable'] == 1
    assert 'not block controllable' in controller.counters.last_rejection
    assert controller.design is good


def test_max_gain_norm_rejects_a_larger_gain_and_may_change_at_run_time():
    parameters = load_parameters(ROBOT, {'seed': 0})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    assert controller.controller.max_gain_norm == DEFAULTS['max_gain_norm']
    controller.use_fixed_model(plant.innovations_model())
    good = controller.redesign()
    norm = np.linalg.norm(good.K)
    controller.controller.max_gain_norm = 0.5 * norm
    assert controller.redesign() is None and controller.design is good
    assert controller.rejected_designs['ill_conditioned'] == 1
    assert f'exceeds max_gain_norm = {0.5 * norm:.3g}' in controller.counters.last_rejection
    controller.controller.max_gain_norm = float('inf')  # no limit
    assert controller.redesign() is not None
    for bad in (0.0, -1.0, float('nan'), True, '1e4'):
        with pytest.raises(ValueError, match='max_gain_norm must be a positive number'):
            controller.controller.max_gain_norm = bad
    assert controller.controller.max_gain_norm == float('inf')
    with pytest.raises(ValueError, match='close_loop_xi must be a non-negative number'):
        controller.controller.close_loop_xi = float('nan')


def test_paper_method_runs_and_is_reported():
    parameters = load_parameters(ROBOT, {'design_method': 'paper', 'seed': 0})
    summary = run(parameters, 1200)
    assert summary['gain_updates'] > 0


@pytest.mark.parametrize('overrides, message', [
    ({'desired_poles_real': [0.85, 0.8, 0.75, 1.2]}, 'inside the unit circle'),
    ({'desired_poles_real': [0.85, 0.8, 0.75]}, 'must hold n = m l = 4'),
    ({'desired_poles_imag': [0.1, 0.0, 0.0, 0.0]}, 'conjugate'),
    ({'order': 3}, 'does not fit the plant'),
    ({'identifier_method': 'kalman'}, "'rml' or 'rels'"),
    ({'u_min': [-1.0]}, 'u_min must hold 2 numbers'),
    ({'plant': 'submarine'}, 'unknown plant'),
    ({'desired_solvents': [0.5, 0.0, 0.0]}, 'desired_solvents must hold 8 numbers'),
    ({'estimate_delay': 2}, 'estimate_delay must be 0 or 1'),
    ({'estimate_delay': 1, 'anfis': True}, 'estimate_delay 1 needs anfis off'),
    ({'change_threshold': -1.0}, 'change_threshold must be 0 .off. or positive'),
    ({'change_threshold': 1.5}, 'change_threshold 1.5 must exceed the number of outputs p = 2'),
    ({'restart_covariance': 0.0}, 'restart_covariance must be positive'),
    ({'refit_samples': 5}, 'refit_samples must be 0 .off. or an integer above'),
    ({'refit_samples': 2.5}, 'refit_samples must be an integer'),
    ({'batch_checks': -1}, 'batch_checks must be a non-negative integer'),
    ({'batch_checks': 1.5}, 'batch_checks must be an integer, got 1.5'),
    ({'batch_check_level': 1.0}, r'batch_check_level must be a number in \[0, 1\)'),
    ({'batch_check_level': -0.5}, r'batch_check_level must be a number in \[0, 1\)'),
    ({'unstable_evidence': 0.0}, 'unstable_evidence must be a positive number'),
    ({'unstable_evidence': float('inf')}, 'unstable_evidence must be a positive number'),
    ({'saturation': 'wrap'}, "saturation must be 'clip', 'scale' or 'protect_unstable'"),
    ({'excitation_hold': 0}, 'excitation_hold must be an integer of at least 1'),
    ({'excitation_hold': 2.5}, 'excitation_hold must be an integer, got 2.5'),
    ({'max_gain_norm': 0.0}, 'max_gain_norm must be a positive number'),
    ({'max_gain_norm': 'large'}, "max_gain_norm must be a number, got 'large'"),
    ({'close_loop_xi': -0.01}, 'close_loop_xi must be a non-negative number'),
    ({'rechoose_change': -0.1}, 'rechoose_change must be a non-negative number'),
    ({'rechoose_interval': 0}, 'rechoose_interval must be an integer of at least 1, got 0'),
    ({'rechoose_interval': 2.5}, 'rechoose_interval must be an integer, got 2.5'),
    ({'forgetting': 2.0}, r'forgetting must be a number in \[0.5, 1\], got 2.0'),
    ({'desired_poles_imag': [0.1, -0.1]}, 'desired_poles_imag must hold 4 numbers like '
                                          'desired_poles_real, got 2'),
    ({'desired_solvents': [0.5, 0.0, 0.0, 0.4, 0.3, 0.0, 0.0, 1.1]}, 'desired roots: .*unit '
                                                                     'circle'),
    ({'desired_solvents': [0.5, 0.0, 0.0, 0.4] * 2}, 'desired roots: .*Vandermonde'),
    ({'desired_solvents': [0.5, 0.0, 0.0, 0.4, 0.3, 0.0, 0.0, float('nan')]},
     'desired_solvents holds NaN or Inf'),
    ({'desired_solvents': 'x'}, "desired_solvents must be a list of numbers, got 'x'"),
    ({'desired_solvents': True}, 'desired_solvents must be a list of numbers, got True'),
    ({'desired_solvents': [0.5]}, 'desired_solvents must hold 8 numbers, got 1'),
    ({'snr_db': 1e300}, r'plant two_link_robot: snr_db must be a number of dB in \[-20, 120\], '
                        r'got 1e\+300'),
])
def test_bad_configuration_fails_before_the_run(overrides, message):
    """A value of the wrong kind fails in ``load_parameters``, a wrong value of the right
    kind in ``build_plant`` or ``build_controller``; either is before the first step."""
    with pytest.raises(ConfigError, match=message):
        parameters = load_parameters(ROBOT, overrides)
        build_controller(parameters, build_plant(parameters))


@pytest.mark.parametrize('overrides', [
    {'desired_poles_real': [0.85, 0.85, 0.75, 0.75],
     'desired_poles_imag': [0.1, -0.1, 0.15, -0.15]},
    {'desired_solvents': [0.8, 0.1, 0.0, 0.7, 0.85, 0.0, 0.05, 0.75]},
], ids=['complex poles', 'given solvents'])
def test_the_robot_loop_places_complex_poles_and_given_solvents(overrides):
    """The config's other two ways to give the roots, through a closed loop at 30 dB."""
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.placement import pole_distance
    from blockroots_ros.core.simulation import state_feedback_poles
    parameters = load_parameters(ROBOT, {'seed': 0, **overrides})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    desired = controller.desired.eigenvalues
    given = overrides.get('desired_solvents')
    if given is not None:
        np.testing.assert_array_equal(controller.desired.solvents, np.reshape(given, (2, 2, 2)))
        np.testing.assert_allclose(np.sort(desired.real), [0.7, 0.75, 0.8, 0.85], atol=1e-12)
    for r in build_reference(parameters, 1200, 2):
        plant.step(controller.step(plant.output(), r))
    assert controller.closed_at is not None and controller.closed_at < 1000
    design = controller.design
    assert pole_distance(state_feedback_poles(design.model, design.K), desired) < 1e-6
    if given is not None:  # used as given: never replaced by a choice
        np.testing.assert_array_equal(controller.controller.solvents, np.reshape(given, (2, 2, 2)))
    truth = plant.innovations_model()
    assert np.abs(state_feedback_poles(truth, design.K)).max() < 1.0
    assert relative_parameter_error(truth.theta, controller.model.theta) < 0.01


@pytest.mark.parametrize('none', [[], [0.0]])
def test_desired_solvents_of_none_or_one_zero_mean_none(none):
    """ROS parameters cannot be empty arrays, so ``[0.0]`` stands for none, as ``[]`` does."""
    parameters = load_parameters(ROBOT, {'desired_solvents': none})
    controller = build_controller(parameters, build_plant(parameters))
    assert controller.desired.solvents is None
    np.testing.assert_allclose(np.sort(controller.desired.eigenvalues.real),
                               sorted(parameters['desired_poles_real']), atol=0)


def test_desired_roots_validation():
    with pytest.raises(UnstableRootsError):
        DesiredRoots.from_eigenvalues([0.5, 1.0, 0.2, 0.1], 2)
    with pytest.raises(NotBlockControllableError, match='rank 2 of 4'):
        robust_solvents(np.eye(4), np.eye(4, 2), [0.5, 0.4, 0.3, 0.2])


def test_cli_writes_report_and_summary(tmp_path):
    out = tmp_path / 'run'
    subprocess.run([sys.executable, '-m', 'blockroots_ros.sim', '--plant', 'two_link_robot',
                    '--steps', '900', '--seed', '0', '--out', str(out)], check=True,
                   capture_output=True, timeout=300)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['plant'] == 'two_link_robot' and summary['steps'] == 900
    assert summary['xi_1000'] is None  # the run ends before k = 1000
    assert summary['xi_final'] > 0
    assert (out / 'report.png').stat().st_size > 10000


def test_a_loop_that_diverges_stops_where_it_overflows_and_keeps_what_came_before(tmp_path):
    """At step 600 the robot's A is scaled by 4 (eigenvalues up to about 3.6), which 20 N m
    cannot hold: the run stops with a warning where the numbers overflow, and the record,
    the summary (strict JSON) and the report keep the samples before."""
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, summarize
    from blockroots_ros.core.state_space_plant import PlantSwitch
    from blockroots_ros.plots import write_run
    parameters = load_parameters(ROBOT)
    plant = two_link_robot(seed=0, schedule=[PlantSwitch(600, A=4.0 * two_link_robot().A,
                                                          label='fast')])
    controller = build_controller(parameters, plant)
    reference = build_reference(parameters, 1500, plant.p)
    with np.errstate(all='ignore'), pytest.warns(UserWarning, match=r'the loop diverged: .*'
                                                 r'overflowed.*; the run stops at step \d+ of '
                                                 r'1500') as caught:
        record = simulate(plant, controller, reference)
    stopped = record.diverged_at
    print(f'stopped at {stopped}: {[str(w.message) for w in caught][-1]}')
    assert 600 < stopped < 1500
    assert record.y.shape == (stopped, 2) and record.u.shape == (stopped, 2)
    assert record.r.shape == (stopped, 2) and record.xi.shape == (stopped,)
    assert np.isfinite(record.y).all() and np.abs(record.y[-1]).max() > 1e100
    np.testing.assert_array_equal(record.r, reference[:stopped])
    summary = summarize(record)
    assert summary['steps'] == stopped and summary['diverged_at'] == stopped
    assert summary['stable'] is False
    write_run(record, summary, str(tmp_path), 'diverged')

    def refuse(constant):
        raise ValueError(f'{constant} in summary.json')

    written = json.loads((tmp_path / 'summary.json').read_text(), parse_constant=refuse)
    assert written['diverged_at'] == stopped
    assert (tmp_path / 'report.png').stat().st_size > 10000


@pytest.mark.parametrize('steps', [0, 1, 100])
def test_the_summary_of_a_short_run_is_strict_json_itself(tmp_path, steps):
    """No samples, or a loop still open at the end (no poles placed): the values that do
    not exist are null, and summarize's dict is JSON as it is."""
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, summarize
    from blockroots_ros.plots import write_run
    parameters = load_parameters(ROBOT)
    plant = build_plant(parameters)
    record = simulate(plant, build_controller(parameters, plant),
                      build_reference(parameters, steps, plant.p))
    summary = summarize(record)
    text = json.dumps(summary, allow_nan=False)
    assert summary['steps'] == steps and summary['diverged_at'] is None
    assert summary['achieved_poles'] == [[None, None]] * 4  # the loop is open
    assert summary['pole_error'] is None and summary['closed_at'] is None
    assert (summary['xi_final'] is None) == (steps == 0)
    assert (summary['tracking_rms'] == [None, None]) == (steps == 0)  # 1: its last sample
    write_run(record, summary, str(tmp_path), 'short')
    assert json.loads((tmp_path / 'summary.json').read_text()) == json.loads(text)


def test_a_run_to_the_end_has_no_divergence(robot_runs):
    assert all(summary['diverged_at'] is None for summary in robot_runs)


def test_json_ready_writes_what_json_cannot_carry_as_null():
    from blockroots_ros.plots import json_ready
    value = {'a': [1.0, float('nan'), np.float64(np.inf)], 'b': (-np.inf, 2), 'c': 'x',
             'd': {'e': float('-inf'), 'f': None, 'g': True}}
    ready = json_ready(value)
    assert ready == {'a': [1.0, None, None], 'b': [None, 2], 'c': 'x',
                     'd': {'e': None, 'f': None, 'g': True}}
    assert json.loads(json.dumps(ready, allow_nan=False)) == ready


def test_cli_reports_a_bad_configuration(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'blockroots_ros.sim', '--plant', 'nope'],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and 'unknown plant' in result.stderr


def test_cli_refuses_an_out_folder_it_cannot_write_before_the_run(tmp_path, capsys):
    from blockroots_ros.sim import main
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    with pytest.raises(SystemExit) as exit_info:
        main(['--steps', '100000', '--out', str(blocker / 'run')])  # would take minutes
    assert exit_info.value.code == 2
    assert f'--out {blocker / "run"}: cannot create the folder: Not a directory' in \
        capsys.readouterr().err


def test_adapt_then_output_is_control_and_checks_the_order(rng):
    from blockroots_ros.core.exceptions import StepOrderError
    from blockroots_ros.core.self_tuning import BlockRootController, EstimatorStatus
    plant = two_link_robot()
    model = plant.innovations_model()
    desired = DesiredRoots.from_eigenvalues([0.85, 0.8, 0.75, 0.7], 2)
    whole, split = (BlockRootController(2, 2, 2, desired, min_open_loop_steps=5, seed=1)
                    for _ in range(2))
    ready = EstimatorStatus(True, 0.0)
    for _ in range(40):
        x, r = rng.standard_normal(4), rng.standard_normal(2)
        expected = whole.control(x, model, r, ready)
        split.adapt(model, ready)
        np.testing.assert_array_equal(split.output(x, r), expected)
    assert split.closed_loop and split.counters.gain_updates == whole.counters.gain_updates
    with pytest.raises(StepOrderError, match='call adapt'):
        split.output(np.zeros(4), np.zeros(2))
    split.adapt(model, ready)
    with pytest.raises(StepOrderError, match='already called for step 40'):
        split.adapt(model, ready)


@pytest.mark.parametrize('estimate_delay', [0, 1])
def test_estimate_delay_decides_which_estimate_u_uses(estimate_delay):
    """With delay 1, u(k) uses the estimate after y(k-1): the update on y(k) comes after it."""
    parameters = load_parameters(ROBOT, {'estimate_delay': estimate_delay})
    plant = build_plant(parameters)
    engines = [build_controller(parameters, plant) for _ in range(2)]
    reference = np.array([0.5, 0.25])
    for _ in range(900):  # both see the same y; the plant follows the first one's u
        y = plant.output()
        u, twin = (engine.step(y, reference) for engine in engines)
        np.testing.assert_array_equal(u, twin)
        plant.step(u)
    assert all(engine.closed_loop for engine in engines)
    # the next sample: the second engine's identifier sees a y(k) that is way off
    seen = []
    estimator = engines[1].estimator
    update = estimator.update
    estimator.update = lambda y, u: seen.append(estimator.model) or update(y * 100.0, u)
    y = plant.output()
    first, second = (engine.step(y, reference) for engine in engines)
    assert len(seen) == 1
    if estimate_delay == 1:
        np.testing.assert_array_equal(first, second)
        # and u came from the estimate the update started from
        assert engines[1].design.model is seen[0]
    else:
        assert np.max(np.abs(first - second)) > 1e-6


def test_estimate_delay_first_sample_uses_its_own_estimate():
    parameters = load_parameters(ROBOT, {'estimate_delay': 1})
    plant = build_plant(parameters)
    engine = build_controller(parameters, plant)
    engine.step(np.array([0.1, -0.2]), np.zeros(2))
    assert engine.estimator.samples == 1  # sample 0 is identified before it is controlled
    assert engine.design is None or engine.design.model is engine.estimator.model


TANK = config_path('quadruple_tank')


def test_quadruple_tank_from_its_plant_file_closes_tracks_and_identifies():
    """Johansson's quadruple tank, a plant given as a file, with settings not tuned on it.

    Over seeds 0-39 (``benchmarks/robot_seeds.py --plant quadruple_tank --steps 3000``)
    xi(1000) is below 1 % on all 40 and the worst steady-state error 1.3 %.
    """
    summary = run(load_parameters(TANK, {'seed': 0}), 3000)
    assert summary['plant'] == 'quadruple_tank' and summary['stable']
    assert summary['closed_at'] is not None and summary['closed_at'] < 1000
    assert summary['xi_1000'] < 0.01
    assert max(summary['steady_state_error']) < 0.02
    assert max(summary['overshoot']) < 0.15


def test_quadruple_tank_readapts_when_its_valves_make_it_nonminimum_phase():
    """At sample 1500 the valves move to Johansson's point P+: a zero at s = +0.0128 rad/s.

    The change detector restarts the identifier, and the loop tracks again on the
    non-minimum-phase plant with a model of it.
    """
    from blockroots_ros.config import build_reference
    from blockroots_ros.core.simulation import simulate, step_metrics
    parameters = load_parameters(TANK, {'seed': 0, 'plant': 'quadruple_tank_switch_plant.yaml'})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    record = simulate(plant, controller, build_reference(parameters, 4500, 2))
    assert plant.switch_steps() == [1500] and plant.regime.label == 'nonminimum_phase'
    assert controller.estimator.restarts == 1 and controller.estimator.warm_started
    assert record.final['loop_spectral_radius'] < 1.0
    assert record.xi[-1] < 0.01  # against the new plant's own innovations model
    steady, _ = step_metrics(record.y, record.r, 3000)
    assert max(steady) < 0.02


def test_the_engine_runs_a_three_input_three_output_plant():
    """Nothing in the engine is 2 x 2: an order-2 ARMAX plant file with p = m = 3 (n = 6)."""
    from blockroots_ros.core import plant_from_config, relative_parameter_error, square_wave
    from blockroots_ros.core.simulation import state_feedback_poles
    coefficient_rng = np.random.default_rng(5)
    A = np.array([[[-0.6, 0.1, 0.0], [0.05, -0.5, 0.1], [0.0, 0.1, -0.7]],
                  [[0.1, 0.0, 0.02], [0.0, 0.08, 0.0], [0.03, 0.0, 0.12]]])
    B = np.array([np.eye(3) + 0.2 * coefficient_rng.uniform(-1, 1, (3, 3)),
                  0.3 * coefficient_rng.uniform(-1, 1, (3, 3))])
    D = np.array([0.3 * np.eye(3), 0.05 * np.eye(3)])
    plant = plant_from_config({'type': 'armax', 'A': A.tolist(), 'B': B.tolist(),
                               'D': D.tolist(), 'noise_cov': (0.01 * np.eye(3)).tolist()})
    poles = [0.6, 0.55, 0.5, 0.45, 0.4, 0.35]
    controller = SelfTuningController(3, 3, 2, DesiredRoots.from_eigenvalues(poles, 3),
                                      u_min=-5 * np.ones(3), u_max=5 * np.ones(3))
    reference = square_wave(1500, [1.0, 0.5, -0.5], [200, 200, 200])
    for r in reference:
        plant.step(controller.step(plant.output(), r))
    truth = plant.innovations_model()
    assert controller.closed_at is not None
    assert relative_parameter_error(truth.theta, controller.model.theta) < 0.02
    placed = np.sort(state_feedback_poles(controller.model, controller.design.K).real)
    np.testing.assert_allclose(placed, sorted(poles), atol=1e-6)  # on the estimate
    true_loop = state_feedback_poles(truth, controller.design.K)
    assert np.abs(true_loop).max() < 1.0


@pytest.mark.parametrize('poles', [[0.5, 0.4], [0.5 + 0.2j, 0.5 - 0.2j]])
def test_the_engine_runs_a_single_input_single_output_plant(poles):
    """p = m = 1: a solvent is a (possibly complex) scalar, and no choice of it fails."""
    from blockroots_ros.core import plant_from_config, relative_parameter_error, square_wave
    from blockroots_ros.core.simulation import state_feedback_poles
    plant = plant_from_config({'type': 'armax', 'A': [[[-1.5]], [[0.7]]],
                               'B': [[[1.0]], [[0.5]]], 'D': [[[-0.2]], [[0.0]]],
                               'noise_cov': [[0.01]]})
    controller = SelfTuningController(1, 1, 2, DesiredRoots.from_eigenvalues(poles, 1),
                                      u_min=[-5.0], u_max=[5.0])
    for r in square_wave(1500, [1.0], [200]):
        plant.step(controller.step(plant.output(), r))
    truth = plant.innovations_model()
    assert controller.closed_at is not None
    assert controller.rejected_designs['design_failed'] == 0
    assert relative_parameter_error(truth.theta, controller.model.theta) < 1e-3
    placed = state_feedback_poles(controller.model, controller.design.K)
    np.testing.assert_allclose(np.sort_complex(placed), np.sort_complex(poles), atol=1e-8)
    achieved = state_feedback_poles(truth, controller.design.K)
    np.testing.assert_allclose(np.sort_complex(achieved), np.sort_complex(poles), atol=0.02)


@pytest.mark.parametrize('arguments, message', [
    ((10.0, [1.0], [10]), 'steps must be a non-negative integer, got 10.0'),
    ((10, [1.0], [10.5]), r'periods must be integers of at least 2 samples, got \[10.5\]'),
    ((10, [1.0], [1]), r'periods must be integers of at least 2 samples, got \[1\]'),
    ((10, [1.0, 0.5], [10]), 'amplitudes and periods must have the same length, got 2 and 1'),
    ((10, [True], [10]), 'amplitudes must be a real numeric array'),
])
def test_square_wave_refuses_what_it_would_have_truncated(arguments, message):
    from blockroots_ros.core import square_wave
    with pytest.raises((ValueError, TypeError), match=f'^{message}'):  # NotRealError: TypeError
        square_wave(*arguments)


@pytest.mark.parametrize('arguments, message', [
    ((10.0, 2), 'samples must be a positive integer, got 10.0'),
    ((10, True), 'channels must be a positive integer, got True'),
    ((0, 2), 'samples must be a positive integer, got 0'),
])
def test_prbs_refuses_sizes_of_the_wrong_kind(arguments, message):
    from blockroots_ros.core import prbs
    with pytest.raises(ParameterError, match=f'^{message}$'):
        prbs(*arguments)


def test_simulate_refuses_a_reference_or_lengths_that_do_not_fit():
    from blockroots_ros.core.simulation import simulate

    parameters = load_parameters(ROBOT, {'seed': 0})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    with pytest.raises(ShapeError, match=r'reference must have shape \(any, 2\), got \(10, 3\)'):
        simulate(plant, controller, np.zeros((10, 3)))
    with pytest.raises(ShapeError, match=r'steps must lie in 0..10 \(the reference has 10 '
                                         r'samples\), got 20'):
        simulate(plant, controller, np.zeros((10, 2)), steps=20)
    with pytest.raises(ParameterError, match='pole_interval must be an integer of at least 1'):
        simulate(plant, controller, np.zeros((10, 2)), pole_interval=0)
    assert plant.k == 0  # nothing ran
    record = simulate(plant, controller, np.zeros((10, 2)), steps=5)
    assert record.y.shape == (5, 2) and plant.k == 5


def test_simulate_warns_of_a_plant_switch_after_the_run():
    import warnings

    from blockroots_ros.core.simulation import simulate

    parameters = load_parameters(ROBOT, {'seed': 0, 'schedule': ['unstable_real@40']})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    with pytest.warns(UserWarning, match=r'plant switches at steps \[40\] come after the last '
                                         r'sample of this run \(29\); they never happen'):
        simulate(plant, controller, np.zeros((30, 2)))
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        simulate(plant, controller, np.zeros((30, 2)))  # samples 30-59 see the switch
