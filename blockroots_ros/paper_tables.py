"""Print the paper's Examples 1 and 3 beside what the core computes.

Run as ``python -m blockroots_ros.paper_tables`` or ``ros2 run blockroots_ros
paper_tables``. Every "ours" number is computed here, from the printed inputs.
"""

import argparse
import sys
from typing import List, Optional, TextIO

import numpy as np

from .core import (
    block_observable_form,
    feedback_gain,
    feedforward_gain,
    observable_realization,
    observer_gain,
    solvent_eigenvalues,
    solvents_from_eigenvalues,
)
from .core.paper_examples import example1_jet, example3_robot

__all__ = ['example1_rows', 'example2_table', 'example3_rows', 'main']


def _row(name: str, paper: np.ndarray, ours: np.ndarray, relative: bool = False) -> tuple:
    difference = float(np.abs(np.asarray(paper) - np.asarray(ours)).max())
    if relative:
        difference = float(np.linalg.norm(paper - ours) / np.linalg.norm(paper))
    return name, np.asarray(paper), np.asarray(ours), difference, relative


def _sorted_spectrum(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((values.imag, values.real))]


def example1_rows() -> List[tuple]:
    """Rows (name, paper, ours, difference, relative) for Example 1 (jet observer)."""
    jet = example1_jet()
    form = block_observable_form(jet.A, jet.B, jet.C)
    latent_vectors = jet.C @ jet.V
    groups = [list(group) for group in jet.groups]
    solvents = solvents_from_eigenvalues(
        jet.eigenvalues, 2, vectors=[latent_vectors[:, g] for g in groups], groups=groups)
    L = observer_gain(jet.A, jet.C, [jet.S1, jet.S2])
    return [
        _row('A_o', jet.A_o, form.A),
        _row('B_o', jet.B_o, form.B),
        _row('S_1 from printed V (rel. Frobenius)', jet.S1, solvents[0], relative=True),
        _row('S_2 from printed V (rel. Frobenius)', jet.S2, solvents[1], relative=True),
        _row('L_o = T_o^-1 L from printed S_i', jet.L_o, np.linalg.solve(form.T, L)),
        _row('eig(A - L C)', np.sort(jet.eigenvalues),
             np.sort(np.linalg.eigvals(jet.A - L @ jet.C).real)),
    ]


def example3_rows() -> List[tuple]:
    """Rows for Example 3 (robot feedback and feedforward), plus the correct placement."""
    robot = example3_robot()
    form = observable_realization(robot.A_hat, robot.B_hat)
    solvents = [robot.S1, robot.S2]
    literal = feedback_gain(form.A, form.B, solvents, method='paper')
    placed = feedback_gain(form.A, form.B, solvents)
    return [
        _row("F_FB, eq. 45 literal (method='paper')", robot.F_FB, literal),
        _row('F_FF, eq. 48 with that F_FB', robot.F_FF,
             feedforward_gain(form.A, form.B, form.C, literal)),
        _row('L_o = D_i - A_i (eq. 39)', robot.L_o,
             np.concatenate([robot.D_hat[1] - robot.A_hat[1], robot.D_hat[0] - robot.A_hat[0]])),
        _row("eig(A_o - B_o F_FB), method='paper' (paper column: the intended roots)",
             _sorted_spectrum(robot.eigenvalues),
             _sorted_spectrum(np.linalg.eigvals(form.A - form.B @ literal))),
        _row("eig(A_o - B_o K), method='controllable' (paper column: eig of printed S_i)",
             _sorted_spectrum(solvent_eigenvalues(solvents)),
             _sorted_spectrum(np.linalg.eigvals(form.A - form.B @ placed))),
        ('|K|_F of the correct gain', np.array(np.nan), np.array(np.linalg.norm(placed)),
         float('nan'), False),
    ]


def example2_table(seed: int = 0) -> List[str]:
    """Example 2: true, printed and our ML estimates, N = 1000 PRBS samples at 20 dB."""
    from .core import armax_loss, example2_data, fit_armax, relative_parameter_error
    from .core.paper_examples import example2_armax

    data = example2_data(np.random.default_rng(seed))
    result = fit_armax(data.y, data.u, 2)
    printed = example2_armax()
    lines = [f'{"":>10} {"true":>8} {"paper":>8} {"ours":>8}']
    for name in 'ABD':
        true = getattr(data.model, name)
        paper = getattr(printed, name + '_hat')
        ours = getattr(result.model, name)
        for lag in range(2):
            for row in range(2):
                for column in range(2):
                    lines.append(f'{name}{lag + 1}[{row + 1},{column + 1}] '
                                 f'{true[lag, row, column]:8.4f} {paper[lag, row, column]:8.4f} '
                                 f'{ours[lag, row, column]:8.4f}')
    paper_model = type(data.model)(printed.A_hat, printed.B_hat, printed.D_hat)
    lines.append(f'xi: paper {relative_parameter_error(data.model.theta, paper_model.theta):.3%}'
                 f' (against the stated system), ours '
                 f'{relative_parameter_error(data.model.theta, result.model.theta):.3%} '
                 f'(seed {seed}); loss at ours {result.loss:.4g} <= loss at the true '
                 f'parameters {armax_loss(data.model, data.y, data.u):.4g}')
    lines.append('The printed D1[2,2] = +0.9205 has the sign opposite to the stated -0.9 '
                 '(NOTES.md).')
    return lines


def _format(array: np.ndarray) -> List[str]:
    array = np.atleast_2d(array)
    if np.iscomplexobj(array):
        return ['  '.join(f'{value.real:9.4f}{value.imag:+.4f}j' for value in row)
                for row in array]
    return ['  '.join(f'{value:9.4f}' for value in row) for row in array]


def print_table(title: str, rows: List[tuple], stream: TextIO = sys.stdout) -> None:
    """Print rows of (name, paper, ours, difference, relative) as a side-by-side table."""
    print(f'\n=== {title}', file=stream)
    for name, paper, ours, difference, relative in rows:
        measure = 'rel. error' if relative else 'max |paper - ours|'
        tail = '' if np.isnan(difference) else f'   ({measure} {difference:.2e})'
        print(f'\n{name}{tail}', file=stream)
        paper_lines = ['(not printed)'] if np.all(np.isnan(np.real(paper))) else _format(paper)
        ours_lines = _format(ours)
        width = max(len(line) for line in paper_lines + ['paper'])
        print(f'  {"paper":<{width}}   | ours', file=stream)
        for index in range(max(len(paper_lines), len(ours_lines))):
            left = paper_lines[index] if index < len(paper_lines) else ''
            right = ours_lines[index] if index < len(ours_lines) else ''
            print(f'  {left:<{width}}   | {right}', file=stream)


def main(args: Optional[List[str]] = None) -> int:
    """Print the Example 1 and Example 3 tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(args)
    print_table('Example 1: jet block observer (eq. 20-21)', example1_rows())
    print('\n=== Example 2: MIMO ARMAX maximum likelihood (Algorithm 2), N = 1000, 20 dB')
    print('\n'.join(example2_table()))
    print_table('Example 3: two-link robot feedback and feedforward (eq. 45, 48)',
                example3_rows())
    print('\nNote: eq. 45 read literally on the observer form does not place the block roots;'
          "\nmethod='controllable' does (see ../shared/paper/NOTES.md).")
    return 0


if __name__ == '__main__':
    sys.exit(main())
