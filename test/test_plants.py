import numpy as np
import pytest
import scipy.signal

from blockroots_ros.core import ShapeError, example2_model, relative_parameter_error
from blockroots_ros.core import spectral_radius
from blockroots_ros.core.paper_examples import example1_jet, example3_robot
from blockroots_ros.core.plants import (
    PlantSwitch,
    armax_example,
    jet,
    load_plant_file,
    plant_from_config,
    robot_variant,
    two_link_robot,
)
from blockroots_ros.core.realization import frequency_response, hinf_norm


def printed_robot_response(points=512):
    robot = example3_robot()
    z = np.exp(1j * np.linspace(0, np.pi, points))
    return np.array([sum(robot.N[i] * w ** (3 - i) for i in range(4)) / np.polyval(
        robot.delta, w) for w in z])


def test_robot_is_a_4_state_realisation_within_1_percent():
    plant = two_link_robot(uncertainty=0.0)
    assert (plant.n, plant.m, plant.p) == (4, 2, 2)
    printed = printed_robot_response()
    ours = frequency_response(plant.A, plant.B, plant.C)
    error = hinf_norm(ours - printed) / hinf_norm(printed)
    print(f'4-state realisation: |H - H_printed|_inf / |H_printed|_inf = {error:.4f}')
    assert error < 0.01


@pytest.mark.parametrize('uncertainty', [0.01, 0.04])
def test_robot_uncertainty_is_the_requested_fraction(uncertainty):
    nominal = two_link_robot(uncertainty=0.0)
    perturbed = two_link_robot(seed=3, uncertainty=uncertainty)
    base = frequency_response(nominal.A, nominal.B, nominal.C)
    delta = frequency_response(perturbed.A, perturbed.B, perturbed.C) - base
    assert hinf_norm(delta) / hinf_norm(base) == pytest.approx(uncertainty, rel=1e-3)


def test_plants_are_seeded_and_deterministic():
    def outputs(seed):
        plant = two_link_robot(seed=seed)
        values = []
        for k in range(50):
            values.append(plant.output())
            plant.step([np.sin(k), np.cos(k)])
        return np.array(values)
    np.testing.assert_array_equal(outputs(4), outputs(4))
    assert not np.allclose(outputs(4), outputs(5))


@pytest.mark.parametrize('make', [two_link_robot, jet, armax_example])
def test_innovations_model_whitens_the_plant(make):
    plant = make(seed=2)
    model = plant.innovations_model()
    rng = np.random.default_rng(0)
    u = rng.standard_normal((4000, plant.m))
    y = plant.run(u)
    residuals = model.residuals(y, u)[200:]
    np.testing.assert_allclose(np.cov(residuals.T), model.noise_cov, rtol=0.1,
                               atol=0.1 * np.abs(model.noise_cov).max())
    lag_one = residuals[1:].T @ residuals[:-1] / residuals.shape[0]
    assert np.abs(lag_one).max() < 0.1 * np.abs(model.noise_cov).max()
    assert model.is_minimum_phase()


def test_run_is_the_open_loop_of_output_and_step():
    u = np.random.default_rng(3).standard_normal((50, 2))
    plant, twin = jet(seed=4), jet(seed=4)
    expected = []
    for control in u:
        expected.append(twin.output())
        twin.step(control)
    np.testing.assert_array_equal(plant.run(u), np.array(expected))
    assert plant.k == 50
    with pytest.raises(ShapeError, match=r'u must have shape \(N, 2\)'):
        plant.run(np.zeros((5, 3)))


def test_armax_example_is_example2():
    plant = armax_example()
    assert relative_parameter_error(example2_model().theta,
                                    plant.innovations_model().theta) < 1e-20


def test_jet_is_zero_order_hold():
    example = example1_jet()
    plant = jet(dt=0.1)
    A, B, *_ = scipy.signal.cont2discrete((example.A, example.B, example.C, np.zeros((2, 2))),
                                          0.1, method='zoh')
    np.testing.assert_allclose(plant.A, A, atol=1e-12)
    np.testing.assert_allclose(plant.B, B, atol=1e-12)


def test_schedule_switches_to_the_variants():
    plant = two_link_robot(schedule=['unstable@10', 'nonminimum_phase@20'])
    assert spectral_radius(plant.innovations_model(0).A) < 1
    assert spectral_radius(plant.innovations_model(15).A) == pytest.approx(1.03, abs=1e-9)
    model = plant.innovations_model(25)
    zeros = np.linalg.eigvals(-np.linalg.solve(model.B[0], model.B[1]))
    assert np.abs(zeros).max() == pytest.approx(1.3, abs=1e-9)
    for _ in range(12):
        plant.step([0.0, 0.0])
    assert plant.regime.label == 'unstable'


def test_variant_rejects_unknown_kind():
    plant = two_link_robot()
    with pytest.raises(ValueError, match="'unstable', 'unstable_real' or 'nonminimum_phase'"):
        robot_variant(plant.A, plant.B, plant.C, 'faster')


def test_unstable_real_variant_moves_only_the_largest_real_pole():
    plant = two_link_robot()
    A, B, C = robot_variant(plant.A, plant.B, plant.C, 'unstable_real')
    before = np.linalg.eigvals(plant.A)
    real = before[np.abs(before.imag) < 1e-12].real
    expected = np.concatenate([before[before != real.max()], [1.02]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(expected),
                               atol=1e-10)
    np.testing.assert_array_equal(B, plant.B)
    np.testing.assert_array_equal(C, plant.C)
    # the references of Fig. 5 stay within the robot's 20 N m: u = G(1)^-1 r
    dc_gain = C @ np.linalg.solve(np.eye(4) - A, B)
    assert np.abs(np.linalg.solve(dc_gain, [0.5, 0.25])).max() < 1.0
    rotation = np.array([[0.9, -0.3], [0.3, 0.9]])
    with pytest.raises(ValueError, match='needs a plant with a real pole'):
        robot_variant(rotation, np.eye(2), np.eye(2), 'unstable_real')


def test_user_plant_from_yaml(tmp_path):
    path = tmp_path / 'plant.yaml'
    path.write_text('type: state_space\ndt: 0.1\nA: [[0.9, 0.1], [0.0, 0.8]]\nB: [[0.0], [1.0]]\n'
                    'C: [[1.0, 0.0]]\nsnr_db: 25\nschedule:\n  - {step: 5, A: [[0.9, 0.1], '
                    '[0.0, 1.1]], label: unstable}\n')
    plant = load_plant_file(str(path), seed=1)
    assert (plant.n, plant.m, plant.p, plant.dt) == (2, 1, 1, 0.1)
    assert plant.switch_steps() == [5]
    armax = tmp_path / 'armax.yaml'
    armax.write_text('type: armax\nA: [[[-0.5]]]\nB: [[[1.0]]]\nD: [[[0.3]]]\n'
                     'noise_cov: [[0.01]]\n')
    assert load_plant_file(str(armax)).innovations_model().order == 1


@pytest.mark.parametrize('config, message', [
    ({'type': 'state_space', 'A': [[0.5]], 'B': [[1.0]]}, "missing 'C'"),
    ({'type': 'state_space', 'A': [[0.5]], 'B': [[1.0]], 'C': [[1.0]], 'D': [[1.0]]},
     'feedthrough'),
    ({'type': 'state_space', 'A': [[0.5, 0.0]], 'B': [[1.0]], 'C': [[1.0]]}, 'square'),
    ({'type': 'state_space', 'A': [[0.5]], 'B': [[1.0]], 'C': [[1.0]], 'colour': 1},
     'unknown key'),
    ({'type': 'transfer'}, "type must be 'state_space' or 'armax'"),
    ({'type': 'armax', 'A': [[[0.5]]], 'B': [[[1.0]]], 'D': [[[1.5]]], 'noise_cov': [[1.0]]},
     'minimum phase'),
    ({'type': 'state_space', 'A': [['a']], 'B': [[1.0]], 'C': [[1.0]]}, 'numeric'),
])
def test_malformed_plants_are_refused(config, message):
    with pytest.raises(ValueError, match=message):
        plant_from_config(config)


def test_malformed_yaml_file(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('A: [[0.5\n')
    with pytest.raises(ValueError, match='not valid YAML'):
        load_plant_file(str(path))
    with pytest.raises(ValueError, match='cannot read plant file'):
        load_plant_file(str(tmp_path / 'missing.yaml'))


def test_switch_steps_must_increase():
    plant = two_link_robot()
    with pytest.raises(ValueError, match='increasing'):
        type(plant)(plant.A, plant.B, plant.C, plant.G, plant.H, 0.05,
                    schedule=[PlantSwitch(5), PlantSwitch(5)])


@pytest.mark.parametrize('changed', ['A', 'B', 'AB'])
def test_a_continuous_plant_files_schedule_is_sampled_with_it(tmp_path, changed):
    """The switch's matrices are continuous-time, sampled by zero-order hold like the plant's.

    Changing ``A`` alone changes the sampled ``B`` too; scipy is the oracle.
    """
    A = np.array([[-0.5, 1.0], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    A_new = np.array([[-0.2, 1.0], [0.0, -1.0]]) if 'A' in changed else A
    B_new = np.array([[0.5], [2.0]]) if 'B' in changed else B
    entry = {'step': 3, 'label': 'new'}
    if 'A' in changed:
        entry['A'] = A_new.tolist()
    if 'B' in changed:
        entry['B'] = B_new.tolist()
    plant = plant_from_config({'type': 'state_space', 'continuous': True, 'dt': 0.1,
                               'A': A.tolist(), 'B': B.tolist(), 'C': C.tolist(),
                               'schedule': [entry]})
    for regime_A, regime_B, steps in ((A, B, 0), (A_new, B_new, 3)):
        for _ in range(steps - plant.k):
            plant.step([0.0])
        sampled = scipy.signal.cont2discrete((regime_A, regime_B, C, np.zeros((1, 1))), 0.1,
                                             method='zoh')
        np.testing.assert_allclose(plant.A, sampled[0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(plant.B, sampled[1], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize('entry, message', [
    ({'stpe': 5, 'A': [[0.5]]}, r'unknown key\(s\) stpe'),
    ({'step': '5', 'A': [[0.5]]}, 'step must be an integer sample index'),
    ({'step': True, 'A': [[0.5]]}, 'step must be an integer sample index'),
    ({'A': [[0.5]]}, 'step must be an integer sample index, got None'),
    ({'step': 5, 'A': [['x']]}, 'A must be a .*numeric'),
])
@pytest.mark.parametrize('continuous', [False, True])
def test_malformed_schedule_entries_are_refused(entry, message, continuous):
    config = {'type': 'state_space', 'A': [[-0.5]], 'B': [[1.0]], 'C': [[1.0]],
              'continuous': continuous, 'schedule': [entry]}
    with pytest.raises(ValueError, match=f'plant: .*{message}'):
        plant_from_config(config)


@pytest.mark.parametrize('changed', ['A', 'D', 'ABD'])
def test_an_armax_plant_files_schedule_switches_its_coefficients(changed):
    """After the switch the plant's own innovations ARMAX is the entry's, with its D too."""
    model = example2_model()
    new = {'A': model.A * 0.8, 'B': model.B * 1.5, 'D': model.D * 0.5}
    entry = {'step': 4, 'label': 'new', **{key: new[key].tolist() for key in changed}}
    config = {'type': 'armax', 'A': model.A.tolist(), 'B': model.B.tolist(),
              'D': model.D.tolist(), 'noise_cov': (0.01 * np.eye(2)).tolist(),
              'schedule': [entry]}
    plant = plant_from_config(config)
    before = plant.innovations_model(0)
    after = plant.innovations_model(4)
    for key in 'ABD':
        expected = new[key] if key in changed else getattr(model, key)
        np.testing.assert_allclose(getattr(before, key), getattr(model, key), atol=1e-9)
        np.testing.assert_allclose(getattr(after, key), expected, atol=1e-9)
    np.testing.assert_allclose(after.noise_cov, 0.01 * np.eye(2), atol=1e-12)
    assert plant.regime_labels() == ['nominal', 'new']


@pytest.mark.parametrize('entry, message', [
    ({'step': 4, 'C': [[1.0, 0.0]]}, 'its C is fixed'),
    ({'step': 4, 'D': [[[1.5]]]}, 'D must be minimum phase'),
    ({'step': 4, 'A': [[[0.5]], [[0.1]]]}, 'schedule entry at step 4'),
])
def test_malformed_armax_schedule_entries_are_refused(entry, message):
    config = {'type': 'armax', 'A': [[[-0.5]]], 'B': [[[1.0]]], 'D': [[[0.3]]],
              'noise_cov': [[0.01]], 'schedule': [entry]}
    with pytest.raises(ValueError, match=f'plant: .*{message}'):
        plant_from_config(config)


def test_a_plant_files_own_snr_is_not_overridden_silently():
    config = {'type': 'state_space', 'A': [[0.5]], 'B': [[1.0]], 'C': [[1.0]], 'snr_db': 40}
    quiet = plant_from_config(config)
    with pytest.warns(UserWarning, match="sized for snr_db 20 as asked, not the file's 40"):
        louder = plant_from_config(config, snr_db=20.0)
    np.testing.assert_allclose(louder.H, 10 * quiet.H, rtol=1e-12)  # 20 dB more noise
