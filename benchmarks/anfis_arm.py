"""ANFIS on the nonlinear two-link arm: the same seeds with and without it.

Run with ``python benchmarks/anfis_arm.py [--seeds 10] [--steps 3000]``. Prints, per
setting, the median [min, max] over the seeds of: the one-step prediction error
RMS (last third, worst joint), xi of the linear part (against the linearisation's
innovations ARMAX) at the end, and the tracking RMS (last third, worst joint).
"""

import argparse

import numpy as np

from blockroots_ros.config import config_path, load_parameters
from blockroots_ros.sim import run


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--steps', type=int, default=3000)
    options = parser.parse_args()
    results = {False: [], True: []}
    for seed in range(options.seeds):
        for anfis in (False, True):
            summary = run(load_parameters(config_path('two_link_arm'),
                                          {'seed': seed, 'anfis': anfis}), options.steps)
            results[anfis].append((max(summary['prediction_error_rms']), summary['xi_final'],
                                   max(summary['tracking_rms']), summary['stable']))
    print(f'two_link_arm, {options.seeds} seeds, {options.steps} steps, 30 dB; '
          'median [min, max]')
    print(f'{"ANFIS":<6} | {"one-step prediction RMS [rad]":<32} | {"xi (linear part)":<30} | '
          f'{"tracking RMS [rad]":<30} | stable')
    for anfis in (False, True):
        values = np.array([row[:3] for row in results[anfis]])
        cells = [f'{np.median(values[:, i]):.3g} [{values[:, i].min():.3g}, '
                 f'{values[:, i].max():.3g}]' for i in range(3)]
        stable = sum(row[3] for row in results[anfis])
        print(f'{"on" if anfis else "off":<6} | {cells[0]:<32} | {cells[1]:<30} | '
              f'{cells[2]:<30} | {stable}/{options.seeds}')
    better = sum(on[0] < off[0] for on, off in zip(results[True], results[False]))
    print(f'ANFIS lowered the one-step prediction error on {better} of {options.seeds} seeds')


if __name__ == '__main__':
    main()
