"""Plants given as files: state-space and ARMAX, schedules, and the checks on them."""

import numpy as np
import pytest
import scipy.signal

from blockroots_ros.core import example2_model
from blockroots_ros.core.plant_files import load_plant_file, plant_from_config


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


#: The smallest valid plant of each type, for the malformed variants below.
SCALAR_PLANTS = {
    'state_space': {'A': [[0.5]], 'B': [[1.0]], 'C': [[1.0]]},
    'armax': {'A': [[[-0.5]]], 'B': [[[1.0]]], 'D': [[[0.3]]], 'noise_cov': [[0.01]]},
}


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
    ({'type': 'state_space', 'A': [[0.5]], 'B': [[True]], 'C': [[1.0]]},
     r'plant: B must be a numeric matrix, got \[\[True\]\]'),
    ({'type': 'state_space', 'A': [['0.5']], 'B': [[1.0]], 'C': [[1.0]]},
     r"plant: A must be a numeric matrix, got \[\['0.5'\]\]"),
    ({'type': 'state_space', 'A': [[0.5, 0.1], [0.2]], 'B': [[1.0], [0.0]],
      'C': [[1.0, 0.0]]}, 'plant: A must be a numeric matrix'),
    ({'type': 'armax', 'A': [[[-0.5]]], 'B': [[[1.0]]], 'D': [[[None]]], 'noise_cov': [[1.0]]},
     'plant: D must be a numeric matrix'),
    ({'type': 'armax', 'A': [[[-0.5]]], 'B': [[[1.0]]], 'D': [[[0.3]]], 'noise_cov': [[-0.01]]},
     'plant: noise_cov must be a positive definite 1x1 matrix'),
    ([[0.5]], 'plant: expected a mapping, got list'),
    *(({'type': kind, **SCALAR_PLANTS[kind], **extra}, message) for kind in SCALAR_PLANTS
      for extra, message in (
          ({'dt': 'abc'}, "plant: dt must be a positive number of seconds, got 'abc'"),
          ({'dt': True}, 'plant: dt must be a positive number of seconds, got True'),
          ({'dt': 0}, 'plant: dt must be a positive number of seconds, got 0'),
          ({'schedule': {'step': 3}}, 'plant: schedule must be a list of switches'),
          ({'name': ['arm']}, r"plant: name must be a non-empty string, got \['arm'\]"))),
    ({'type': 'state_space', **SCALAR_PLANTS['state_space'], 'snr_db': 'high'},
     r"plant: snr_db must be a number of dB in \[-20, 120\], got 'high'"),
    ({'type': 'state_space', **SCALAR_PLANTS['state_space'], 'snr_db': True},
     r'plant: snr_db must be a number of dB in \[-20, 120\], got True'),
    ({'type': 'state_space', **SCALAR_PLANTS['state_space'], 'process_fraction': 'half'},
     r"plant: process_fraction must be a number in \[0, 1\], got 'half'"),
    ({'type': 'state_space', **SCALAR_PLANTS['state_space'], 'continuous': 'yes'},
     "plant: continuous must be True or False, got 'yes'"),
])
def test_malformed_plants_are_refused(config, message):
    with pytest.raises(ValueError, match=message):
        plant_from_config(config)


@pytest.mark.parametrize('kind', sorted(SCALAR_PLANTS))
def test_the_smallest_plants_are_valid_with_any_settings_of_the_right_kind(kind):
    """So each malformed variant above fails for the one entry it changes."""
    plant = plant_from_config({'type': kind, **SCALAR_PLANTS[kind], 'dt': 0.5,
                               'name': 'small', 'schedule': []})
    assert (plant.dt, plant.name, plant.n) == (0.5, 'small', 1)
    if kind == 'state_space':
        plant = plant_from_config({'type': kind, **SCALAR_PLANTS[kind], 'snr_db': 20,
                                   'process_fraction': 0.25, 'continuous': False})
        assert plant.n == 1


def test_malformed_yaml_file(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('A: [[0.5\n')
    with pytest.raises(ValueError, match='not valid YAML'):
        load_plant_file(str(path))
    with pytest.raises(ValueError, match='cannot read plant file'):
        load_plant_file(str(tmp_path / 'missing.yaml'))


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


#: Two outputs of four states: observable through the coupling of states 3 and 4.
COUPLED = {'type': 'state_space', 'A': [[0.5, 0, 1, 0], [0, 0.5, 0, 1], [0, 0, 0.5, 0],
                                        [0, 0, 0, 0.5]],
           'B': [[1, 0], [0, 1], [1, 0], [0, 1]], 'C': [[1, 0, 0, 0], [0, 1, 0, 0]]}


@pytest.mark.parametrize('schedule, message', [
    ([], None),
    ([{'step': 7, 'A': np.diag([0.5, 0.5, 0.4, 0.4]).tolist()}],
     r'plant: the switch at step 7: \(A, C\) is not block observable with l = 2: Omega_o has '
     'rank 2 of 4'),
    ([{'step': 3, 'C': [[1, 0, 0, 0], [1, 0, 0, 0]]}],
     'plant: the switch at step 3: .*not block observable'),
])
def test_a_switch_to_matrices_without_an_innovations_model_is_refused_at_load(schedule,
                                                                             message):
    """Every regime's innovations ARMAX (the identifier's target) is made as the file is
    read: a switch that has none would otherwise end the run when it comes."""
    config = dict(COUPLED, schedule=schedule)
    if message is None:
        assert plant_from_config(config).innovations_model(10).order == 2
        return
    with pytest.raises(ValueError, match=message):
        plant_from_config(config)


def test_an_unobservable_nominal_plant_is_refused_at_load():
    config = dict(COUPLED, A=np.diag([0.5, 0.5, 0.4, 0.4]).tolist())
    with pytest.raises(ValueError, match=r'plant: the nominal matrices: \(A, C\) is not block '
                       'observable'):
        plant_from_config(config)
