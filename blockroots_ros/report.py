"""Offline report of a logged run: ``python -m blockroots_ros.report RUN.mcap --out DIR``.

Reads an MCAP file written by ``mcap_logger`` and writes ``DIR/report.png`` and
``DIR/summary.json`` with the same figures as the demo. ``--refit`` also
re-identifies the plant from the logged ``u``/``y`` with the batch ML fit.
"""

import argparse
import os
import sys
from typing import List, Optional

import numpy as np

from .mcap_io import McapFileError, read_messages

__all__ = ['record_from_mcap', 'main']


def record_from_mcap(path: str, sample_time: float = 0.05, order: int = 2,
                     desired_poles: Optional[np.ndarray] = None):
    """``(record, monitor)`` rebuilt from a logged run (topics matched by their last name)."""
    from .demo import LoopMonitor
    from .nodes.common import stamp_step

    messages = list(read_messages(path))
    loop = [item for item in messages if item.topic.rsplit('/', 1)[-1] in
            ('y', 'u', 'r', 'parameters', 'gains', 'true_parameters')]
    if not loop:
        raise McapFileError(f'{path} holds none of the loop topics (y, u, r, parameters, gains)')
    steps = 1 + max(stamp_step(item.message.header.stamp, sample_time) or 0 for item in loop
                    if item.topic.endswith('/y') or item.topic == 'y')
    first_y = next(item.message for item in loop if item.topic.rsplit('/', 1)[-1] == 'y')
    first_u = next((item.message for item in loop if item.topic.rsplit('/', 1)[-1] == 'u'),
                   None)
    outputs = len(first_y.position)
    inputs = len(first_u.effort) if first_u is not None else outputs
    monitor = LoopMonitor(None, steps, sample_time, outputs, inputs, order, progress=False)
    for item in loop:
        monitor.callbacks[item.topic.rsplit('/', 1)[-1]](item.message)
    record = monitor.record()
    if desired_poles is not None:
        record.desired_poles = desired_poles
    return record, monitor


def main(args: Optional[List[str]] = None) -> int:
    """Command-line entry point."""
    from .config import config_path, desired_roots, load_parameters
    from .core.simulation import summarize
    from .plots import write_run

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('mcap')
    parser.add_argument('--out', required=True)
    parser.add_argument('--params-file', default=None, help="the run's parameter file "
                        '(for the desired poles; default config/two_link_robot.yaml)')
    parser.add_argument('--refit', action='store_true',
                        help='also fit the ARMAX model to the logged u/y by batch ML')
    options = parser.parse_args(args)
    parameters = load_parameters(options.params_file or config_path('two_link_robot'))
    order = int(parameters['order'])
    try:
        desired = desired_roots(parameters, 2, order).eigenvalues
        record, monitor = record_from_mcap(options.mcap, 0.05, order, desired)
    except McapFileError as error:
        print(f'error: {error}', file=sys.stderr)
        return 1
    extra = {'source': os.path.abspath(options.mcap), 'message_counts': monitor.counts}
    if options.refit:
        from .core import fit_armax, relative_parameter_error
        valid = np.all(np.isfinite(record.y), axis=1) & np.all(np.isfinite(record.u), axis=1)
        fit = fit_armax(record.y[valid], record.u[valid], order)
        truth = monitor.true_theta(record.y.shape[0] - 1)
        extra['refit'] = {'loss': fit.loss, 'converged': fit.converged,
                          'xi': None if truth is None else relative_parameter_error(
                              truth, fit.model.theta)}
    summary = summarize(record, extra)
    write_run(record, summary, options.out, f'report of {options.mcap}')
    print(f'wrote {options.out}/summary.json and report.png ({record.y.shape[0]} steps)')
    if options.refit:
        print(f'refit: {extra["refit"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
