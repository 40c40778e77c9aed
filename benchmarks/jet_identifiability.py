"""Why the jet (Example 1) is hard to self-tune: what its data can determine.

Prints, for the jet and (for scale) the two-link robot:

1. the modes of the jet's true innovations model and how strongly the inputs reach
   them (``|w_i' B|`` for the left eigenvectors ``w_i``); then, for the jet, its
   ``unstable_real`` variant and the robot, the poles, the transmission zeros (a zero
   beside a pole leaves that mode faint in the input-output data) and, for the stable
   ones, the Hankel singular values;
2. the Cramer-Rao bound on ``E[xi]`` after ``--samples`` open-loop samples of PRBS,
   over the sample time, the SNR and the PRBS amplitude
   (:func:`blockroots_ros.core.parameter_error_bound`): no unbiased identifier does
   better on such data;
3. for two desired pole sets and two solvent choices: ``|K_FB|`` of the design with
   the true model, and how far the true closed-loop poles land from the desired ones
   when the design uses a model drawn from the bound's covariance (``--draws`` draws).

Run: ``python benchmarks/jet_identifiability.py`` (about 80 s here).
"""

import argparse
import os
import sys
import warnings

import numpy as np
import scipy.linalg

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from blockroots_ros.core import ArmaxModel, parameter_error_bound, prbs  # noqa: E402
from blockroots_ros.core.plant_variants import robot_variant  # noqa: E402
from blockroots_ros.core.plants import jet, two_link_robot  # noqa: E402
from blockroots_ros.core.self_tuning import BlockRootController, DesiredRoots  # noqa: E402
from blockroots_ros.core.placement import pole_distance  # noqa: E402
from blockroots_ros.core.simulation import state_feedback_poles  # noqa: E402

POLE_SETS = {'[0.9, 0.85, 0.8, 0.75]': [0.9, 0.85, 0.8, 0.75],
             '[0.95, 0.9, 0.86, 0.82] (config)': [0.95, 0.9, 0.86, 0.82]}


def open_loop_data(plant, samples: int, amplitude: float, seed: int):
    """``samples`` of PRBS at ``amplitude`` through ``plant``; ``(y, u)``."""
    u = amplitude * prbs(samples, plant.m, np.random.default_rng(seed))
    return plant.run(u), u


def transmission_zeros(A, B, C):
    """The finite invariant zeros of ``(A, B, C, 0)``: where the Rosenbrock pencil drops rank."""
    states, inputs = B.shape
    outputs = C.shape[0]
    pencil = np.block([[A, B], [C, np.zeros((outputs, inputs))]])
    mass = np.zeros_like(pencil)
    mass[:states, :states] = np.eye(states)
    zeros = scipy.linalg.eigvals(pencil, mass)
    return np.sort_complex(zeros[np.isfinite(zeros)])


def hankel_singular_values(A, B, C):
    """``sqrt(eig(W_c W_o))`` of a stable discrete system, largest first."""
    controllability = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
    observability = scipy.linalg.solve_discrete_lyapunov(A.T, C.T @ C)
    values = np.abs(np.linalg.eigvals(controllability @ observability))
    return np.sqrt(np.sort(values)[::-1])


def print_poles_and_zeros(seed: int) -> None:
    """Poles, transmission zeros and Hankel singular values of the jet, its variant, the robot."""
    nominal = jet(seed=seed)
    variant = robot_variant(nominal.A, nominal.B, nominal.C, 'unstable_real')
    systems = [('jet', (nominal.A, nominal.B, nominal.C)), ('jet unstable_real', variant)]
    robot = two_link_robot(seed=seed)
    systems.append(('robot', (robot.A, robot.B, robot.C)))
    for name, (A, B, C) in systems:
        poles = np.sort_complex(np.linalg.eigvals(A))
        line = (f'  {name}: poles {np.array2string(poles, precision=4)}, transmission zeros '
                f'{np.array2string(transmission_zeros(A, B, C), precision=4)}')
        if np.abs(poles).max() < 1.0:
            values = hankel_singular_values(A, B, C)
            line += (f'; Hankel singular values {np.array2string(values, precision=3)} '
                     f'(smallest / largest {values[-1] / values[0]:.2g})')
        print(line)


def bound(plant, samples: int, amplitude: float, seed: int):
    y, u = open_loop_data(plant, samples, amplitude, seed)
    return parameter_error_bound(plant.innovations_model(), y, u)


def drawn_pole_errors(model: ArmaxModel, covariance, poles, design, draws: int, rng):
    """Pole errors of the true loop with gains designed on models drawn from the bound.

    ``theta ~ N(model.theta, covariance)``; ``design(drawn)`` returns ``K_FB`` or
    ``None`` (a failed design counts as an infinite error). Shape (draws,).
    """
    values, vectors = np.linalg.eigh(covariance)
    root = vectors * np.sqrt(np.clip(values, 0.0, None))
    errors = []
    for _ in range(draws):
        theta = model.theta + root @ rng.standard_normal(model.theta.size)
        drawn = ArmaxModel.from_theta(theta, model.outputs, model.inputs, model.order,
                                      noise_cov=model.noise_cov)
        K = design(drawn)
        errors.append(np.inf if K is None else pole_distance(
            state_feedback_poles(model, K), np.asarray(poles)))
    return np.array(errors)


def fresh_design(model: ArmaxModel, desired: DesiredRoots, objective: str):
    """``K_FB`` on ``model`` with solvents searched afresh by ``objective``, or None."""
    controller = BlockRootController(model.outputs, model.inputs, model.order, desired,
                                     max_gain_norm=np.inf, solvent_objective=objective)
    if not controller.choose_solvents(model):
        return None
    result = controller.redesign(model)
    return None if result is None else result.K


def gain_and_pole_error(model: ArmaxModel, covariance, poles, objective: str, draws: int,
                        rng):
    """``|K_FB|`` on ``model`` and the median, worst pole error of designs on draws."""
    def design(on):
        return fresh_design(on, DesiredRoots.from_eigenvalues(poles, 2), objective)

    K = design(model)
    errors = drawn_pole_errors(model, covariance, poles, design, draws, rng)
    return float(np.linalg.norm(K)), float(np.median(errors)), float(np.max(errors))


def main(args=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=1000)
    parser.add_argument('--draws', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    options = parser.parse_args(args)
    warnings.simplefilter('ignore')

    model = jet(seed=options.seed).innovations_model()
    form = model.innovations_form()
    modes, right = np.linalg.eig(form.A_o)
    reach = np.linalg.norm(np.linalg.solve(right, form.B_o), axis=1)
    order = np.argsort(-modes.real)
    print("jet modes at T = 0.05 s and |w' B|:")
    for index in order:
        print(f'  {modes[index].real:.3f}  {reach[index]:.4f}')
    print_poles_and_zeros(options.seed)

    print(f'\nCramer-Rao bound on E[xi] after {options.samples} open-loop samples of PRBS')
    amplitudes = (1.0, 5.0, 20.0)
    print(f'{"plant":>10} {"T s":>5} {"SNR dB":>6} ' +
          ' '.join(f'{"amp " + format(a, "g"):>9}' for a in amplitudes) + '   cond(F)')
    rows = [('robot', 0.05, snr) for snr in (30.0, 20.0)]
    rows += [('jet', dt, snr) for dt in (0.05, 0.1, 0.2) for snr in (30.0, 60.0, 80.0)]
    for name, dt, snr in rows:
        results = []
        for amplitude in amplitudes:
            plant = (two_link_robot(seed=options.seed, snr_db=snr) if name == 'robot'
                     else jet(seed=options.seed, snr_db=snr, dt=dt))
            results.append(bound(plant, options.samples, amplitude, options.seed + 10))
        print(f'{name:>10} {dt:>5} {snr:>6g} ' + ' '.join(f'{r.xi:>9.3g}' for r in results) +
              f'   {results[0].condition:.2g}')

    snr, amplitude = 80.0, 5.0
    covariance = bound(jet(seed=options.seed, snr_db=snr), options.samples, amplitude,
                       options.seed + 10).covariance
    print(f'\ndesigns on the jet at T = 0.05 s; model errors drawn from the bound at {snr:g} dB, '
          f'PRBS {amplitude:g}, {options.samples} samples')
    print(f'{"desired poles":>34} {"solvents":>8} {"|K_FB| true":>11} {"pole err median":>15}'
          f' {"worst":>8}')
    rng = np.random.default_rng(options.seed)
    for label, poles in POLE_SETS.items():
        for objective in ('robust', 'gain'):
            norm, median, worst = gain_and_pole_error(model, covariance, poles, objective,
                                                      options.draws, rng)
            print(f'{label:>34} {objective:>8} {norm:>11.3g} {median:>15.3g} {worst:>8.3g}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
