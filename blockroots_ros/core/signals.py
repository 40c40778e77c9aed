"""Excitation and noise: PRBS inputs and noise scaled to a signal-to-noise ratio."""

from typing import Callable, Optional

import numpy as np
from numpy.typing import NDArray

from .validation import as_real_array, check_integer, check_number, check_snr

__all__ = ['prbs', 'impulse_response_energy', 'noise_scale_for_snr']

# Feedback taps of maximum-length linear feedback shift registers (Fibonacci form).
_LFSR_TAPS = {
    5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5), 10: (10, 7), 11: (11, 9),
    12: (12, 11, 10, 4), 13: (13, 12, 11, 8), 14: (14, 13, 12, 2), 15: (15, 14),
    16: (16, 15, 13, 4), 17: (17, 14), 18: (18, 11), 19: (19, 18, 17, 14), 20: (20, 17),
}


def prbs(samples: int, channels: int = 1, rng: Optional[np.random.Generator] = None,
         amplitude: float = 1.0) -> NDArray[np.float64]:
    """Pseudo-random binary sequence from a maximum-length shift register.

    Each channel takes the same m-sequence shifted by ``L / channels``
    samples, so the channels are nearly uncorrelated. ``rng`` picks the
    register's initial state, making the sequence seeded and reproducible.

    Parameters
    ----------
    samples : int
    channels : int
    rng : numpy.random.Generator, optional
    amplitude : float
        The sequence takes the values ``+amplitude`` and ``-amplitude``.

    Returns
    -------
    u : (samples, channels) ndarray
    """
    samples = check_integer('samples', samples, 'a positive integer', 1)
    channels = check_integer('channels', channels, 'a positive integer', 1)
    amplitude = check_number('amplitude', amplitude, 'a finite number', np.isfinite)
    generator = np.random.default_rng() if rng is None else rng
    register_order = next(order for order in sorted(_LFSR_TAPS)
                          if 2 ** order - 1 >= samples * channels or order == 20)
    period = 2 ** register_order - 1
    state = generator.integers(0, 2, size=register_order).astype(np.uint8)
    if not state.any():
        state[0] = 1
    taps = np.array(_LFSR_TAPS[register_order]) - 1
    bits = np.empty(period, dtype=np.uint8)
    for index in range(period):
        bits[index] = state[-1]
        feedback = np.bitwise_xor.reduce(state[taps])
        state[1:] = state[:-1]
        state[0] = feedback
    shift = period // channels
    columns = [np.roll(bits, -channel * shift)[np.arange(samples) % period]
               for channel in range(channels)]
    return amplitude * (2.0 * np.column_stack(columns) - 1.0)


def impulse_response_energy(simulate: Callable[[NDArray], NDArray], inputs: int, outputs: int,
                            horizon: int = 2000) -> NDArray[np.float64]:
    """``E[i, j] = sum_k h_ij(k)^2`` for a linear system given by ``simulate(u)``.

    This is the output variance of channel ``i`` when input ``j`` is unit
    white noise.

    Parameters
    ----------
    simulate : callable
        Maps an ``(horizon, inputs)`` array to an ``(horizon, outputs)`` array,
        from zero initial conditions.
    inputs, outputs : int
    horizon : int
        Samples of each impulse response summed.

    Returns
    -------
    (outputs, inputs) ndarray
    """
    energy = np.zeros((outputs, inputs))
    for channel in range(inputs):
        impulse = np.zeros((horizon, inputs))
        impulse[0, channel] = 1.0
        response = simulate(impulse)
        energy[:, channel] = np.sum(response ** 2, axis=0)
    return energy


def noise_scale_for_snr(signal_variance: NDArray, noise_energy: NDArray,
                        snr_db: float) -> NDArray[np.float64]:
    """Per-channel noise standard deviations that give ``snr_db`` on every output.

    Solves ``sum_j noise_energy[i, j] sigma_j^2 = signal_variance[i] / 10^(snr/10)``
    for ``sigma^2 >= 0``; where an exact solution is negative it falls back to
    one common scale that meets the SNR on the worst output.

    Parameters
    ----------
    signal_variance : (p,) ndarray
        Variance of the noise-free outputs.
    noise_energy : (p, q) ndarray
        Output variance per unit noise variance of each of ``q`` noise channels.
    snr_db : float

    Returns
    -------
    sigma : (q,) ndarray
    """
    variance = as_real_array('signal_variance', signal_variance, (None,))
    energy = as_real_array('noise_energy', noise_energy, (variance.size, None))
    target = variance / 10.0 ** (check_snr(snr_db) / 10.0)
    if energy.shape[0] == energy.shape[1]:
        try:
            variances = np.linalg.solve(energy, target)
            if np.all(variances > 0):
                return np.sqrt(variances)
        except np.linalg.LinAlgError:
            pass
    common = np.min(target / energy.sum(axis=1))
    return np.full(energy.shape[1], np.sqrt(common))
