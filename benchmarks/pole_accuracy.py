"""How close to the desired poles the robot's loop can get at a given noise level.

For each SNR it runs the robot's self-tuning loop (``config/two_link_robot.yaml``,
``--steps`` samples; ``--plant jet`` for ``config/jet.yaml``, by default at its own
80 dB) and prints

* what the run reached: ``xi`` at the end, the part of it in ``A`` and ``B`` (the
  design uses only those; ``D`` sets the observer gain), and the pole error (the
  largest distance of the true closed-loop poles, with the final gains, from the
  desired ones);
* the Cramer-Rao bound on ``E[xi]`` and on its ``A, B`` part for the data that run
  produced (its own ``y`` and ``u``, closed loop included;
  :func:`blockroots_ros.core.parameter_error_bound`): no unbiased identifier does
  better on them. The information on ``D`` comes from the innovations themselves and
  does not grow with the SNR, so at high SNR ``D`` dominates the whole bound;
* the pole error of the design (the config's poles and solvent choice) on models
  drawn from that bound, ``theta ~ N(theta_true, F^-1)``: median and 90th percentile
  over ``--draws`` draws, and the share of draws more than 1e-3 off. This is what
  "once xi is small, the poles are within 1e-3" asks of the data.

``--design KEY=VALUE`` (repeatable) changes the design used on the drawn models only,
e.g. ``--design desired_poles_real=[0.9,0.87,0.72,0.67]`` (poles next to the open
loop's) or ``--design solvent_choice=gain``; the run and the bound stay the config's.
It shows how much of the pole error another choice of poles or solvents would remove.
``--fresh-search`` also designs on the run's final estimate with solvents searched
afresh for each objective (``robust``, ``balanced``, ``gain``) and prints ``|K_FB|`` and
the pole error of each on the true plant, beside those of the run's own final design.

Run: ``python benchmarks/pole_accuracy.py [--steps 3000] [--snr 20 30 60 80]
[--seed N] [--plant jet] [--design KEY=VALUE ...]`` (about 15 s here for the robot;
the jet's smallest-gain solvents are searched again on each drawn model, a few
minutes).
"""

import argparse
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from blockroots_ros.config import build_controller, build_plant, build_reference  # noqa: E402
from blockroots_ros.config import config_path, load_parameters  # noqa: E402
from blockroots_ros.core import ArmaxModel, parameter_error_bound  # noqa: E402
from blockroots_ros.core.block_root_controller import SOLVENT_OBJECTIVES  # noqa: E402
from blockroots_ros.core.placement import pole_distance  # noqa: E402
from blockroots_ros.core.simulation import simulate, state_feedback_poles, summarize  # noqa

from jet_identifiability import drawn_pole_errors, fresh_design  # noqa: E402  (same folder)
from robot_seeds import parse_overrides  # noqa: E402  (same folder)


def design_with(controller):
    """``K_FB`` designed by ``controller`` (its config's poles and solvent choice), or None."""
    def design(model: ArmaxModel):
        result = controller.redesign(model) if controller.choose_solvents(model) else None
        return None if result is None else result.K
    return design


def main(args=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--plant', choices=('two_link_robot', 'jet'), default='two_link_robot',
                        help='the config to run (config/PLANT.yaml)')
    parser.add_argument('--snr', type=float, nargs='+', default=None,
                        help="SNRs in dB (the robot's default 20 30 60 80, the jet's its "
                        "config's)")
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--draws', type=int, default=40)
    parser.add_argument('--design', action='append', default=[], metavar='KEY=VALUE',
                        help='a config parameter of the design on the drawn models')
    parser.add_argument('--fresh-search', action='store_true',
                        help="also design on the run's final estimate with solvents searched "
                        'afresh for each objective')
    options = parser.parse_args(args)
    design_overrides = parse_overrides(parser, options.design, '--design')
    config = config_path(options.plant)
    if options.snr is None:
        options.snr = [20.0, 30.0, 60.0, 80.0] if options.plant == 'two_link_robot' else \
            [float(load_parameters(config)['snr_db'])]
    warnings.simplefilter('ignore')
    rng = np.random.default_rng(options.seed)
    print(f'{options.plant}, seed {options.seed}, {options.steps} steps; pole errors are the '
          'largest distance from the desired poles')
    if design_overrides:
        print(f'drawn models designed with {design_overrides}')
    print(f'{"SNR dB":>6} {"run: xi end":>11} {"A, B part":>9} {"pole err":>9} '
          f'{"bound: xi":>9} {"A, B part":>9} {"drawn: median":>13} {"90 %":>8} '
          f'{"> 1e-3":>7}')
    for snr_db in options.snr:
        run_overrides = {'seed': options.seed, 'snr_db': snr_db}
        parameters = load_parameters(config, run_overrides)
        plant = build_plant(parameters)
        controller = build_controller(parameters, plant)
        record = simulate(plant, controller,
                          build_reference(parameters, options.steps, plant.p))
        summary = summarize(record)
        truth = plant.innovations_model(options.steps - 1)
        bound = parameter_error_bound(truth, record.y, record.u)
        final = controller.controller.design  # before the draws below re-design on theirs
        designer = controller if not design_overrides else build_controller(load_parameters(
            config, {**run_overrides, **design_overrides}), plant)
        errors = drawn_pole_errors(truth, bound.covariance, designer.desired.eigenvalues,
                                   design_with(designer.controller), options.draws, rng)
        pole_error = summary['pole_error']
        norm = float(truth.theta @ truth.theta)
        a_b = slice(0, truth.theta.size - truth.D.size)  # theta = (A, B, D)
        error = controller.model.theta[a_b] - truth.theta[a_b]
        print(f'{snr_db:>6g} {summary["xi_final"]:>11.2g} {error @ error / norm:>9.2g} '
              f'{pole_error if pole_error is not None else float("nan"):>9.2g} '
              f'{bound.xi:>9.2g} {np.trace(bound.covariance[a_b, a_b]) / norm:>9.2g} '
              f'{np.median(errors):>13.2g} {np.percentile(errors, 90):>8.2g} '
              f'{np.mean(errors > 1e-3):>7.1%}', flush=True)
        if options.fresh_search:
            print(f'{"":>6} the run\'s own solvents, final design: |K_FB| '
                  f'{np.linalg.norm(final.K):.3g}, pole error {pole_error:.2g}', flush=True)
            for objective in SOLVENT_OBJECTIVES:
                K = fresh_design(final.model, designer.desired, objective)
                error = np.inf if K is None else pole_distance(
                    state_feedback_poles(truth, K), designer.desired.eigenvalues)
                print(f'{"":>6} fresh {objective!r} search on the final estimate: |K_FB| '
                      f'{np.linalg.norm(K) if K is not None else np.inf:.3g}, pole error '
                      f'{error:.2g}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
