"""The block-root controller's own rules: rejected designs, and choices off the control path.

The closed loops with a plant are in ``test_self_tuning.py``; these drive
:class:`BlockRootController` with a fixed model, one step at a time.
"""

import concurrent.futures

import numpy as np
import pytest

from blockroots_ros.core import ArmaxModel, DesiredRoots
from blockroots_ros.core.block_root_controller import BlockRootController
from blockroots_ros.core.estimator_status import EstimatorStatus
from blockroots_ros.core.exceptions import DesignError
from blockroots_ros.core.plants import two_link_robot
from blockroots_ros.core.solvent_design import SolventChoice

POLES = [0.85, 0.8, 0.75, 0.7]
READY = EstimatorStatus(True, 1e-4)


@pytest.fixture(scope='module')
def robot_model():
    return two_link_robot().innovations_model()


class ManualExecutor(concurrent.futures.Executor):
    """Runs what is submitted only when told to, so a test decides when a choice is in."""

    def __init__(self):
        self.waiting = []

    def submit(self, function, *args, **kwargs):
        future = concurrent.futures.Future()
        self.waiting.append((future, function, args, kwargs))
        return future

    def finish(self):
        for future, function, args, kwargs in self.waiting:
            future.set_result(function(*args, **kwargs))
        self.waiting.clear()


def _step(controller, model, steps=1, status=READY):
    return [controller.control(np.zeros(4), model, np.zeros(2), status) for _ in range(steps)]


def _with_B(model, B):
    """``model`` with its ``B`` coefficients replaced by ``B``."""
    return ArmaxModel(model.A, B, model.D, model.noise_cov)


def _assert_places(controller, model, poles=POLES):
    """The gains in force place ``poles`` on ``model``: ``eig(A_o - B_o K_FB)``."""
    form = model.innovations_form()
    placed = np.linalg.eigvals(form.A_o - form.B_o @ controller.design.K)
    np.testing.assert_allclose(np.sort(placed.real), sorted(poles), atol=1e-8)


@pytest.mark.parametrize('objective', ['robust', 'gain'])
def test_the_loop_stays_open_until_a_choice_on_the_executor_is_in(robot_model, objective):
    """The unit-vector solvents' design passes every check on the robot (|K_FB| 1281
    against 154 for the robust ones), yet the loop must not close on it while the
    choice runs: it keeps its start-up excitation until the chosen solvents are in."""
    desired = DesiredRoots.from_eigenvalues(POLES, 2)
    in_line = BlockRootController(2, 2, 2, desired, solvent_objective=objective, seed=3)
    _step(in_line, robot_model)
    assert in_line.closed_at == 0 and in_line.counters.solvent_choices == 1
    executor = ManualExecutor()
    background = BlockRootController(2, 2, 2, desired, solvent_objective=objective, seed=3,
                                     solvent_executor=executor)
    open_loop = BlockRootController(2, 2, 2, desired, seed=3, close_loop_xi=0.0)
    inputs = _step(background, robot_model, 5)
    assert background.design is not None  # on the unit-vector solvents
    assert not background.closed_loop and len(executor.waiting) == 1  # one choice, not five
    np.testing.assert_array_equal(inputs, _step(open_loop, robot_model, 5))  # the excitation
    executor.finish()
    _step(background, robot_model)
    assert background.closed_at == 5 and background.counters.solvent_choices == 1
    np.testing.assert_allclose(background.solvents, in_line.solvents, rtol=1e-12)
    np.testing.assert_allclose(background.design.K, in_line.design.K, rtol=1e-9)


def test_a_model_without_dc_gain_fails_the_feedforward_and_keeps_the_last_gains(robot_model):
    """``B(1) = 0``: ``C (I - A + B K)^-1 B`` is singular for every ``K`` (eq. 48)."""
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2))
    good = controller.redesign(robot_model)
    assert good is not None
    B = robot_model.B.copy()
    B[1] = -B[0]
    no_dc_gain = _with_B(robot_model, B)
    assert controller.redesign(no_dc_gain) is None
    assert controller.rejected_designs == {'not_block_controllable': 0, 'ill_conditioned': 0,
                                           'design_failed': 1}
    assert 'design_failed' in controller.counters.last_rejection
    assert controller.design is good
    assert controller.counters.feedforward_updates == 0  # no K_FF gives unit DC gain


def _dc_gain(model, K, F):
    """``C (I - A + B K)^-1 B F`` of ``model``'s innovations form: ``I`` for eq. 48's F."""
    form = model.innovations_form()
    n = form.A_o.shape[0]
    return form.C_o @ np.linalg.solve(np.eye(n) - form.A_o + form.B_o @ K, form.B_o) @ F


def _kept_gains_on(model, new_model, status):
    """A controller whose design on ``model`` is kept at a rejected step on ``new_model``.

    Its solvents are given, so that closing the loop chooses none.
    """
    solvents = DesiredRoots.from_eigenvalues(POLES, 2).unit_solvents()
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_solvents(solvents))
    good = controller.redesign(model)
    K, F = good.K.copy(), good.F.copy()
    controller.max_gain_norm = 0.5 * np.linalg.norm(K)  # every new design is rejected
    _step(controller, model, steps=7)
    _step(controller, new_model, status=status)  # step 7
    assert controller.closed_loop and controller.closed_at == 0
    assert controller.rejected_designs['ill_conditioned'] == 8
    assert controller.design is good and good.step == 0 and good.model is model
    np.testing.assert_array_equal(good.K, K)
    return controller, K, F


@pytest.mark.parametrize('B_scale', [0.9, 1.15])
def test_a_rejected_design_keeps_K_FB_and_gives_K_FF_for_it_on_the_new_estimate(robot_model,
                                                                               B_scale):
    """eq. 48 for the kept ``K_FB`` on the estimate of the rejected design's step."""
    moved = _with_B(robot_model, B_scale * robot_model.B)
    controller, K, F = _kept_gains_on(robot_model, moved, READY)
    design = controller.design
    assert design.feedforward_step == 7
    assert controller.counters.feedforward_updates == 7  # steps 1-6 on the same model too
    np.testing.assert_allclose(_dc_gain(moved, K, design.F), np.eye(2), atol=1e-9)
    # the kept K_FF would have missed the new model's DC gain by about the change of B
    assert np.abs(_dc_gain(moved, K, F) - np.eye(2)).max() > 0.02


@pytest.mark.parametrize('case', ['uncertain estimate', 'unstable loop'])
def test_a_rejected_design_keeps_K_FF_on_an_uncertain_estimate_or_an_unstable_loop(robot_model,
                                                                                    case):
    """An estimate not certain enough to close the loop on (a restart's) does not move
    ``K_FF``; nor does one on which the kept ``K_FB`` is unstable, since that loop has no
    steady state for eq. 48 to give unit gain to."""
    if case == 'unstable loop':
        new_model, status = _with_B(robot_model, -robot_model.B), READY
    else:
        new_model = _with_B(robot_model, 1.15 * robot_model.B)
        status = EstimatorStatus(True, 0.5)  # above close_loop_xi, as after a restart
    controller, K, F = _kept_gains_on(robot_model, new_model, status)
    form = new_model.innovations_form()
    radius = np.abs(np.linalg.eigvals(form.A_o - form.B_o @ K)).max()
    assert radius > 1.0 if case == 'unstable loop' else radius < 1.0
    assert controller.design.feedforward_step == 6
    assert controller.counters.feedforward_updates == 6  # steps 1-6: closed at 0
    np.testing.assert_allclose(controller.design.F, F, rtol=1e-12)


def _repeated_choice(A, B, eigenvalues, **keywords):
    """A choice whose two solvents are the same: not a complete set."""
    solvent = np.diag(np.real(eigenvalues[:2]))
    return SolventChoice(np.array([solvent, solvent]), 1.0, [eigenvalues[:2]] * 2)


def _failing_choice(A, B, eigenvalues, **keywords):
    raise DesignError('no choice of latent vectors gave a valid design')


def test_chosen_solvents_that_are_not_a_complete_set_count_as_ill_conditioned(robot_model,
                                                                                monkeypatch):
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2))
    good = controller.redesign(robot_model)
    monkeypatch.setattr('blockroots_ros.core.solvent_rechoice.choose_solvents',
                        _repeated_choice)
    assert controller.choose_solvents(robot_model)
    assert controller.redesign(robot_model) is None
    assert controller.rejected_designs['ill_conditioned'] == 1
    assert 'Vandermonde' in controller.counters.last_rejection
    assert controller.design is good


def test_a_failed_choice_is_counted_and_tried_again_after_rechoose_interval(robot_model,
                                                                            monkeypatch):
    """The loop then closes on the solvents it has (the unit-vector ones at start-up)."""
    monkeypatch.setattr('blockroots_ros.core.solvent_rechoice.choose_solvents',
                        _failing_choice)
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2),
                                     rechoose_interval=10)
    unit = controller.solvents.copy()
    _step(controller, robot_model)
    assert controller.closed_at == 0 and controller.counters.solvent_choices == 0
    np.testing.assert_array_equal(controller.solvents, unit)
    assert controller.rejected_designs['design_failed'] == 1
    assert controller.counters.last_rejection == ('step 0: design_failed: choosing solvents: '
                                                  'no choice of latent vectors gave a valid '
                                                  'design')
    _step(controller, robot_model, 9)
    assert controller.rejected_designs['design_failed'] == 1  # not every step
    monkeypatch.undo()
    _step(controller, robot_model)  # step 10
    assert controller.counters.solvent_choices == 1
    assert not np.allclose(controller.solvents, unit)
    _assert_places(controller, robot_model)


def test_a_closed_loop_keeps_its_solvents_until_the_choice_for_new_roots_is_in(robot_model):
    """New desired eigenvalues in real time: until the worker's choice is in, the loop goes
    on re-designing on the solvents it has, instead of the unit-vector ones of the new
    roots (which need |K_FB| 1281 here against 154)."""
    executor = ManualExecutor()
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2),
                                     solvent_executor=executor)
    _step(controller, robot_model)
    executor.finish()
    _step(controller, robot_model)
    assert controller.closed_loop and controller.counters.solvent_choices == 1
    in_use = controller.solvents.copy()
    gain = controller.design.K.copy()
    new_poles = [0.9, 0.85, 0.8, 0.6]
    controller.desired = DesiredRoots.from_eigenvalues(new_poles, 2)
    updates = controller.counters.gain_updates
    _step(controller, robot_model, 3)
    assert len(executor.waiting) == 1  # the choice for the new roots runs
    np.testing.assert_array_equal(controller.solvents, in_use)
    assert controller.counters.gain_updates == updates + 3  # re-designed on them
    np.testing.assert_allclose(controller.design.K, gain, rtol=1e-12)
    assert sum(controller.rejected_designs.values()) == 0
    executor.finish()
    _step(controller, robot_model)
    assert controller.counters.solvent_choices == 2
    _assert_places(controller, robot_model, new_poles)


def _weaker_second_output(model):
    """``model`` with the second output's rows of ``B`` divided by 4: the solvents chosen
    on ``model`` need 3.8 times the gain on it (robust), or 67 times (smallest gain)."""
    B = model.B.copy()
    B[:, 1] /= 4.0
    return _with_B(model, B)


@pytest.mark.parametrize('objective', ['robust', 'gain'])
def test_a_closed_loop_chooses_again_at_once_when_its_gain_has_tripled(robot_model, objective):
    """The model moves so that the solvents in use need over three times the gain of the
    last choice: the choice is made on that step, not ``rechoose_interval`` steps after the
    last one (a move of the model alone waits for the interval)."""
    desired = DesiredRoots.from_eigenvalues(POLES, 2)
    controller = BlockRootController(2, 2, 2, desired, rechoose_interval=10, seed=3,
                                     solvent_objective=objective)
    _step(controller, robot_model)
    assert controller.closed_at == 0 and controller.counters.solvent_choices == 1
    first_gain = np.linalg.norm(controller.design.K)
    weaker = _weaker_second_output(robot_model)
    kept = BlockRootController(2, 2, 2, DesiredRoots.from_solvents(controller.solvents))
    kept_gain = np.linalg.norm(kept.redesign(weaker).K)
    assert kept_gain > 3 * first_gain  # what the choice must not wait with
    _step(controller, weaker)  # step 1
    assert controller.counters.solvent_choices == 2
    assert np.linalg.norm(controller.design.K) < kept_gain / 3
    _assert_places(controller, weaker)
    _step(controller, weaker, 20)
    assert controller.counters.solvent_choices == 2  # the new gain is the one to compare with


def test_a_failed_choice_on_a_grown_gain_is_tried_again_after_rechoose_interval(robot_model,
                                                                                 monkeypatch):
    """The gain stays over three times the chosen one after the failure, yet the choice
    is not tried every step: the next attempt waits for the interval."""
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2),
                                     rechoose_interval=10, seed=3)
    _step(controller, robot_model)
    monkeypatch.setattr('blockroots_ros.core.solvent_rechoice.choose_solvents',
                        _failing_choice)
    weaker = _weaker_second_output(robot_model)
    _step(controller, weaker)  # step 1: tried at once, and fails
    assert controller.rejected_designs['design_failed'] == 1
    _step(controller, weaker, 9)  # steps 2-10
    assert controller.rejected_designs['design_failed'] == 1
    _step(controller, weaker)  # step 11: the gain is still grown, the interval has passed
    assert controller.rejected_designs['design_failed'] == 2
    assert controller.counters.solvent_choices == 1


def test_a_grown_gain_on_an_uncertain_estimate_waits_for_rechoose_interval(robot_model):
    """An estimate with ``xi_hat`` above ``close_loop_xi`` (a restarted estimator's) is no
    better ground for new solvents than for closing the loop: the choice waits."""
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2),
                                     rechoose_interval=10, seed=3)
    _step(controller, robot_model)
    weaker = _weaker_second_output(robot_model)
    uncertain = EstimatorStatus(True, 2 * controller.close_loop_xi)
    _step(controller, weaker, 9, uncertain)  # steps 1-9
    assert controller.counters.solvent_choices == 1
    _step(controller, weaker, 1, uncertain)  # step 10
    assert controller.counters.solvent_choices == 2


def test_rechoose_change_and_rechoose_interval_set_when_a_moved_model_is_chosen_on(robot_model):
    """Both may change at run time (the controller node's parameters): with
    ``rechoose_change`` infinite a move of the model calls for no choice; at 10 % it
    does once ``rechoose_interval`` steps have passed, and a shorter interval takes
    effect from the last choice."""
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2),
                                     rechoose_change=float('inf'), rechoose_interval=10,
                                     seed=3)
    _step(controller, robot_model)  # step 0: the first choice
    stronger = _with_B(robot_model, 4.0 * robot_model.B)  # needs a quarter of the gain
    move = np.linalg.norm(stronger.theta - robot_model.theta) / np.linalg.norm(stronger.theta)
    assert 0.1 < move < 1.0
    _step(controller, stronger, 20)  # steps 1-20: the gain does not grow
    assert controller.counters.solvent_choices == 1
    controller.rechoose_change = 0.1
    _step(controller, stronger)  # step 21
    assert controller.counters.solvent_choices == 2
    controller.rechoose_interval = 5
    strongest = _with_B(robot_model, 8.0 * robot_model.B)  # moved on again, half the gain
    _step(controller, strongest, 4)  # steps 22-25
    assert controller.counters.solvent_choices == 2
    _step(controller, strongest)  # step 26, five after the last choice
    assert controller.counters.solvent_choices == 3
    _assert_places(controller, strongest)


@pytest.mark.parametrize('name, value, message', [
    ('rechoose_change', -0.1, 'rechoose_change must be a non-negative number, got -0.1'),
    ('rechoose_change', float('nan'), 'rechoose_change must be a non-negative number'),
    ('rechoose_change', '0.1', "rechoose_change must be a non-negative number, got '0.1'"),
    ('rechoose_interval', 0, 'rechoose_interval must be an integer of at least 1, got 0'),
    ('rechoose_interval', 2.5, 'rechoose_interval must be an integer'),
])
def test_a_bad_rechoose_setting_is_refused_and_the_old_one_kept(name, value, message):
    controller = BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2))
    kept = getattr(controller, name)
    with pytest.raises(ValueError, match=message):
        setattr(controller, name, value)
    assert getattr(controller, name) == kept
    with pytest.raises(ValueError, match=message):
        BlockRootController(2, 2, 2, DesiredRoots.from_eigenvalues(POLES, 2), **{name: value})
