"""Offline report of a logged run: ``python -m blockroots_ros.report RUN.mcap --out DIR``.

Reads an MCAP file written by ``mcap_logger`` and writes ``DIR/report.png`` and
``DIR/summary.json`` with the same figures as the demo. ``--refit`` also
re-identifies the plant from the logged ``u``/``y`` with the batch ML fit.
"""

import argparse
import os
import sys
from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np

from .mcap_io import McapFileError, read_messages

if TYPE_CHECKING:
    from .core.simulation import SimulationRecord
    from .demo import LoopMonitor

__all__ = ['record_from_mcap', 'main']


def record_from_mcap(path: str, sample_time: float = 0.05, order: int = 2,
                     desired_poles: Optional[np.ndarray] = None,
                     plant_name: str = 'two_link_robot'
                     ) -> Tuple['SimulationRecord', 'LoopMonitor']:
    """``(record, monitor)`` rebuilt from a logged run (topics matched by their last name).

    ``sample_time`` is the run's ``T``: its ``y(k)`` are stamped ``k T``. A log whose
    stamps are not that raises :class:`McapFileError`, and so does one whose plant
    (the ``hardware_id`` of the plant's ``/diagnostics``, when they were recorded) is
    not ``plant_name``.
    """
    from .demo import LoopMonitor
    from .nodes.common import nanoseconds, stamp_step
    from .nodes.plant_simulator import loop_status_name

    messages = list(read_messages(path))
    loop = [item for item in messages if item.topic.rsplit('/', 1)[-1] in
            ('y', 'u', 'r', 'parameters', 'gains', 'true_parameters')]
    if not loop:
        raise McapFileError(f'{path} holds none of the loop topics (y, u, r, parameters, gains)')
    y_messages = [item.message for item in loop if item.topic.rsplit('/', 1)[-1] == 'y']
    if not y_messages:
        found = sorted({item.topic for item in loop})
        raise McapFileError(f'{path} holds no y messages, only {", ".join(found)}: a report '
                            'needs the outputs (was the logger started with y among its topics?)')
    y_stamps = [message.header.stamp for message in y_messages]
    y_steps = [stamp_step(stamp, sample_time) for stamp in y_stamps]
    if None in y_steps or (len(y_steps) > 1 and np.median(np.diff(sorted(y_steps))) != 1):
        spacing = np.diff(sorted(stamp.sec * 10 ** 9 + stamp.nanosec for stamp in y_stamps))
        found = f'{np.median(spacing) / 1e9:g} s apart' if spacing.size else 'one y'
        raise McapFileError(f'{path}: its y messages are stamped {found}, not at multiples of '
                            f'T = {sample_time:g} s ({nanoseconds(sample_time)} ns); pass the '
                            "run's parameter file (--params-file)")
    logged_plants = {status.hardware_id for item in messages
                     if item.topic.rsplit('/', 1)[-1] == 'diagnostics'
                     for status in item.message.status
                     if status.name.endswith(loop_status_name('plant_simulator'))}
    if logged_plants and plant_name not in logged_plants:
        raise McapFileError(f'{path} was recorded with the plant '
                            f'{", ".join(sorted(logged_plants))} (its /diagnostics), not '
                            f"{plant_name}; pass the run's parameter file (--params-file)")
    steps = 1 + max(y_steps)
    first_y = y_messages[0]
    first_u = next((item.message for item in loop if item.topic.rsplit('/', 1)[-1] == 'u'),
                   None)
    outputs = len(first_y.position)
    inputs = len(first_u.effort) if first_u is not None else outputs
    monitor = LoopMonitor(None, steps, sample_time, outputs, inputs, order, progress=False,
                          plant_name=plant_name)
    for item in loop:
        monitor.callbacks[item.topic.rsplit('/', 1)[-1]](item.message)
    record = monitor.record()
    if desired_poles is not None:
        record.desired_poles = desired_poles
    return record, monitor


def main(args: Optional[List[str]] = None) -> int:
    """Command-line entry point."""
    from .config import ConfigError, build_plant, config_path, desired_roots, load_parameters
    from .core.simulation import summarize
    from .plots import make_out_folder, write_run

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('mcap')
    parser.add_argument('--out', required=True)
    parser.add_argument('--params-file', default=None, help="the run's parameter file "
                        '(its plant, T and desired poles; default config/two_link_robot.yaml)')
    parser.add_argument('--refit', action='store_true',
                        help='also fit the ARMAX model to the logged u/y by batch ML')
    options = parser.parse_args(args)
    make_out_folder(parser, options.out)  # before reading the log
    try:
        parameters = load_parameters(options.params_file or config_path('two_link_robot'))
        order = int(parameters['order'])
        plant = build_plant(parameters)  # its T, m and name, as the nodes had them
        desired = desired_roots(parameters, plant.m, order).eigenvalues
        record, monitor = record_from_mcap(options.mcap, plant.dt, order, desired, plant.name)
    except (McapFileError, ConfigError) as error:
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
