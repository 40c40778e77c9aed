"""Offline self-tuning run: ``python -m blockroots_ros.sim --plant two_link_robot ...``.

Writes ``DIR/report.png`` and ``DIR/summary.json``. Parameters come from the
plant's file in ``config/`` (or ``--config``); options given here override it.
"""

import argparse
import os
import sys
import time
from typing import Any, Dict, List, Mapping, Optional


from .config import ConfigError, build_controller, build_plant, build_reference, config_path
from .config import load_parameters
from .core.plants import PLANT_NAMES
from .core.simulation import simulate, summarize
from .plots import make_out_folder, write_run

__all__ = ['run', 'main']


def run(parameters: Mapping, steps: int, out: Optional[str] = None, quiet: bool = True
        ) -> Dict[str, Any]:
    """Run the loop offline; write the report to ``out`` if given; return the summary."""
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    reference = build_reference(parameters, steps, plant.p)
    start = time.perf_counter()
    record = simulate(plant, controller, reference, steps)
    elapsed = time.perf_counter() - start
    summary = summarize(record, {'seed': int(parameters['seed']),
                                 'identifier_method': parameters['identifier_method'],
                                 'wall_time_s': elapsed})
    if out is not None:
        write_run(record, summary, out, f'{plant.name}: self-tuning block-root control, seed '
                                        f'{parameters["seed"]}')
    if not quiet:
        keys = ('xi_1000', 'xi_final', 'tracking_rms', 'steady_state_error', 'overshoot',
                'pole_error', 'stable', 'diverged_at', 'gain_updates', 'rejected_designs',
                'closed_at')
        for key in keys:
            print(f'{key:>20}: {summary[key]}')
    return summary


def main(args: Optional[List[str]] = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--plant', default='two_link_robot',
                        help='two_link_robot, jet, armax_example, two_link_arm, a shipped '
                             'config such as quadruple_tank, or a plant .yaml file')
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--seed', type=int, default=None)
    parser.add_argument('--out', default=None, help='folder for report.png and summary.json')
    parser.add_argument('--config', default=None, help='parameter file (default: config/<plant>)')
    parser.add_argument('--snr', type=float, default=None, help='plant noise SNR, dB')
    parser.add_argument('--method', choices=('rml', 'rels'), default=None)
    parser.add_argument('--estimate-delay', type=int, choices=(0, 1), default=None,
                        help='control sample k with the estimate after y(k) (0) or y(k-1) (1)')
    parser.add_argument('--schedule', nargs='*', default=None,
                        help='plant switches such as unstable@1500, unstable_real@1500 or '
                             'nonminimum_phase@1500')
    options = parser.parse_args(args)
    if options.steps < 1:
        parser.error('--steps must be positive')
    if options.out is not None:  # before the run, so that a bad folder costs no run
        make_out_folder(parser, options.out)
    path = options.config
    if path is None and not options.plant.endswith(('.yaml', '.yml')):
        path = config_path(options.plant)
        if not os.path.isfile(path):
            path = None
    plant = options.plant
    if options.config is not None and plant == 'two_link_robot':
        plant = None  # the default: the given parameter file's plant
    elif path is not None and plant not in PLANT_NAMES and not plant.endswith(('.yaml', '.yml')):
        plant = None  # a shipped config such as quadruple_tank names its plant file itself
    try:
        parameters = load_parameters(path, {
            'plant': plant,
            'seed': options.seed, 'snr_db': options.snr, 'identifier_method': options.method,
            'schedule': options.schedule, 'estimate_delay': options.estimate_delay})
        run(parameters, options.steps, options.out, quiet=False)
    except ConfigError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
