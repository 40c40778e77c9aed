"""The robot jumping at mid-run to unstable variants and to a non-minimum-phase one.

Run with ``python benchmarks/plant_jumps.py [--plant two_link_robot] [--seeds 4] [--first 0]
[--jobs 1] [--limits 20 60] [--variants ...] [--trace SEED] [--refit-samples N]
[--saturation clip|scale|protect_unstable] [--set KEY=VALUE ...]``
(``--jobs N`` runs N seeds at a time in processes; the output is the same; ``--plant jet``
runs the jet's config the same way, its inputs and outputs in the units of its model). It prints
the change detector's statistic on runs without a jump (at 30 and 20 dB: how far
below the robot config's threshold of 8 it stays), then for each variant

* the old model and gains on the new plant: the spectral radius of the loop
  (plant, observer and feedback) right after the jump, before any adaptation;
* the design with the true model (no adaptation: the robot's own model, then
  the variant's from the jump on, with the solvents chosen at the start): the
  largest and the median ``|u|`` and the largest ``|y|`` over the last third,
  with the given limits and with practically none (1000 N m), which says what
  torque tracking the references needs;
* with ``--trace SEED``, that seed's self-tuning run per limit from just before the
  jump, every 5 samples: the identifier's restarts and re-fits, the largest
  ``|y|`` and ``|u|``, xi, the spectral radius of the true loop and ``|K_FB|``, and
  for a plant with an unstable real mode its coordinate ``w' x`` (``w`` its left
  eigenvector) over the largest the limits can still pull back, ``L sum_j |w' b_j| /
  (lambda - 1)``; once that ratio is past +-1 the loop is lost whatever the gains;
* the self-tuning loop with a jump at step 1500 (the robot config, with its
  change detector), per input limit and seed: whether it tracks again (the
  largest ``|y|`` over the last 500 samples below 1 rad, twice the larger
  reference), is only bounded (below 1000 rad: saturated far from the
  references) or diverges; that largest ``|y|``, the worst steady-state error of
  the steps after sample 2400, xi at the end, and the identifier's restarts and
  least-squares re-fits. A count per variant and limit closes each block.
"""

import argparse
import functools
import warnings
from typing import Optional

import numpy as np

from blockroots_ros.config import build_controller, build_plant, build_reference, config_path
from blockroots_ros.config import load_parameters
from blockroots_ros.core.armax import relative_parameter_error
from blockroots_ros.core.saturation import SATURATION_MODES
from blockroots_ros.core.simulation import closed_loop_matrix, loop_matrix, simulate
from blockroots_ros.core.simulation import step_metrics

from robot_seeds import parse_overrides, seed_rows  # same folder

STEPS, JUMP = 3000, 1500
VARIANTS = ('nonminimum_phase', 'unstable_real', 'unstable')
#: the units of u and y in the printed lines, per plant
UNITS = {'two_link_robot': (' N m', ' rad')}


def parameters_for(variant: str, at: int, seed: int, limit: float,
                   overrides: Optional[dict] = None, plant_name: str = 'two_link_robot') -> dict:
    """A plant's config with ``variant`` from step ``at``, limits +-``limit`` and ``overrides``."""
    return load_parameters(config_path(plant_name), {
        'seed': seed, 'schedule': [f'{variant}@{at}'], 'u_min': [-limit, -limit],
        'u_max': [limit, limit], **(overrides or {})})


def _jump_run(variant: str, seed: int, limit: float, overrides: Optional[dict],
              plant_name: str = 'two_link_robot'):
    """The parameters, plant and self-tuning controller of a run jumping at ``JUMP``."""
    parameters = parameters_for(variant, JUMP, seed, limit, overrides, plant_name)
    plant = build_plant(parameters)
    return parameters, plant, build_controller(parameters, plant)


def old_gains_on_new_plant(variant: str, seed: int, overrides: Optional[dict] = None,
                           plant_name: str = 'two_link_robot') -> float:
    parameters, plant, controller = _jump_run(variant, seed, 20.0, overrides, plant_name)
    with warnings.catch_warnings():  # the run stops at the jump on purpose
        warnings.filterwarnings('ignore', message='plant switches at steps')
        simulate(plant, controller, build_reference(parameters, JUMP, plant.p))
    new = plant.innovations_model(JUMP).innovations_form()
    loop = loop_matrix(new.A_o, new.B_o, new.C_o, controller.model.innovations_form(),
                       controller.design.K)
    return float(np.abs(np.linalg.eigvals(loop)).max())


def true_model_design(variant: str, seed: int, limit: float, overrides: Optional[dict] = None,
                      plant_name: str = 'two_link_robot'):
    """The loop with the true model in force (the old one, then the variant's at the jump)."""
    parameters, plant, controller = _jump_run(variant, seed, limit, overrides, plant_name)
    controller.use_fixed_model(plant.innovations_model(0))
    reference = build_reference(parameters, STEPS, plant.p)
    y, u = np.zeros((STEPS, plant.p)), np.zeros((STEPS, plant.m))
    with np.errstate(all='ignore'):
        for k in range(STEPS):
            if k == JUMP:  # the design moves to the variant's model; the solvents stay
                controller.use_fixed_model(plant.innovations_model(JUMP))
            y[k] = plant.output()
            u[k] = controller.step(y[k], reference[k])
            plant.step(u[k])
    last = slice(STEPS - STEPS // 3, STEPS)
    peak_y = float(np.abs(y[last]).max()) if np.all(np.isfinite(y)) else float('inf')
    return (float(np.abs(u[last]).max()), float(np.median(np.abs(u[last]).max(axis=1))),
            peak_y, float(np.linalg.norm(controller.design.K)))


def self_tuning(seed: int, variant: str, limit: float, overrides: Optional[dict] = None,
                plant_name: str = 'two_link_robot') -> dict:
    parameters, plant, controller = _jump_run(variant, seed, limit, overrides, plant_name)
    with np.errstate(all='ignore'):
        record = simulate(plant, controller, build_reference(parameters, STEPS, plant.p))
        late = np.abs(record.y[-500:]).max()
        steady, _ = step_metrics(record.y, record.r, 2400)
    outcome = ('tracks' if late < 1.0 else 'bounded' if late < 1e3 else 'diverges') \
        if np.isfinite(late) else 'diverges'
    return {'outcome': outcome, 'late': float(late), 'refits': controller.estimator.refits,
            'steady': float(np.nanmax(steady)), 'xi': float(record.xi[-1]),
            'restarts': controller.estimator.restarts}


def trace(variant: str, seed: int, limit: float, overrides: Optional[dict] = None,
          samples: int = 200, every: int = 5, plant_name: str = 'two_link_robot') -> None:
    """Print the run of :func:`self_tuning` from just before the jump (see the module doc)."""
    parameters, plant, controller = _jump_run(variant, seed, limit, overrides, plant_name)
    u_unit, y_unit = UNITS.get(plant_name, ('', ''))
    reference = build_reference(parameters, JUMP + samples, plant.p)
    estimator, mode = controller.estimator, None
    with np.errstate(all='ignore'):
        for k in range(JUMP + samples):
            if k == JUMP:
                eigenvalues, left = np.linalg.eig(plant.A.T)
                largest = int(np.argmax(np.abs(eigenvalues)))
                if abs(eigenvalues[largest].imag) < 1e-12 and eigenvalues[largest].real > 1:
                    w = left[:, largest].real
                    holdable = limit * np.abs(w @ plant.B).sum() / (
                        eigenvalues[largest].real - 1.0)
                    mode = (w, holdable)
            y = plant.output()
            u = controller.step(y, reference[k])
            plant.step(u)
            if k < JUMP - 10 or (k - JUMP) % every:
                continue
            xi = relative_parameter_error(plant.innovations_model(k).theta,
                                          controller.model.theta)
            line = (f'    k {k}: {estimator.restarts} restart(s), {estimator.refits} re-fit(s), '
                    f'|y| {np.abs(y).max():.3g}{y_unit}, |u| {np.abs(u).max():.3g}{u_unit}, '
                    f'xi {xi:.3g}')
            if controller.design is not None:
                radius = np.abs(np.linalg.eigvals(closed_loop_matrix(plant, controller))).max()
                line += (f', loop radius {radius:.3f}, '
                         f'|K_FB| {np.linalg.norm(controller.design.K):.3g}')
            if mode is not None:
                line += f", w' x / holdable {mode[0] @ plant.x / mode[1]:.2f}"
            print(line, flush=True)


def detector_without_a_jump(seed: int, snr_db: float, overrides: Optional[dict] = None,
                            plant_name: str = 'two_link_robot'):
    """The largest change statistic of a run without a jump, and the restarts it caused."""
    parameters = load_parameters(config_path(plant_name), {
        **(overrides or {}), 'seed': seed, 'snr_db': snr_db})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    reference = build_reference(parameters, STEPS, plant.p)
    largest = 0.0
    for k in range(STEPS):
        plant.step(controller.step(plant.output(), reference[k]))
        statistic = controller.estimator.change_statistic
        if np.isfinite(statistic):
            largest = max(largest, statistic)
    return largest, controller.estimator.restarts


def main(args=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--plant', default='two_link_robot', choices=('two_link_robot', 'jet'),
                        help='the config whose plant jumps')
    parser.add_argument('--seeds', type=int, default=4)
    parser.add_argument('--first', type=int, default=0, help='the first seed')
    parser.add_argument('--jobs', type=int, default=1,
                        help='seeds run at a time, in separate processes')
    parser.add_argument('--limits', type=float, nargs='+', default=[20.0, 60.0],
                        help='input limits +-L (N m for the robot)')
    parser.add_argument('--variants', nargs='+', choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument('--refit-samples', type=int, default=None,
                        help="the identifier's refit_samples (0: no re-fit after a restart)")
    parser.add_argument('--saturation', choices=SATURATION_MODES, default=None,
                        help="the controller's saturation (the config's: 'protect_unstable')")
    parser.add_argument('--trace', type=int, default=None, metavar='SEED',
                        help='also print the run of this seed around the jump')
    parser.add_argument('--no-detector-check', action='store_true',
                        help='skip the runs without a jump')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='override a robot config parameter (a YAML value), e.g. '
                        'excitation_hold=1')
    options = parser.parse_args(args)
    if options.jobs < 1:
        parser.error(f'--jobs must be at least 1, got {options.jobs}')
    if options.seeds < 1:
        parser.error(f'--seeds must be at least 1, got {options.seeds}')
    overrides = parse_overrides(parser, options.set, plant_name=options.plant)
    plant_name = options.plant
    u_unit, y_unit = UNITS.get(plant_name, ('', ''))
    if options.refit_samples is not None:
        overrides['refit_samples'] = options.refit_samples
    if options.saturation is not None:
        overrides['saturation'] = options.saturation
    seeds = range(options.first, options.first + options.seeds)
    for snr_db in () if options.no_detector_check else (30.0, 20.0):
        runs = list(seed_rows(functools.partial(detector_without_a_jump, snr_db=snr_db,
                                                overrides=overrides, plant_name=plant_name),
                              seeds, options.jobs))
        print(f'no jump, {snr_db:g} dB, seeds {_span(seeds)}: the change statistic (mean of '
              f"e' Lambda^-1 e over 20 samples) peaks at "
              f'{", ".join(f"{largest:.2f}" for largest, _ in runs)}; '
              f'{sum(restarts for _, restarts in runs)} restart(s)', flush=True)
    for variant in options.variants:
        radius = old_gains_on_new_plant(variant, 0, overrides, plant_name)
        print(f'{variant}@{JUMP}: old model and gains on the new plant (seed 0): loop '
              f'spectral radius {radius:.4f}')
        for limit in sorted(set(options.limits) | {1000.0}):
            peak, typical, peak_y, gain = true_model_design(variant, 0, limit, overrides,
                                                            plant_name)
            print(f'  true-model design (seed 0; |K_FB| {gain:.3g} after the jump), limits '
                  f'+-{limit:g}{u_unit}, over the last third: max |u| {peak:.1f}{u_unit}, '
                  f'median |u| {typical:.1f}{u_unit}, max |y| {peak_y:.3g}{y_unit}')
        for limit in options.limits if options.trace is not None else ():
            print(f'  trace, limits +-{limit:g}{u_unit}, seed {options.trace}:', flush=True)
            trace(variant, options.trace, limit, overrides, plant_name=plant_name)
        for limit in options.limits:
            outcomes = []
            run = functools.partial(self_tuning, variant=variant, limit=limit,
                                    overrides=overrides, plant_name=plant_name)
            for seed, row in zip(seeds, seed_rows(run, seeds, options.jobs)):
                outcomes.append(row['outcome'])
                print(f'  self-tuning, limits +-{limit:g}{u_unit}, seed {seed}: '
                      f'{row["outcome"]}, max |y| over the last 500 samples '
                      f'{row["late"]:.3g}{y_unit}, worst '
                      f'steady-state error after 2400 {row["steady"]:.3g}, xi(3000) '
                      f'{row["xi"]:.3g}, {row["restarts"]} restart(s), {row["refits"]} '
                      're-fit(s)', flush=True)
            print(f'  {variant}, +-{limit:g}{u_unit}: ' + ', '.join(
                f'{outcomes.count(name)} {name}' for name in ('tracks', 'bounded', 'diverges'))
                + f' of {options.seeds} (seeds {_span(seeds)}); not tracking: '
                + (', '.join(str(seed) for seed, outcome in zip(seeds, outcomes)
                             if outcome != 'tracks') or 'none'), flush=True)


def _span(seeds: range) -> str:
    return f'{seeds.start}-{seeds.stop - 1}' if len(seeds) > 1 else str(seeds.start)


if __name__ == '__main__':
    main()
