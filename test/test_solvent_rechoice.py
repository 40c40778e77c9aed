"""What the controller remembers of its solvent choices, and a choice made from a request.

The rules that use them, through a controller and a model, are in
``test_block_root_controller.py`` and ``test_self_tuning.py``.
"""

import numpy as np
import pytest

from blockroots_ros.core.plants import two_link_robot
from blockroots_ros.core.solvent_design import SolventChoice
from blockroots_ros.core.solvent_rechoice import (GAIN_GROWTH, RESEARCH_CERTAINTY,
                                                  ChoiceRecord, ChoiceRequest,
                                                  SolventProposal, propose_solvents)

POLES = np.array([0.85, 0.8, 0.75, 0.7])


@pytest.fixture(scope='module')
def robot_model():
    return two_link_robot().innovations_model()


def _proposal(gain_norm, searched, objective='gain', xi_estimate=0.01, theta=(1.0, 0.0)):
    choice = SolventChoice(np.zeros((2, 2, 2)), gain_norm, [])
    return SolventProposal(choice, searched, None, 1, objective, np.array(theta), xi_estimate)


def test_a_new_record_has_waited_and_sees_every_model_as_moved_but_no_gain_as_grown():
    record = ChoiceRecord()
    assert record.waited(0, 50) and not record.failed
    assert record.moved(np.array([1.0, 2.0]), 0.1)
    assert not record.gain_grown(1e300)
    assert record.refine_within(0.01, 'gain') is None  # no search yet: search


def test_a_taken_choice_sets_the_interval_the_gain_and_the_model_to_compare_with():
    record = ChoiceRecord()
    record.taken(_proposal(10.0, searched=False), step=100)
    assert not record.waited(149, 50) and record.waited(150, 50)
    assert not record.gain_grown(GAIN_GROWTH * 10.0) and record.gain_grown(30.001)
    assert not record.moved(np.array([1.05, 0.0]), 0.1)  # 0.05 of 1.05
    assert record.moved(np.array([1.2, 0.0]), 0.1)
    assert not record.moved(np.array([5.0, 0.0]), float('inf'))
    assert record.searched is None  # a refinement is no search
    record.failed_at(170)
    assert record.failed and not record.waited(219, 50) and record.gain_norm == 10.0
    record.taken(_proposal(12.0, searched=False), step=220)
    assert not record.failed


@pytest.mark.parametrize('objective', ['gain', 'balanced'])
def test_after_a_search_a_choice_refines_until_the_estimate_is_twice_as_certain(objective):
    record = ChoiceRecord()
    record.taken(_proposal(10.0, searched=True, objective=objective, xi_estimate=0.01), 0)
    assert record.last_search(objective) == (10.0, 0.01)
    assert record.refine_within(0.006, objective) == GAIN_GROWTH * 10.0
    assert not record.research_due(float('inf'), objective)  # xi_hat unknown
    certain = 0.01 / RESEARCH_CERTAINTY
    assert record.research_due(certain, objective)
    assert record.refine_within(certain, objective) is None
    other = 'balanced' if objective == 'gain' else 'gain'
    assert record.last_search(other) is None and record.refine_within(0.006, other) is None


def test_robust_solvents_are_never_refined():
    record = ChoiceRecord()
    record.taken(_proposal(10.0, searched=True, objective='robust'), 0)
    assert record.last_search('robust') is None
    assert record.refine_within(0.001, 'robust') is None


@pytest.mark.parametrize('objective', ['robust', 'gain'])
def test_a_proposal_places_the_desired_eigenvalues_on_the_requests_model(robot_model,
                                                                         objective):
    request = ChoiceRequest(7, objective, POLES, np.array([np.diag([0.85, 0.8]),
                                                           np.diag([0.75, 0.7])]),
                            None, 3, robot_model, 0.02)
    proposal = propose_solvents(request)
    assert proposal.error is None and proposal.searched
    assert (proposal.generation, proposal.objective, proposal.xi_estimate) == (7, objective,
                                                                                0.02)
    np.testing.assert_array_equal(proposal.theta, robot_model.theta)
    chosen = np.concatenate([np.linalg.eigvals(S) for S in proposal.choice.solvents])
    np.testing.assert_allclose(np.sort(chosen.real), np.sort(POLES), atol=1e-10)
    np.testing.assert_allclose(np.sort(chosen).imag, 0.0, atol=1e-10)


def test_a_refinement_that_needs_more_than_refine_within_gives_way_to_a_search(robot_model):
    in_use = np.array([np.diag([0.85, 0.8]), np.diag([0.75, 0.7])])
    refined = propose_solvents(ChoiceRequest(1, 'gain', POLES, in_use, np.inf, 3,
                                             robot_model, 0.02))
    assert not refined.searched
    searched = propose_solvents(ChoiceRequest(1, 'gain', POLES, in_use,
                                              0.5 * refined.choice.gain_norm, 3, robot_model,
                                              0.02))
    assert searched.searched and searched.error is None


def test_a_failed_choice_is_a_proposal_with_its_reason(robot_model):
    singular = type(robot_model)(robot_model.A, np.zeros_like(robot_model.B), robot_model.D,
                                 robot_model.noise_cov)
    proposal = propose_solvents(ChoiceRequest(1, 'robust', POLES, np.zeros((2, 2, 2)), None,
                                              3, singular, 0.02))
    assert proposal.choice is None and proposal.searched
    assert proposal.error
