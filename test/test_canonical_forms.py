import numpy as np
import pytest

from blockroots_ros.core import (
    NotBlockControllableError,
    NotBlockObservableError,
    ShapeError,
    block_controllable_form,
    block_observable_form,
    observable_form_coefficients,
    observable_realization,
)
from blockroots_ros.core.paper_examples import example1_jet, example3_robot
from conftest import match_error


def test_example1_observable_form_to_four_decimals():
    jet = example1_jet()
    form = block_observable_form(jet.A, jet.B, jet.C)
    np.testing.assert_allclose(form.A, jet.A_o, rtol=0, atol=5e-5)
    np.testing.assert_allclose(form.B, jet.B_o, rtol=0, atol=5e-5)
    np.testing.assert_allclose(form.C, [[0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-12)


def test_example1_facts_from_notes():
    jet = example1_jet()
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(jet.A).real),
                               [-3.5, -2.5, -1.5, -0.5], atol=2e-4)
    controllability = np.hstack([jet.B, jet.A @ jet.B])
    assert np.linalg.matrix_rank(controllability) == 4
    assert 500 < np.linalg.cond(controllability) < 600  # about 544


@pytest.mark.parametrize('outputs, degree', [(1, 3), (2, 2), (2, 3), (3, 2)])
def test_observable_form_structure(rng, outputs, degree):
    size = outputs * degree
    A = rng.normal(size=(size, size))
    B = rng.normal(size=(size, 2))
    C = rng.normal(size=(outputs, size))
    form = block_observable_form(A, B, C)
    np.testing.assert_allclose(form.A, np.linalg.solve(form.T, A @ form.T))
    coefficients = observable_form_coefficients(form.A, outputs)  # checks the identity blocks
    expected_C = np.zeros((outputs, size))
    expected_C[:, -outputs:] = np.eye(outputs)
    np.testing.assert_allclose(form.C, expected_C, atol=1e-9)
    rebuilt = observable_realization(coefficients, np.zeros((degree, outputs, 2)))
    np.testing.assert_allclose(rebuilt.A, form.A, atol=1e-8)
    assert match_error(np.linalg.eigvals(form.A), np.linalg.eigvals(A)) < 1e-8


@pytest.mark.parametrize('inputs, degree', [(1, 3), (2, 2), (3, 2)])
def test_controllable_form_structure(rng, inputs, degree):
    size = inputs * degree
    A = rng.normal(size=(size, size))
    B = rng.normal(size=(size, inputs))
    C = rng.normal(size=(2, size))
    form = block_controllable_form(A, B, C)
    expected_B = np.zeros((size, inputs))
    expected_B[-inputs:] = np.eye(inputs)
    np.testing.assert_allclose(form.B, expected_B, atol=1e-9)
    shifted = np.zeros((size - inputs, size))
    shifted[:, inputs:] = np.eye(size - inputs)
    np.testing.assert_allclose(form.A[:-inputs], shifted, atol=1e-9)
    np.testing.assert_allclose(form.C, C @ form.T)


def test_example3_realization_matches_delta_and_markov_parameters():
    robot = example3_robot()
    form = observable_realization(robot.A_hat, robot.B_hat)
    characteristic = np.poly(form.A)
    np.testing.assert_allclose(characteristic, [1.0, -3.1347, 3.6696, -1.9014, 0.3679],
                               atol=2e-4)
    np.testing.assert_allclose(form.C @ form.B, robot.N[0], atol=1e-12)
    np.testing.assert_allclose(form.C @ form.A @ form.B, robot.N[1] + 3.135 * robot.N[0],
                               atol=2e-3)


def test_not_block_observable_reports_rank_and_condition():
    A = np.diag([0.1, 0.2, 0.3, 0.4])
    C = np.array([[1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]])
    with pytest.raises(NotBlockObservableError, match=r'rank 2 of 4 and condition number') as info:
        block_observable_form(A, np.ones((4, 1)), C)
    assert info.value.rank == 2
    assert info.value.condition > 1e10


def test_not_block_controllable_reports_rank():
    A = np.diag([0.1, 0.2, 0.3, 0.4])
    B = np.zeros((4, 2))
    B[0, 0] = B[1, 1] = 1.0
    with pytest.raises(NotBlockControllableError, match='rank 2 of 4') as info:
        block_controllable_form(A, B, np.eye(4))
    assert info.value.expected_rank == 4


@pytest.mark.parametrize('A, B, C, message', [
    (np.zeros((3, 4)), np.zeros((3, 1)), np.zeros((1, 4)), 'A must be a square matrix'),
    (np.eye(4), np.zeros((3, 1)), np.zeros((1, 4)), r'B must have shape \(4, any\)'),
    (np.eye(4), np.zeros((4, 1)), np.zeros((2, 3)), r'C must have shape \(any, 4\)'),
    (np.eye(3), np.zeros((3, 1)), np.zeros((2, 3)), 'multiple of the number of outputs'),
    (np.full((2, 2), np.inf), np.zeros((2, 1)), np.zeros((1, 2)), 'A holds 4 NaN or Inf'),
])
def test_bad_systems(A, B, C, message):
    with pytest.raises(ValueError, match=message):
        block_observable_form(A, B, C)


def test_observable_form_coefficients_rejects_other_structure():
    with pytest.raises(ShapeError, match='not in block observable form'):
        observable_form_coefficients(np.eye(4), 2)
