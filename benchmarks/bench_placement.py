"""Time and accuracy of observer_gain / feedback_gain beside scipy.signal.place_poles.

Run with ``make bench``. For each n in {4, 8, 16} it draws seeded random systems
with m inputs and p = m outputs, desired real and complex roots inside the unit
circle, and reports the median time per call and the worst relative placement
error, matched optimally, for both methods on the same systems.
"""

import argparse
import functools
import time

import numpy as np
import scipy.signal
from scipy.optimize import linear_sum_assignment

from blockroots_ros.core import feedback_gain, observer_gain, solvents_from_eigenvalues

CASES = [(4, 2), (8, 2), (8, 4), (16, 4)]


def placement_error(got, wanted):
    cost = np.abs(np.asarray(got)[:, None] - np.asarray(wanted)[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float((cost[rows, cols] / np.maximum(1.0, np.abs(wanted[cols]))).max())


def draw(rng, size, inputs):
    A = rng.normal(size=(size, size)) / np.sqrt(size)
    B = rng.normal(size=(size, inputs))
    pairs = size // 4
    angles = np.linspace(0.4, 2.6, pairs)
    complex_roots = 0.6 * np.exp(1j * angles)
    reals = np.linspace(-0.85, 0.85, size - 2 * pairs)
    roots = np.concatenate([complex_roots, complex_roots.conj(), reals])
    return A, B, roots


def timed(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return result, float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--systems', type=int, default=20)
    parser.add_argument('--repeats', type=int, default=20)
    options = parser.parse_args()
    rng = np.random.default_rng(0)
    header = (f'{"n":>3} {"m":>2} | {"feedback_gain":>22} | {"observer_gain":>22} | '
              f'{"place_poles (K)":>22}')
    print(header)
    print(f'{"":>6} | {"median us   worst err":>22} | {"median us   worst err":>22} | '
          f'{"median us   worst err":>22}')
    print('-' * len(header))
    for size, inputs in CASES:
        results = {'feedback': ([], []), 'observer': ([], []), 'scipy': ([], [])}
        for _ in range(options.systems):
            A, B, roots = draw(rng, size, inputs)
            solvents = solvents_from_eigenvalues(roots, inputs)
            C = B.T
            K, seconds = timed(functools.partial(feedback_gain, A, B, solvents), options.repeats)
            results['feedback'][0].append(seconds)
            results['feedback'][1].append(placement_error(np.linalg.eigvals(A - B @ K), roots))
            L, seconds = timed(functools.partial(observer_gain, A, C, solvents), options.repeats)
            results['observer'][0].append(seconds)
            results['observer'][1].append(placement_error(np.linalg.eigvals(A - L @ C), roots))
            placed, seconds = timed(functools.partial(scipy.signal.place_poles, A, B, roots),
                                    options.repeats)
            results['scipy'][0].append(seconds)
            results['scipy'][1].append(placement_error(
                np.linalg.eigvals(A - B @ placed.gain_matrix), roots))
        cells = [f'{np.median(t) * 1e6:9.1f}   {max(e):9.2e}' for t, e in results.values()]
        print(f'{size:>3} {inputs:>2} | ' + ' | '.join(f'{cell:>22}' for cell in cells))


if __name__ == '__main__':
    main()
