"""How often a full smallest-gain solvent search finds the smallest gain, by random starts.

Run with ``python benchmarks/solvent_search.py [--seed 14] [--searches 20]
[--starts 0 1 4] [--own-model | --perturbed N [--perturbation 0.01]]``. It runs the jet's config
(``config/jet.yaml``, seed ``--seed``) until its loop closes and takes the model of that
step and the solvents in use before it: what the controller's first full search runs on.
With ``--own-model`` it takes the plant's own innovations model instead, and no solvents
in use. On that model it makes ``--searches`` full searches
(:func:`minimum_gain_solvents`, objective ``gain``, the config's desired poles) with the
search seeds 0, 1, ..., for each count of random starts per grouping in ``--starts``
(``SEARCH_STARTS`` is the core's default; 0 leaves the unit-vector and plant starts and
the solvents in use). It prints, for each count, the smallest, median and largest
``|K_FB|`` found, the misses (searches that stopped more than twice above the smallest
gain any search of the run found) and the time per search. The controller searches with
its own seed, the run's: that search is marked.

With ``--perturbed N`` it searches instead on N models near the plant's own: its ``A``
and ``B`` coefficients each scaled by ``1 + --perturbation * n``, ``n`` standard normal
(model ``i`` drawn with seed ``i``), one search per model and count of starts (search
seed ``i``). It prints, for each count, on how many models the search came within 1 %
of the smallest gain any count found on that model, and the largest ratio to it: how
the landscapes of the estimates a run meets treat the search.

Each search costs about one L-BFGS run per start (3 groupings of the jet's four real
poles); the time per search grows with the starts.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from blockroots_ros.config import build_reference  # noqa: E402
from blockroots_ros.core.armax import ArmaxModel, relative_parameter_error  # noqa: E402
from blockroots_ros.core.solvent_design import SEARCH_STARTS, minimum_gain_solvents  # noqa

from robot_seeds import _setup  # noqa: E402  (same folder: a config's plant and controller)

#: A search misses when it stops this many times above the smallest gain found.
MISS_FACTOR = 2.0
#: ``--perturbed``: a search "finds" a model's smallest gain within this ratio of it.
FOUND_RATIO = 1.01


def own_model(seed: int):
    """``(model, eigenvalues)``: the jet plant's own innovations model and the desired poles."""
    _, plant, self_tuning = _setup(seed, None, None, 'jet')
    return plant.innovations_model(), self_tuning.controller.desired.eigenvalues


def perturbed_models(model, count: int, scale: float):
    """``count`` copies of ``model`` with each ``A``, ``B`` coefficient scaled by ``1 + scale n``.

    Model ``i`` draws ``n`` with ``numpy.random.default_rng(i)``; ``D`` is kept.
    """
    p, m, order = model.outputs, model.inputs, model.order
    size = order * p * (p + m)  # the A, B part of theta
    models = []
    for index in range(count):
        theta = model.theta.copy()
        theta[:size] *= 1 + scale * np.random.default_rng(index).standard_normal(size)
        models.append(ArmaxModel.from_theta(theta, p, m, order, dt=model.dt))
    return models


def perturbed_searches(model, eigenvalues, count: int, scale: float, starts_counts) -> None:
    """Print how often a search finds the smallest gain on models near ``model``."""
    forms = [near.innovations_form() for near in perturbed_models(model, count, scale)]
    gains = np.empty((len(starts_counts), count))
    seconds = []
    for row, starts in enumerate(starts_counts):
        start = time.perf_counter()
        for index, form in enumerate(forms):
            gains[row, index] = minimum_gain_solvents(
                form.A_o, form.B_o, eigenvalues, starts=starts, seed=index,
                objective='gain').gain_norm
        seconds.append((time.perf_counter() - start) / count)
    ratios = gains / gains.min(axis=0)
    for row, starts in enumerate(starts_counts):
        print(f'starts {starts}: within {100 * (FOUND_RATIO - 1):.0f} % of the smallest gain '
              f'found on {np.sum(ratios[row] <= FOUND_RATIO)} of {count} models, largest '
              f'ratio {ratios[row].max():.3g}, median |K_FB| {np.median(gains[row]):.3g}, '
              f'{seconds[row]:.1f} s per search')


def closing_model(seed: int, max_steps: int = 3000):
    """The jet loop's model and solvents in use at the step its loop closes.

    Returns ``(model, solvents, step, xi, eigenvalues)``; ``xi`` is against the plant's
    own innovations model at that step.
    """
    parameters, plant, self_tuning = _setup(seed, None, None, 'jet')
    controller = self_tuning.controller
    reference = build_reference(parameters, max_steps, plant.p)
    with np.errstate(all='ignore'):
        for k in range(max_steps):
            y = plant.output()
            in_use = controller.solvents.copy()
            u = self_tuning.step(y, reference[k])
            if self_tuning.closed_loop:
                xi = relative_parameter_error(plant.innovations_model(k).theta,
                                              self_tuning.model.theta)
                return self_tuning.model, in_use, k, xi, controller.desired.eigenvalues
            plant.step(u)
    raise RuntimeError(f'the loop of seed {seed} did not close in {max_steps} steps')


def main(args=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=14, help='the jet run (default: 14)')
    parser.add_argument('--searches', type=int, default=None,
                        help='search seeds 0 .. N-1 per count of starts (default 20)')
    parser.add_argument('--starts', type=int, nargs='+', default=[1, SEARCH_STARTS],
                        help=f'random starts per grouping (default: 1 {SEARCH_STARTS})')
    parser.add_argument('--own-model', action='store_true',
                        help="search on the plant's own model, not the run's estimate")
    parser.add_argument('--perturbed', type=int, default=0, metavar='N',
                        help="search once on each of N models near the plant's own")
    parser.add_argument('--perturbation', type=float, default=0.01,
                        help='--perturbed: relative size of the A, B changes (default 0.01)')
    options = parser.parse_args(args)
    if options.perturbed and (options.own_model or options.searches is not None):
        parser.error('--perturbed makes one search per model: it takes neither --own-model '
                     'nor --searches')
    options.searches = 20 if options.searches is None else options.searches
    if options.searches < 1:
        parser.error(f'--searches must be at least 1, got {options.searches}')
    if min(options.starts) < 0:
        parser.error(f'--starts must not be negative, got {min(options.starts)}')
    if options.perturbed < 0:
        parser.error(f'--perturbed must not be negative, got {options.perturbed}')
    if not (np.isfinite(options.perturbation) and options.perturbation > 0):
        parser.error(f'--perturbation must be a positive number, got {options.perturbation}')
    if options.perturbed:
        print(f"jet seed {options.seed}: {options.perturbed} models with A, B "
              f"{options.perturbation:g} (relative) off the plant's own")
        perturbed_searches(*own_model(options.seed), options.perturbed, options.perturbation,
                           options.starts)
        return 0
    if options.own_model:
        (model, eigenvalues), in_use = own_model(options.seed), None
        print(f"jet seed {options.seed}: the plant's own model")
    else:
        model, in_use, step, xi, eigenvalues = closing_model(options.seed)
        print(f'jet seed {options.seed}: the loop closes at step {step}, on an estimate '
              f'with xi {xi:.2g}; its first search uses search seed {options.seed}')
    form = model.innovations_form()
    found = {}
    for starts in options.starts:
        gains, start = [], time.perf_counter()
        for search_seed in range(options.searches):
            choice = minimum_gain_solvents(form.A_o, form.B_o, eigenvalues, starts=starts,
                                           seed=search_seed, objective='gain', initial=in_use)
            gains.append(choice.gain_norm)
        found[starts] = (np.array(gains), (time.perf_counter() - start) / options.searches)
    smallest = min(gains.min() for gains, _ in found.values())
    for starts, (gains, seconds) in found.items():
        misses = np.flatnonzero(gains > MISS_FACTOR * smallest)
        own = (f"; the run's own (seed {options.seed}): {gains[options.seed]:.3g}"
               if not options.own_model and options.seed < gains.size else '')
        print(f'starts {starts}: |K_FB| {gains.min():.3g} / {np.median(gains):.3g} / '
              f'{gains.max():.3g} (min / median / max), {misses.size} of {gains.size} '
              f'searches missed (seeds {", ".join(map(str, misses)) or "none"}), '
              f'{seconds:.1f} s per search{own}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
