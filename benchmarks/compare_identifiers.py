"""The paper's claim: ML-based against RELS-based self-tuning and the design with the true model.

Run with ``python benchmarks/compare_identifiers.py [--seeds 10] [--plant two_link_robot]``.
The same seeds, plant noise, references and desired poles for all three; the
'true model' controller uses the plant's own innovations ARMAX and never adapts.
Prints a table of xi(k=1000), tracking RMS over the last third and the worst
overshoot, per method: the median and the range over the seeds.
"""

import argparse

import numpy as np

from blockroots_ros.config import build_controller, build_plant, build_reference, config_path
from blockroots_ros.config import load_parameters
from blockroots_ros.core.simulation import simulate, summarize


def run(plant_name, seed, method, steps):
    parameters = load_parameters(config_path(plant_name), {'seed': seed, 'estimate_delay': 0})
    if method in ('rml', 'rels'):
        parameters['identifier_method'] = method
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    if method == 'true model':
        controller.use_fixed_model(plant.innovations_model())
    record = simulate(plant, controller, build_reference(parameters, steps, plant.p), steps)
    return summarize(record)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--plant', default='two_link_robot')
    options = parser.parse_args()
    if options.steps < 1000:
        parser.error(f'--steps must be at least 1000 (the table reports xi(k=1000)), '
                     f'got {options.steps}')
    methods = ('rml', 'rels', 'true model')
    rows = {method: [] for method in methods}
    for seed in range(options.seeds):
        for method in methods:
            summary = run(options.plant, seed, method, options.steps)
            rows[method].append((summary['xi_1000'], max(summary['tracking_rms']),
                                 np.nanmax(np.array(summary['overshoot'], dtype=float)),
                                 summary['stable']))
    print(f'{options.plant}, {options.seeds} seeds, {options.steps} steps; median [min, max]')
    print(f'{"method":<12} | {"xi(k=1000)":<28} | {"tracking RMS (worst joint)":<28} | '
          f'{"worst overshoot":<26} | stable')
    for method in methods:
        values = np.array([row[:3] for row in rows[method]], dtype=float)
        stable = sum(row[3] for row in rows[method])
        cells = [f'{np.nanmedian(values[:, i]):.3g} [{np.nanmin(values[:, i]):.3g}, '
                 f'{np.nanmax(values[:, i]):.3g}]' for i in range(3)]
        print(f'{method:<12} | {cells[0]:<28} | {cells[1]:<28} | {cells[2]:<26} | '
              f'{stable}/{options.seeds}')


if __name__ == '__main__':
    main()
