"""How a plant's start-up and identification fare over many seeds, not just the demo's.

Run with ``python benchmarks/robot_seeds.py [--plant two_link_robot|jet|quadruple_tank]
[--seeds 40] [--first 0] [--steps 1000] [--snr DB] [--jobs 1] [--set KEY=VALUE ...]
[--true-model | --open-loop-fit | --own-data-fit]``. ``--plant`` picks the shipped config
(``config/<plant>.yaml``; the robot by default) and ``--snr`` overrides its noise (the
robot's is 30 dB, the jet's 80 dB). ``--set`` overrides a parameter of that config, e.g.
``--set dither=0.5``; ``--true-model`` designs with the plant's own model instead, which
shows what the noise alone does to the steady-state error; ``--open-loop-fit`` runs no
loop but fits Algorithm 2 in batch to ``--steps`` samples of the controller's open-loop
start-up input alone (the config's amplitude and hold), started at the plant's own
model: the xi of an identifier that spends the whole budget open loop and finds the
best optimum, which bounds what the self-tuner can reach. ``--own-data-fit`` runs the
loop and then fits Algorithm 2 in batch to that run's own ``--steps`` samples (open and
closed loop), also started at the plant's own model: what the best optimum of the data
the self-tuner did collect gives, against what its recursion reached. ``--jobs N`` runs
N seeds at a time in separate processes; the output is the same, in seed order.

For each seed it runs the self-tuning loop and prints xi at the last step against the
plant's own innovations ARMAX, split into its ``A, B`` part (what the design uses) and
its ``D`` part, xi at step 1000 when the run is longer, the step the loop closed at, the
warm-start retries, the estimator's own ``trace(P) / |theta|^2``, the worst steady-state
error and overshoot of the last third (measured, noise included, and the noise-free
``static_error`` of the true loop with the final gains; all as fractions of the step
size, so run 3000 steps for them), the pole error (the largest distance of the true
closed-loop poles with the final gains from the desired ones) and whether that loop is
stable. A run is classed by its final xi as

* *ok*: xi below 1 %;
* *local minimum*: xi above 50 % (the warm start took a wrong basin of the
  likelihood and the recursion stayed there; the start-up rule keeps the loop
  open);
* *drift*: xi between 1 % and 50 %.

It ends with the count of each class, the median and mean xi, the runs with xi(1000)
below 1 %, the stable runs and the steps the loop closed at, the worst steady-state
error and overshoot, the runs with their poles within 1e-3 and the median pole error.
"""

import argparse
import concurrent.futures
import functools
import os
import sys
import warnings
from typing import Optional

import numpy as np
import yaml

from blockroots_ros.config import build_controller, build_plant, build_reference, config_path
from blockroots_ros.config import load_parameters
from blockroots_ros.core.armax_fit import fit_armax
from blockroots_ros.core.self_tuning import EstimatorStatus
from blockroots_ros.core.simulation import simulate, summarize

#: The shipped configs this script runs (``--plant``).
PLANTS = ('two_link_robot', 'jet', 'quadruple_tank')
#: A run's poles count as placed within this distance of the desired ones.
POLE_TOLERANCE = 1e-3


def _percent(value: float) -> str:
    return 'n/a' if np.isnan(value) else f'{100 * value:.2g} %'


def _worst(values) -> float:
    """The largest finite entry of ``values`` (None for NaN), or NaN."""
    finite = [value for value in values if value is not None and np.isfinite(value)]
    return max(finite, default=float('nan'))


def _setup(seed: int, snr_db: Optional[float], overrides: Optional[dict],
           plant_name: str = 'two_link_robot'):
    """A plant's config with ``overrides``: its parameters, plant and self-tuning controller.

    ``snr_db`` None keeps the config's noise.
    """
    values = dict(overrides or {})
    values['seed'] = seed
    if snr_db is not None:
        values['snr_db'] = snr_db
    parameters = load_parameters(config_path(plant_name), values)
    plant = build_plant(parameters)
    return parameters, plant, build_controller(parameters, plant)


def _errors(estimate, true_theta, controller) -> dict:
    """xi, and its ``A, B`` and ``D`` parts, for a controller's ``p``, ``m`` and ``l``."""
    ab_size = controller.order * controller.p * (controller.p + controller.m)
    error = estimate - true_theta
    norm = float(true_theta @ true_theta)
    xi = float(error @ error) / norm
    return {'xi': xi, 'xi_ab': float(error[:ab_size] @ error[:ab_size]) / norm,
            'xi_d': float(error[ab_size:] @ error[ab_size:]) / norm,
            'class': 'ok' if xi < 0.01 else 'local minimum' if xi > 0.5 else 'drift'}


def _fit_from_truth(y, u, truth, controller, dt: float) -> dict:
    """``_errors`` of the batch ML fit (Algorithm 2) of ``y, u`` started at ``truth``."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        fit = fit_armax(y, u, controller.order, initial=truth, dt=dt)
    return _errors(fit.model.theta, truth.theta, controller)


def open_loop_fit(seed: int, steps: int, snr_db: Optional[float],
                  overrides: Optional[dict] = None, plant_name: str = 'two_link_robot'
                  ) -> dict:
    """xi of the batch ML fit of ``steps`` open-loop samples, started at the plant's model."""
    _, plant, self_tuning = _setup(seed, snr_db, overrides, plant_name)
    controller = self_tuning.controller
    truth = plant.innovations_model()
    # the controller's own open-loop input: an estimator never ready keeps the loop open
    not_ready, state, reference = EstimatorStatus(False, np.inf), np.zeros(controller.n), \
        np.zeros(plant.p)
    u = np.array([controller.control(state, truth, reference, not_ready)
                  for _ in range(steps)])
    y = plant.run(u)
    row = _fit_from_truth(y, u, truth, controller, plant.dt)
    row['peak_output'] = float(np.abs(y).max())
    return row


def one_seed(seed: int, steps: int, snr_db: Optional[float], overrides: Optional[dict] = None,
             true_model: bool = False, plant_name: str = 'two_link_robot',
             own_data_fit: bool = False) -> dict:
    """One self-tuning run of ``steps`` samples: its errors, closing step and pole error.

    With ``own_data_fit`` the row also holds ``fit_xi``, the xi of the batch ML fit of
    the run's own samples started at the plant's own model.
    """
    parameters, plant, controller = _setup(seed, snr_db, overrides, plant_name)
    if true_model:  # the design with the plant's own model from the start, never adapted
        controller.use_fixed_model(plant.innovations_model())
    reference = build_reference(parameters, steps, plant.p)
    with np.errstate(all='ignore'):
        record = simulate(plant, controller, reference)
        summary = summarize(record)
    truth = plant.innovations_model(steps - 1)
    estimate = controller.model.theta if true_model else controller.estimator.theta
    row = _errors(estimate, truth.theta, controller)
    row.update(closed_at=controller.closed_at, retries=controller.estimator.warmup_retries,
               xi_estimate=controller.xi_estimate, xi_1000=summary['xi_1000'],
               stable=summary['stable'],
               steady_state_error=_worst(summary['steady_state_error']),
               static_error=_worst(summary['static_error'] or []),
               overshoot=_worst(summary['overshoot']),
               pole_error=np.nan if summary['pole_error'] is None else summary['pole_error'],
               feedforward_updates=summary['feedforward_updates'])
    if own_data_fit:
        row['fit_xi'] = _fit_from_truth(record.y, record.u, truth, controller, plant.dt)['xi']
    return row


def parse_overrides(parser: argparse.ArgumentParser, items, option: str = '--set',
                    plant_name: str = 'two_link_robot') -> dict:
    """``KEY=VALUE`` items (YAML values) of ``option`` as a dict; a parameter that
    ``config/<plant_name>.yaml`` does not have is an error."""
    overrides = {}
    for item in items:
        key, separator, text = item.partition('=')
        if not separator or not key:
            parser.error(f'{option} needs KEY=VALUE, got {item!r}')
        overrides[key] = yaml.safe_load(text)
    unknown = sorted(set(overrides) - set(load_parameters(config_path(plant_name))))
    if unknown:
        parser.error(f'{option}: config/{plant_name}.yaml has no parameter '
                     f'{", ".join(unknown)}')
    return overrides


def seed_rows(function, seeds, jobs: int):
    """``function(seed)`` for each seed, in seed order, ``jobs`` processes at a time."""
    if jobs <= 1:
        yield from map(function, seeds)
        return
    if 'OPENBLAS_NUM_THREADS' not in os.environ:
        print(f'note: OPENBLAS_NUM_THREADS is not set, so each of the {jobs} processes runs '
              "OpenBLAS's own threads and they compete for the cores (three times slower "
              'on the jet here); `make` exports OPENBLAS_NUM_THREADS=1', file=sys.stderr)
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        yield from pool.map(function, seeds)


def main(args=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--plant', choices=PLANTS, default='two_link_robot',
                        help='the shipped config to run (default: the robot)')
    parser.add_argument('--seeds', type=int, default=40)
    parser.add_argument('--first', type=int, default=0, help='the first seed')
    parser.add_argument('--steps', type=int, default=1000)
    parser.add_argument('--snr', type=float, default=None,
                        help="plant noise SNR, dB (default: the config's)")
    parser.add_argument('--jobs', type=int, default=1,
                        help='seeds run at a time, in separate processes')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='override a config parameter (a YAML value), e.g. excitation=3')
    parser.add_argument('--true-model', action='store_true',
                        help="design with the plant's own model instead (the noise floor of "
                        'the steady-state error; xi is then 0)')
    parser.add_argument('--open-loop-fit', action='store_true',
                        help='no loop: the batch ML fit of --steps open-loop samples, started '
                        "at the plant's own model")
    parser.add_argument('--own-data-fit', action='store_true',
                        help="also the batch ML fit of each run's own samples, started at the "
                        "plant's own model")
    options = parser.parse_args(args)
    chosen = [name for name in ('true_model', 'open_loop_fit', 'own_data_fit')
              if getattr(options, name)]
    if len(chosen) > 1:
        parser.error(' and '.join('--' + name.replace('_', '-') for name in chosen)
                     + ' exclude each other')
    if options.jobs < 1:
        parser.error(f'--jobs must be at least 1, got {options.jobs}')
    if options.steps < 1 or options.seeds < 1:
        parser.error('--steps and --seeds must be at least 1')
    overrides = parse_overrides(parser, options.set, plant_name=options.plant)
    seeds = range(options.first, options.first + options.seeds)
    if options.open_loop_fit:
        _report_open_loop_fits(options, overrides, seeds)
        return
    run = functools.partial(one_seed, steps=options.steps, snr_db=options.snr,
                            overrides=overrides, true_model=options.true_model,
                            plant_name=options.plant, own_data_fit=options.own_data_fit)
    rows = []
    early = options.steps > 1000
    for seed, row in zip(seeds, seed_rows(run, seeds, options.jobs)):
        rows.append(row)
        at_1000 = f', xi(1000) {row["xi_1000"]:.3g}' if early else ''
        if options.own_data_fit:
            at_1000 += f', fit of its own samples {row["fit_xi"]:.3g}'
        print(f'seed {seed:2d}: xi({options.steps}) {row["xi"]:.3g} (A, B {row["xi_ab"]:.3g}, '
              f'D {row["xi_d"]:.3g}){at_1000}, closed at {row["closed_at"]}, {row["retries"]} '
              f'warm-start retries, own estimate {row["xi_estimate"]:.3g}, steady-state '
              f'error {_percent(row["steady_state_error"])} (noise-free '
              f'{_percent(row["static_error"])}), overshoot {_percent(row["overshoot"])}, '
              f'pole error {row["pole_error"]:.2g}, '
              f'{"stable" if row["stable"] else "NOT stable"}: {row["class"]}', flush=True)
    _report_runs(options, rows, early)


def _report_runs(options, rows, early: bool) -> None:
    classes = [row['class'] for row in rows]
    xi = [row['xi'] for row in rows]
    closed = [row['closed_at'] for row in rows if row['closed_at'] is not None]
    poles = np.array([row['pole_error'] for row in rows])
    with warnings.catch_warnings():  # all NaN when the run has no full step in its last third
        warnings.simplefilter('ignore', RuntimeWarning)
        steady = np.nanmax([row['steady_state_error'] for row in rows])
        static = np.nanmax([row['static_error'] for row in rows])
        overshoot = np.nanmax([row['overshoot'] for row in rows])
        median_pole = np.nanmedian(poles)
    at_1000 = (f'xi(1000) below 1 % on {sum(row["xi_1000"] < 0.01 for row in rows)}; '
               if early else '')
    closing = f' (steps {min(closed)} to {max(closed)})' if closed else ''
    print(', '.join(f'{classes.count(name)} {name}' for name in ('ok', 'drift', 'local minimum'))
          + f' of {options.seeds}; median xi({options.steps}) '
          f'{np.median(xi):.3g}, mean {np.mean(xi):.3g}; {at_1000}'
          f'{sum(row["stable"] for row in rows)} stable; loop closed on {len(closed)}{closing}; '
          f'worst steady-state error {_percent(steady)} (noise-free {_percent(static)}), '
          f'worst overshoot {_percent(overshoot)}; poles within {POLE_TOLERANCE:g} on '
          f'{int(np.sum(poles <= POLE_TOLERANCE))}; median pole error {median_pole:.2g}; '
          f'K_FF computed again for a kept K_FB on '
          f'{sum(row["feedforward_updates"] > 0 for row in rows)} runs')
    if options.own_data_fit:
        fits = [row['fit_xi'] for row in rows]
        print(f"batch ML fits of the runs' own {options.steps} samples: below 1 % on "
              f'{sum(value < 0.01 for value in fits)} of {options.seeds}; median '
              f'{np.median(fits):.3g}, mean {np.mean(fits):.3g}')


def _report_open_loop_fits(options, overrides: dict, seeds) -> None:
    run = functools.partial(open_loop_fit, steps=options.steps, snr_db=options.snr,
                            overrides=overrides, plant_name=options.plant)
    rows = []
    for seed, row in zip(seeds, seed_rows(run, seeds, options.jobs)):
        rows.append(row)
        print(f'seed {seed:2d}: open-loop fit xi({options.steps}) {row["xi"]:.3g} (A, B '
              f'{row["xi_ab"]:.3g}, D {row["xi_d"]:.3g}), peak |y| {row["peak_output"]:.2f}: '
              f'{row["class"]}', flush=True)
    xi = [row['xi'] for row in rows]
    print(f'{sum(value < 0.01 for value in xi)} of {options.seeds} below 1 %; median '
          f'xi({options.steps}) {np.median(xi):.3g}, mean {np.mean(xi):.3g}; peak |y| '
          f'{max(row["peak_output"] for row in rows):.2f}')


if __name__ == '__main__':
    main()
