"""How the robot's start-up and identification fare over many seeds, not just the demo's.

Run with ``python benchmarks/robot_seeds.py [--seeds 40] [--steps 1000] [--snr 30]
[--set KEY=VALUE ...] [--true-model | --open-loop-fit]``. ``--set`` overrides a parameter
of the robot config, e.g. ``--set dither=0.5``; ``--true-model`` designs with the plant's
own model instead, which shows what the noise alone does to the steady-state error;
``--open-loop-fit`` runs no loop but fits Algorithm 2 in batch to ``--steps`` samples of
the controller's open-loop start-up input alone (the config's amplitude and hold),
started at the plant's own model: the xi of an identifier that spends the whole budget
open loop and finds the best optimum, which bounds what the self-tuner can reach.

For each seed it runs the self-tuning loop and prints xi at the last step against the
plant's own innovations ARMAX, split into its ``A, B`` part (what the design uses) and
its ``D`` part, the step the loop closed at, the warm-start retries, the estimator's
own ``trace(P) / |theta|^2``, the worst steady-state error of the last third (measured,
noise included, and the noise-free ``static_error`` of the true loop with the final
gains; both as fractions of the step size, so run 3000 steps for them) and the pole
error. A run is classed as

* *ok*: xi below 1 %;
* *local minimum*: xi above 50 % (the warm start took a wrong basin of the
  likelihood and the recursion stayed there; the start-up rule keeps the loop
  open);
* *drift*: xi between 1 % and 50 %.

It ends with the count of each class, the median and mean xi, the worst steady-state
errors and the median pole error.
"""

import argparse
import warnings
from typing import Optional

import numpy as np
import yaml

from blockroots_ros.config import build_controller, build_plant, build_reference, config_path
from blockroots_ros.config import load_parameters
from blockroots_ros.core.armax_fit import fit_armax
from blockroots_ros.core.self_tuning import EstimatorStatus
from blockroots_ros.core.simulation import simulate, summarize


def _percent(value: float) -> str:
    return 'n/a' if np.isnan(value) else f'{100 * value:.2g} %'


def _worst(values) -> float:
    """The largest finite entry of ``values`` (None for NaN), or NaN."""
    finite = [value for value in values if value is not None and np.isfinite(value)]
    return max(finite, default=float('nan'))


def _robot(seed: int, snr_db: float, overrides: Optional[dict]):
    """The robot config with ``overrides``: its parameters, plant and self-tuning controller."""
    values = dict(overrides or {})
    values.update(seed=seed, snr_db=snr_db)
    parameters = load_parameters(config_path('two_link_robot'), values)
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


def open_loop_fit(seed: int, steps: int, snr_db: float, overrides: Optional[dict] = None
                  ) -> dict:
    """xi of the batch ML fit of ``steps`` open-loop samples, started at the plant's model."""
    _, plant, self_tuning = _robot(seed, snr_db, overrides)
    controller = self_tuning.controller
    truth = plant.innovations_model()
    # the controller's own open-loop input: an estimator never ready keeps the loop open
    not_ready, state, reference = EstimatorStatus(False, np.inf), np.zeros(controller.n), \
        np.zeros(plant.p)
    u = np.array([controller.control(state, truth, reference, not_ready)
                  for _ in range(steps)])
    y = plant.run(u)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        fit = fit_armax(y, u, controller.order, initial=truth, dt=plant.dt)
    row = _errors(fit.model.theta, truth.theta, controller)
    row['peak_output'] = float(np.abs(y).max())
    return row


def one_seed(seed: int, steps: int, snr_db: float, overrides: Optional[dict] = None,
             true_model: bool = False) -> dict:
    parameters, plant, controller = _robot(seed, snr_db, overrides)
    if true_model:  # the design with the plant's own model from the start, never adapted
        controller.use_fixed_model(plant.innovations_model())
    reference = build_reference(parameters, steps, plant.p)
    with np.errstate(all='ignore'):
        summary = summarize(simulate(plant, controller, reference))
    true_theta = plant.innovations_model(steps - 1).theta
    estimate = controller.model.theta if true_model else controller.estimator.theta
    row = _errors(estimate, true_theta, controller)
    row.update(closed_at=controller.closed_at, retries=controller.estimator.warmup_retries,
               xi_estimate=controller.xi_estimate,
               steady_state_error=_worst(summary['steady_state_error']),
               static_error=_worst(summary['static_error'] or []),
               pole_error=np.nan if summary['pole_error'] is None else summary['pole_error'])
    return row


def parse_overrides(parser: argparse.ArgumentParser, items, option: str = '--set') -> dict:
    """``KEY=VALUE`` items (YAML values) of ``option`` as a dict; an unknown robot parameter
    is an error."""
    overrides = {}
    for item in items:
        key, separator, text = item.partition('=')
        if not separator or not key:
            parser.error(f'{option} needs KEY=VALUE, got {item!r}')
        overrides[key] = yaml.safe_load(text)
    unknown = sorted(set(overrides) - set(load_parameters(config_path('two_link_robot'))))
    if unknown:
        parser.error(f'{option}: the robot config has no parameter {", ".join(unknown)}')
    return overrides


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=40)
    parser.add_argument('--first', type=int, default=0, help='the first seed')
    parser.add_argument('--steps', type=int, default=1000)
    parser.add_argument('--snr', type=float, default=30.0, help='plant noise SNR, dB')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='override a config parameter (a YAML value), e.g. excitation=3')
    parser.add_argument('--true-model', action='store_true',
                        help="design with the plant's own model instead (the noise floor of "
                        'the steady-state error; xi is then 0)')
    parser.add_argument('--open-loop-fit', action='store_true',
                        help='no loop: the batch ML fit of --steps open-loop samples, started '
                        "at the plant's own model")
    options = parser.parse_args()
    if options.true_model and options.open_loop_fit:
        parser.error('--true-model and --open-loop-fit exclude each other')
    overrides = parse_overrides(parser, options.set)
    if options.open_loop_fit:
        _report_open_loop_fits(options, overrides)
        return
    rows = []
    for seed in range(options.first, options.first + options.seeds):
        row = one_seed(seed, options.steps, options.snr, overrides, options.true_model)
        rows.append(row)
        print(f'seed {seed:2d}: xi({options.steps}) {row["xi"]:.3g} (A, B {row["xi_ab"]:.3g}, '
              f'D {row["xi_d"]:.3g}), closed at {row["closed_at"]}, {row["retries"]} '
              f'warm-start retries, own estimate {row["xi_estimate"]:.3g}, steady-state '
              f'error {_percent(row["steady_state_error"])} (noise-free '
              f'{_percent(row["static_error"])}), pole error '
              f'{row["pole_error"]:.2g}: {row["class"]}', flush=True)
    classes = [row['class'] for row in rows]
    xi = [row['xi'] for row in rows]
    with warnings.catch_warnings():  # all NaN when the run has no full step in its last third
        warnings.simplefilter('ignore', RuntimeWarning)
        steady = np.nanmax([row['steady_state_error'] for row in rows])
        static = np.nanmax([row['static_error'] for row in rows])
    print(', '.join(f'{classes.count(name)} {name}' for name in ('ok', 'drift', 'local minimum'))
          + f' of {options.seeds}; median xi({options.steps}) '
          f'{np.median(xi):.3g}, mean {np.mean(xi):.3g}; '
          f'loop closed on {sum(row["closed_at"] is not None for row in rows)}; worst '
          f'steady-state error {_percent(steady)} (noise-free {_percent(static)}); '
          f'median pole error {np.nanmedian([row["pole_error"] for row in rows]):.2g}')


def _report_open_loop_fits(options, overrides: dict) -> None:
    rows = []
    for seed in range(options.first, options.first + options.seeds):
        row = open_loop_fit(seed, options.steps, options.snr, overrides)
        rows.append(row)
        print(f'seed {seed:2d}: open-loop fit xi({options.steps}) {row["xi"]:.3g} (A, B '
              f'{row["xi_ab"]:.3g}, D {row["xi_d"]:.3g}), peak |y| {row["peak_output"]:.2f} '
              f'rad: {row["class"]}', flush=True)
    xi = [row['xi'] for row in rows]
    print(f'{sum(value < 0.01 for value in xi)} of {options.seeds} below 1 %; median '
          f'xi({options.steps}) {np.median(xi):.3g}, mean {np.mean(xi):.3g}; peak |y| '
          f'{max(row["peak_output"] for row in rows):.2f} rad')


if __name__ == '__main__':
    main()
