"""How the robot's start-up and identification fare over many seeds, not just the demo's.

Run with ``python benchmarks/robot_seeds.py [--seeds 40] [--steps 1000] [--snr 30]``.
For each seed of the robot config it runs the self-tuning loop and prints xi at the
last step against the plant's own innovations ARMAX, split into its ``A, B`` part
(what the design uses) and its ``D`` part, the step the loop closed at, the
warm-start retries and the estimator's own ``trace(P) / |theta|^2``. A run is
classed as

* *ok*: xi below 1 %;
* *local minimum*: xi above 50 % (the warm start took a wrong basin of the
  likelihood and the recursion stayed there; the start-up rule keeps the loop
  open);
* *drift*: xi between 1 % and 50 %.

It ends with the count of each class and the median xi.
"""

import argparse

import numpy as np

from blockroots_ros.config import build_controller, build_plant, build_reference, config_path
from blockroots_ros.config import load_parameters


def one_seed(seed: int, steps: int, snr_db: float) -> dict:
    parameters = load_parameters(config_path('two_link_robot'), {'seed': seed,
                                                                  'snr_db': snr_db})
    plant = build_plant(parameters)
    controller = build_controller(parameters, plant)
    reference = build_reference(parameters, steps, plant.p)
    with np.errstate(all='ignore'):
        for k in range(steps):
            plant.step(controller.step(plant.output(), reference[k]))
    true_theta = plant.innovations_model(steps - 1).theta
    error = controller.estimator.theta - true_theta
    norm = float(true_theta @ true_theta)
    ab_size = controller.order * controller.p * (controller.p + controller.m)
    xi = float(error @ error) / norm
    return {'xi': xi, 'xi_ab': float(error[:ab_size] @ error[:ab_size]) / norm,
            'xi_d': float(error[ab_size:] @ error[ab_size:]) / norm,
            'closed_at': controller.closed_at, 'retries': controller.estimator.warmup_retries,
            'xi_estimate': controller.xi_estimate,
            'class': 'ok' if xi < 0.01 else 'local minimum' if xi > 0.5 else 'drift'}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=40)
    parser.add_argument('--first', type=int, default=0, help='the first seed')
    parser.add_argument('--steps', type=int, default=1000)
    parser.add_argument('--snr', type=float, default=30.0, help='plant noise SNR, dB')
    options = parser.parse_args()
    rows = []
    for seed in range(options.first, options.first + options.seeds):
        row = one_seed(seed, options.steps, options.snr)
        rows.append(row)
        print(f'seed {seed:2d}: xi({options.steps}) {row["xi"]:.3g} (A, B {row["xi_ab"]:.3g}, '
              f'D {row["xi_d"]:.3g}), closed at {row["closed_at"]}, {row["retries"]} '
              f'warm-start retries, own estimate {row["xi_estimate"]:.3g}: {row["class"]}',
              flush=True)
    classes = [row['class'] for row in rows]
    print(', '.join(f'{classes.count(name)} {name}' for name in ('ok', 'drift', 'local minimum'))
          + f' of {options.seeds}; median xi({options.steps}) '
          f'{np.median([row["xi"] for row in rows]):.3g}; loop closed on '
          f'{sum(row["closed_at"] is not None for row in rows)}')


if __name__ == '__main__':
    main()
