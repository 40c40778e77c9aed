"""Simulated ARMAX identification data at a given signal-to-noise ratio (Example 2)."""

from typing import NamedTuple, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .exceptions import ParameterError
from .validation import check_instance
from .armax import ArmaxModel
from .paper_examples import example2_armax
from .polynomial_filter import inverse_polynomial_filter, polynomial_filter
from .signals import impulse_response_energy, noise_scale_for_snr, prbs

__all__ = ['ArmaxData', 'simulate_armax_snr', 'simulate_switched', 'example2_model',
           'example2_data']


class ArmaxData(NamedTuple):
    """Identification data and the model that made it.

    Attributes
    ----------
    y : (N, p) ndarray
    u : (N, m) ndarray
    e : (N, p) ndarray
        The innovations.
    model : ArmaxModel
        The true model; ``noise_cov`` is the covariance of ``e``.
    """

    y: NDArray[np.float64]
    u: NDArray[np.float64]
    e: NDArray[np.float64]
    model: ArmaxModel


def simulate_armax_snr(model: ArmaxModel, u: NDArray, snr_db: float,
                       rng: np.random.Generator) -> ArmaxData:
    """Simulate ``model`` with white innovations scaled to ``snr_db`` on every output.

    SNR (NOTES.md): per output, the variance of the noise-free output
    ``A^-1 B u`` is ``10^(snr/10)`` times the variance of ``A^-1 D e``.
    The innovations have a diagonal covariance chosen for that.

    Parameters
    ----------
    model : ArmaxModel
        ``A``, ``B`` and ``D``; its ``noise_cov`` is not used.
    u : (N, m) ndarray
        The input.
    snr_db : float
        Per output.
    rng : numpy.random.Generator
        Draws the innovations.

    Returns
    -------
    ArmaxData
        ``y``, ``u``, the innovations ``e`` and the model with the ``noise_cov``
        used.
    """
    check_instance('model', model, ArmaxModel)
    check_instance('rng', rng, np.random.Generator)
    clean = inverse_polynomial_filter(model.A, polynomial_filter(model.B, u, monic=False))
    energy = impulse_response_energy(
        lambda impulse: inverse_polynomial_filter(model.A, polynomial_filter(model.D, impulse)),
        model.outputs, model.outputs)
    sigma = noise_scale_for_snr(clean.var(axis=0), energy, snr_db)
    e = rng.standard_normal(clean.shape) * sigma
    true_model = ArmaxModel(model.A, model.B, model.D, noise_cov=np.diag(sigma ** 2),
                            dt=model.dt)
    return ArmaxData(true_model.simulate(u, e), u, e, true_model)


def example2_model() -> ArmaxModel:
    """Example 2's true ARMAX process (p = m = 2, l = 2)."""
    example = example2_armax()
    return ArmaxModel(example.A, example.B, example.D)


def example2_data(rng: np.random.Generator, samples: int = 1000, snr_db: float = 20.0,
                  model: Optional[ArmaxModel] = None) -> ArmaxData:
    """Example 2's experiment: ``samples`` of PRBS input at ``snr_db`` per output.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws the PRBS and the innovations.
    samples : int
    snr_db : float
        Per output (:func:`simulate_armax_snr`).
    model : ArmaxModel, optional
        Another process to drive the same way; Example 2's by default.

    Returns
    -------
    ArmaxData
    """
    check_instance('rng', rng, np.random.Generator)
    if model is not None:
        check_instance('model', model, ArmaxModel)
    process = example2_model() if model is None else model
    return simulate_armax_snr(process, prbs(samples, process.inputs, rng), snr_db, rng)


def simulate_switched(models: Sequence[ArmaxModel], switch_steps: Sequence[int], u: NDArray,
                      e: NDArray) -> NDArray[np.float64]:
    """Simulate a process whose ARMAX coefficients jump at given steps.

    ``models[0]`` runs until ``switch_steps[0]``, ``models[1]`` from there, and so
    on; the past ``y``, ``u`` and ``e`` carry over each switch, as in a plant
    whose parameters change while it runs.

    Parameters
    ----------
    models : sequence of ArmaxModel
        All of the same ``p``, ``m`` and ``l``.
    switch_steps : sequence of int
        ``len(models) - 1`` increasing steps.
    u : (N, m) ndarray
    e : (N, p) ndarray

    Returns
    -------
    y : (N, p) ndarray
    """
    if isinstance(models, (ArmaxModel, str)) or not isinstance(models, Sequence) or not models:
        raise ParameterError(f'models must be a non-empty sequence of ArmaxModel, got '
                             f'{type(models).__name__}')
    for index, model in enumerate(models):
        check_instance(f'models[{index}]', model, ArmaxModel)
    if not isinstance(switch_steps, Sequence):
        raise ParameterError(f'switch_steps must be a sequence of steps, got '
                             f'{type(switch_steps).__name__}')
    if len(switch_steps) != len(models) - 1 or list(switch_steps) != sorted(switch_steps):
        raise ParameterError('switch_steps must hold len(models) - 1 increasing steps')
    order = models[0].order
    samples = u.shape[0]
    y = np.zeros((samples, models[0].outputs))
    boundaries = list(switch_steps) + [samples]
    segment = 0
    for k in range(samples):
        while k >= boundaries[segment]:
            segment += 1
        model = models[segment]
        value = e[k].copy()
        for lag in range(1, min(order, k) + 1):
            # eq. 38: y(k) = -sum A_i y(k-i) + sum B_i u(k-i) + e(k) + sum D_i e(k-i)
            value += (-model.A[lag - 1] @ y[k - lag] + model.B[lag - 1] @ u[k - lag]
                      + model.D[lag - 1] @ e[k - lag])
        y[k] = value
    return y
