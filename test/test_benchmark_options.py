"""The benchmarks' ``KEY=VALUE`` options: the README's figures are run with them."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'benchmarks'))

import jet_identifiability  # noqa: E402
import plant_jumps  # noqa: E402
import pole_accuracy  # noqa: E402
import robot_seeds  # noqa: E402
import solvent_search  # noqa: E402


@pytest.fixture
def parser():
    import argparse
    return argparse.ArgumentParser(prog='bench')


def test_overrides_are_yaml_values_of_robot_parameters(parser):
    overrides = robot_seeds.parse_overrides(
        parser, ['desired_poles_real=[0.9,0.87,0.72,0.67]', 'solvent_choice=gain',
                 'excitation_hold=3'])
    assert overrides == {'desired_poles_real': [0.9, 0.87, 0.72, 0.67],
                         'solvent_choice': 'gain', 'excitation_hold': 3}


@pytest.mark.parametrize('item, message', [
    ('dither', '--design needs KEY=VALUE'),
    ('=1', '--design needs KEY=VALUE'),
    ('no_such_parameter=1',
     '--design: config/two_link_robot.yaml has no parameter no_such_parameter'),
])
def test_a_bad_override_is_refused_naming_the_option(parser, capsys, item, message):
    with pytest.raises(SystemExit):
        robot_seeds.parse_overrides(parser, [item], '--design')
    assert message in capsys.readouterr().err


def test_pole_accuracy_refuses_an_unknown_design_parameter_before_it_runs(capsys):
    with pytest.raises(SystemExit):
        pole_accuracy.main(['--design', 'bogus=1'])
    assert '--design: config/two_link_robot.yaml has no parameter bogus' in \
        capsys.readouterr().err


def test_overrides_are_checked_against_the_chosen_plant_config(parser, capsys):
    assert robot_seeds.parse_overrides(parser, ['excitation=5'], plant_name='jet') == \
        {'excitation': 5}
    with pytest.raises(SystemExit):
        robot_seeds.main(['--plant', 'jet', '--set', 'bogus=1'])
    assert '--set: config/jet.yaml has no parameter bogus' in capsys.readouterr().err


@pytest.mark.parametrize('script, arguments, message', [
    (robot_seeds, ['--jobs', '0'], '--jobs must be at least 1, got 0'),
    (robot_seeds, ['--steps', '0'], '--steps and --seeds must be at least 1'),
    (robot_seeds, ['--plant', 'armax_example'], "invalid choice: 'armax_example'"),
    (robot_seeds, ['--true-model', '--open-loop-fit'],
     '--true-model and --open-loop-fit exclude each other'),
    (robot_seeds, ['--own-data-fit', '--true-model'],
     '--true-model and --own-data-fit exclude each other'),
    (plant_jumps, ['--jobs', '0'], '--jobs must be at least 1, got 0'),
    (plant_jumps, ['--seeds', '0'], '--seeds must be at least 1, got 0'),
    (plant_jumps, ['--set', 'bogus=1'],
     '--set: config/two_link_robot.yaml has no parameter bogus'),
    (plant_jumps, ['--variants', 'sideways'], "invalid choice: 'sideways'"),
    (plant_jumps, ['--plant', 'jet', '--set', 'bogus=1'],
     '--set: config/jet.yaml has no parameter bogus'),
    (plant_jumps, ['--plant', 'armax_example'], "invalid choice: 'armax_example'"),
    (solvent_search, ['--searches', '0'], '--searches must be at least 1, got 0'),
    (solvent_search, ['--starts', '1', '-1'], '--starts must not be negative, got -1'),
    (solvent_search, ['--perturbed', '-2'], '--perturbed must not be negative, got -2'),
    (solvent_search, ['--perturbed', '2', '--perturbation', 'nan'],
     '--perturbation must be a positive number, got nan'),
    (solvent_search, ['--perturbed', '2', '--own-model'],
     '--perturbed makes one search per model: it takes neither --own-model nor --searches'),
    (solvent_search, ['--perturbed', '2', '--searches', '5'],
     '--perturbed makes one search per model: it takes neither --own-model nor --searches'),
])
def test_a_benchmark_refuses_bad_options_before_it_runs(capsys, script, arguments, message):
    with pytest.raises(SystemExit):
        script.main(arguments)
    assert message in capsys.readouterr().err


@pytest.mark.parametrize('jobs', [1, 2])
def test_seeds_run_in_processes_come_back_in_seed_order(jobs):
    assert list(robot_seeds.seed_rows(abs, [-3, 1, -2, 5], jobs)) == [3, 1, 2, 5]


@pytest.mark.parametrize('threads, noted', [(None, True), ('1', False), ('2', False)])
def test_processes_without_a_blas_thread_count_get_a_note(monkeypatch, capsys, threads,
                                                          noted):
    if threads is None:
        monkeypatch.delenv('OPENBLAS_NUM_THREADS', raising=False)
    else:
        monkeypatch.setenv('OPENBLAS_NUM_THREADS', threads)
    assert list(robot_seeds.seed_rows(abs, [-1, 2], 2)) == [1, 2]
    assert ('OPENBLAS_NUM_THREADS is not set' in capsys.readouterr().err) == noted


def test_the_fit_of_a_runs_own_samples_is_reported_beside_the_run(capsys):
    """Seed 15 drifts to xi 0.8 % by sample 1000; the best fit of its own samples to 0.2 %."""
    robot_seeds.main(['--seeds', '1', '--first', '15', '--own-data-fit'])
    seed_line, summary, fits = capsys.readouterr().out.splitlines()
    run_xi = float(seed_line.split('xi(1000) ')[1].split()[0])
    fit_xi = float(seed_line.split('fit of its own samples ')[1].split(',')[0])
    assert fit_xi < 0.4 * run_xi
    assert 'of 1; median xi(1000)' in summary
    assert fits.startswith("batch ML fits of the runs' own 1000 samples: below 1 % on 1 of 1")


def test_the_jump_trace_follows_the_unstable_mode_from_the_jump(capsys):
    plant_jumps.trace('unstable_real', 1, 20.0, samples=20, every=10)
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(':')[0].strip() for line in lines] == [
        f'k {k}' for k in range(plant_jumps.JUMP - 10, plant_jumps.JUMP + 20, 10)]
    assert 'holdable' not in lines[0]  # before the jump the plant has no unstable mode
    ratios = [float(line.rsplit(' ', 1)[1]) for line in lines[1:]]
    assert abs(ratios[0]) < 0.05 and all(abs(ratio) < 1.0 for ratio in ratios)
    assert all('re-fit(s)' in line and 'xi ' in line for line in lines)


def test_the_search_benchmark_counts_the_searches_that_miss(capsys):
    """On the jet's own model the fixed starts find the smallest gain: no search misses."""
    assert solvent_search.main(['--own-model', '--searches', '2', '--starts', '0']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "jet seed 14: the plant's own model"
    assert lines[1].startswith('starts 0: |K_FB| 2.49 / 2.49 / 2.49')
    assert '0 of 2 searches missed (seeds none)' in lines[1]


def test_the_search_benchmark_compares_the_starts_on_models_near_the_plants_own(capsys):
    """Each model's smallest gain is the least any count of starts found on it, so the
    count that found it on every model has ratio 1; the models are A, B changes of the
    plant's own, drawn per index."""
    from blockroots_ros.core.plants import jet
    model = jet(seed=14, snr_db=80.0).innovations_model()
    near = solvent_search.perturbed_models(model, 2, 0.01)
    ab_size = 2 * 2 * (2 + 2)
    for index, other in enumerate(near):
        ratio = other.theta[:ab_size] / model.theta[:ab_size]
        expected = 1 + 0.01 * np.random.default_rng(index).standard_normal(ab_size)
        np.testing.assert_allclose(ratio, expected, rtol=1e-12)
        np.testing.assert_array_equal(other.theta[ab_size:], model.theta[ab_size:])
    assert solvent_search.main(['--perturbed', '2', '--starts', '0', '1']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "jet seed 14: 2 models with A, B 0.01 (relative) off the plant's own"
    found = [int(line.split(' found on ')[1].split(' of ')[0]) for line in lines[1:]]
    ratios = [float(line.split('largest ratio ')[1].split(',')[0]) for line in lines[1:]]
    assert [line.split(':')[0] for line in lines[1:]] == ['starts 0', 'starts 1']
    assert all(0 <= count <= 2 for count in found) and min(ratios) >= 1.0
    assert sum(found) >= 2  # on each model some count found its least, by definition


def test_the_jets_zeros_and_hankel_singular_values_match_independent_computations():
    control = pytest.importorskip('control')
    plant = jet_identifiability.jet(seed=0)
    A, B, C = plant.A, plant.B, plant.C
    zeros = jet_identifiability.transmission_zeros(A, B, C)
    oracle = control.ss(A, B, C, np.zeros((2, 2)), plant.dt).zeros()
    np.testing.assert_allclose(zeros, np.sort_complex(oracle), rtol=0, atol=1e-8)
    # the singular values of the block Hankel matrix of the Markov parameters C A^k B
    blocks = 300
    markov = [C @ np.linalg.matrix_power(A, k) @ B for k in range(2 * blocks)]
    hankel = np.block([[markov[i + j] for j in range(blocks)] for i in range(blocks)])
    expected = np.linalg.svd(hankel, compute_uv=False)[:A.shape[0]]
    np.testing.assert_allclose(jet_identifiability.hankel_singular_values(A, B, C), expected,
                               rtol=1e-6)
