"""ARMAX identification: speed and accuracy of the batch and recursive estimators.

Run with ``make bench`` (or ``python benchmarks/bench_armax.py``). In one run it
measures, on this machine:

* the batch ML fit of Example 2 (N = 1000, 20 dB) over several seeds: median time
  and xi, beside statsmodels VARMAX(2, 2) with the lagged inputs as exogenous
  regressors on the same data (slow: about a minute per fit);
* ``RecursiveArmax.update`` median time for p = m = 2, l = 2 and p = m = 4, l = 3.
"""

import argparse
import time
import warnings

import numpy as np

from blockroots_ros.core import (
    ArmaxModel,
    RecursiveArmax,
    example2_data,
    fit_armax,
    prbs,
    relative_parameter_error,
    simulate_armax_snr,
)


def varmax_fit(y, u, order):
    from statsmodels.tsa.statespace.varmax import VARMAX

    samples, p = y.shape
    m = u.shape[1]
    exog = np.zeros((samples, order * m))
    for lag in range(1, order + 1):
        exog[lag:, (lag - 1) * m:lag * m] = u[:-lag]
    model = VARMAX(y, exog=exog, order=(order, order), trend='n')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        result = model.fit(disp=False, maxiter=1000)
    params = dict(zip(model.param_names, result.params))
    B = np.zeros((order, p, m))
    for lag in range(order):
        for row in range(p):
            for column in range(m):
                B[lag, row, column] = params[f'beta.x{lag * m + column + 1}.y{row + 1}']
    # statsmodels: y = sum Phi_i y(t-i) + beta x + e + sum Theta_i e(t-i)
    return ArmaxModel(-result.coefficient_matrices_var, B, result.coefficient_matrices_vma)


def time_updates(p, m, order, samples, rng):
    for _ in range(100):
        candidate = ArmaxModel(rng.normal(size=(order, p, p)) * 0.3,
                               rng.normal(size=(order, p, m)),
                               rng.normal(size=(order, p, p)) * 0.2)
        if candidate.is_stable() and candidate.is_minimum_phase():
            break
    data = simulate_armax_snr(candidate, prbs(samples, m, rng), 20.0, rng)
    estimator = RecursiveArmax(p, m, order, warmup=0)
    times = np.empty(samples)
    previous = np.zeros(m)
    for k in range(samples):
        start = time.perf_counter()
        estimator.update(data.y[k], previous)
        times[k] = time.perf_counter() - start
        previous = data.u[k]
    return np.median(times), np.percentile(times, 99)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--varmax-seeds', type=int, default=1,
                        help='how many seeds statsmodels VARMAX also fits (0 to skip)')
    parser.add_argument('--repeats', type=int, default=5)
    options = parser.parse_args()

    print('Batch ML, Example 2 (N = 1000 PRBS, 20 dB per output)')
    print(f'{"seed":>4} | {"fit_armax ms":>12} {"xi":>9} {"iter":>4} | '
          f'{"VARMAX s":>9} {"xi":>9}')
    times, errors = [], []
    for seed in range(options.seeds):
        data = example2_data(np.random.default_rng(seed))
        durations = []
        for _ in range(options.repeats):
            start = time.perf_counter()
            result = fit_armax(data.y, data.u, 2)
            durations.append(time.perf_counter() - start)
        xi = relative_parameter_error(data.model.theta, result.model.theta)
        times.append(np.median(durations))
        errors.append(xi)
        row = (f'{seed:>4} | {np.median(durations) * 1e3:>12.1f} {xi:>9.4%} '
               f'{result.iterations:>4} | ')
        if seed < options.varmax_seeds:
            start = time.perf_counter()
            varmax = varmax_fit(data.y, data.u, 2)
            elapsed = time.perf_counter() - start
            row += (f'{elapsed:>9.1f} '
                    f'{relative_parameter_error(data.model.theta, varmax.theta):>9.4%}')
        else:
            row += f'{"-":>9} {"-":>9}'
        print(row)
    print(f'median fit time {np.median(times) * 1e3:.1f} ms, median xi {np.median(errors):.4%}')

    print('\nRecursiveArmax.update (RML, cold start), 3000 updates')
    rng = np.random.default_rng(0)
    for p, m, order in ((2, 2, 2), (4, 4, 3)):
        median, p99 = time_updates(p, m, order, 3000, rng)
        print(f'  p = m = {p}, l = {order}: median {median * 1e6:.1f} us, p99 {p99 * 1e6:.1f} us')


if __name__ == '__main__':
    main()
