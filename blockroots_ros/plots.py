"""The run report figure (matplotlib, Agg): outputs, inputs, xi(k) and poles."""

import argparse
import json
import os
from typing import TYPE_CHECKING, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .core.simulation import SimulationRecord

__all__ = ['report_figure', 'write_run', 'make_out_folder', 'json_ready']


def make_out_folder(parser: argparse.ArgumentParser, out: str) -> None:
    """Create ``out`` for a command's files before its work, or end it with a usage error.

    Called before a run or a long read, so that a folder that cannot be made costs
    nothing: ``parser.error`` names the folder and why (exit status 2).
    """
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as error:
        parser.error(f'--out {out}: cannot create the folder: {error.strerror}')
    if not os.access(out, os.W_OK):
        parser.error(f'--out {out}: the folder is not writable')


def report_figure(time: ArrayLike, y: ArrayLike, r: ArrayLike, u: ArrayLike, xi: ArrayLike,
                  pole_time: ArrayLike, achieved: ArrayLike, desired: ArrayLike, path: str,
                  title: str = '', closed_at: Optional[float] = None,
                  switches: Sequence[float] = ()) -> None:
    """Write ``report.png``: four panels (outputs and references, inputs, xi, poles).

    Parameters
    ----------
    time : (N,) ndarray
        Seconds.
    y, r : (N, p) ndarray
    u : (N, m) ndarray
    xi : (N,) ndarray
    pole_time : (M,) ndarray
    achieved : (M, n) complex ndarray
        Placed closed-loop poles of the true plant over time.
    desired : (n,) complex ndarray
    path : str
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 2, figsize=(13, 8.5))
    top_left, top_right = axes[0]
    bottom_left, bottom_right = axes[1]
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for index in range(y.shape[1]):
        colour = colours[index % len(colours)]
        top_left.plot(time, y[:, index], color=colour, lw=0.8, label=f'y{index + 1}')
        top_left.plot(time, r[:, index], color=colour, lw=1.2, ls='--', label=f'r{index + 1}')
    top_left.set_title('outputs and references')
    top_left.set_xlabel('t [s]')
    top_left.legend(loc='upper right', fontsize=8, ncol=2)
    for index in range(u.shape[1]):
        top_right.plot(time, u[:, index], lw=0.7, label=f'u{index + 1}')
    top_right.set_title('inputs')
    top_right.set_xlabel('t [s]')
    top_right.legend(loc='upper right', fontsize=8)
    bottom_left.semilogy(time, np.maximum(xi, 1e-12), lw=1.0)
    bottom_left.axhline(0.01, color='grey', ls=':', lw=1, label='1 %')
    bottom_left.set_title(r'parameter error $\xi(k) = |\theta - \hat\theta|^2 / |\theta|^2$')
    bottom_left.set_xlabel('t [s]')
    bottom_left.legend(fontsize=8)
    finite = np.isfinite(achieved)
    bottom_right.scatter(np.real(achieved[finite]), np.imag(achieved[finite]),
                         c=np.repeat(pole_time, achieved.shape[1]).reshape(achieved.shape)[finite],
                         s=6, cmap='viridis', label='achieved (colour = time)')
    bottom_right.scatter(np.real(desired), np.imag(desired), marker='x', s=80, color='red',
                         label='desired')
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
    bottom_right.plot(circle.real, circle.imag, color='grey', lw=0.6)
    bottom_right.set_xlim(-1.3, 1.3)
    bottom_right.set_ylim(-1.3, 1.3)
    bottom_right.set_aspect('equal')
    bottom_right.set_title('closed-loop poles of the true plant with the current gains')
    bottom_right.legend(fontsize=8, loc='lower left')
    for axis in (top_left, top_right, bottom_left):
        if closed_at is not None:
            axis.axvline(closed_at, color='green', lw=0.8, ls='--')
        for moment in switches:
            axis.axvline(moment, color='red', lw=0.8, ls=':')
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def json_ready(value: object) -> object:
    """``value`` with every NaN or infinite float (also in lists and dicts) as ``None``.

    JSON has no NaN or Infinity; :func:`json.dump` would write them anyway, and most
    readers refuse such a file.
    """
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {key: json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    return value


def write_run(record: 'SimulationRecord', summary: dict, out: str, title: str) -> None:
    """Write ``out/summary.json`` and ``out/report.png`` for a :class:`SimulationRecord`.

    The summary is strict JSON: a value that is not finite is written as ``null``.
    """
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'summary.json'), 'w', encoding='utf-8') as stream:
        json.dump(json_ready(summary), stream, indent=2, allow_nan=False)
    dt = record.dt
    report_figure(np.arange(record.y.shape[0]) * dt, record.y, record.r, record.u, record.xi,
                  record.pole_steps * dt, record.achieved_poles, record.desired_poles,
                  os.path.join(out, 'report.png'), title=title,
                  closed_at=None if record.closed_at is None else record.closed_at * dt,
                  switches=[step * dt for step in record.switch_steps])
