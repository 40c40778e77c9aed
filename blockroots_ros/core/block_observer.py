"""The adaptive block observer (eq. 39-40): the Kalman gain is ``L_o = D_hat - A_hat``."""

from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, InnovationsForm
from .exceptions import ShapeError, StepOrderError
from .validation import as_real_array, check_integer

__all__ = ['AdaptiveBlockObserver']


class AdaptiveBlockObserver:
    """Adaptive block observer (eq. 39-40) in block observable coordinates.

    ``e_bar(k) = y(k) - C_o x_bar(k)`` and
    ``x_bar(k+1) = A_o x_bar(k) + B_o u(k) + L_o e_bar(k)`` with the current
    estimates and ``L_o = D_hat - A_hat``, so no Riccati equation is solved:
    for a model whose ``D`` is stable, ``L_o`` is the steady-state Kalman gain
    of its innovations form (eq. 39), and with a fixed model the innovations are
    the model's one-step prediction errors (Algorithm 2, step 1).

    Each sample is :meth:`correct` with ``y(k)`` and the model for step ``k``,
    then :meth:`predict` with the applied ``u(k)``.

    Parameters
    ----------
    outputs : int
        ``p``.
    order : int
        ``l``; the state has ``n = l p`` entries.

    Attributes
    ----------
    x : (n,) ndarray
        ``x_bar(k)`` before :meth:`correct`, ``x_bar(k+1)`` after :meth:`predict`.
    innovation : (p,) ndarray
        The last ``e_bar(k)``; zero for a lost sample.
    missing_samples : int
        The samples whose ``y`` held NaN or Inf.
    """

    def __init__(self, outputs: int, order: int):
        self.p = check_integer('outputs', outputs, 'a positive integer', 1)
        self.order = check_integer('order', order, 'a positive integer', 1)
        self.n = self.p * self.order
        self.reset()

    def reset(self) -> None:
        """Zero state, no pending correction."""
        self.x = np.zeros(self.n)
        self.innovation = np.zeros(self.p)
        self.missing_samples = 0
        self._form: Optional[InnovationsForm] = None
        self._corrected = False

    def correct(self, y: ArrayLike, model: ArmaxModel) -> NDArray[np.float64]:
        """Take ``y(k)`` and the model for step ``k``; return ``x_bar(k)``.

        Parameters
        ----------
        y : (p,) array_like
            ``y(k)``. One holding NaN or Inf counts as a lost sample: the innovation
            is set to zero, so :meth:`predict` runs the model open loop.
        model : ArmaxModel
            The estimate for step ``k``, with ``p`` outputs and order ``l``.

        Returns
        -------
        x_bar : (n,) ndarray
            The state the controller acts on.

        Raises
        ------
        ShapeError
            If ``y`` or ``model`` do not have the observer's sizes.
        """
        output = as_real_array('y', y, (self.p,), finite=False)
        if (model.outputs, model.order) != (self.p, self.order):
            raise ShapeError(f'the model must have p = {self.p}, l = {self.order}, got '
                             f'p = {model.outputs}, l = {model.order}')
        self._form = model.innovations_form()  # eq. 39: L_o = D - A
        if np.all(np.isfinite(output)):
            self.innovation = output - self.x[-self.p:]  # eq. 40: e_bar = y - C_o x_bar
        else:
            self.missing_samples += 1
            self.innovation = np.zeros(self.p)
        self._corrected = True
        return self.x.copy()

    @property
    def form(self) -> Optional[InnovationsForm]:
        """The innovations form used by the last :meth:`correct`."""
        return self._form

    def predict(self, u: ArrayLike) -> NDArray[np.float64]:
        """Take the applied ``u(k)``; return ``x_bar(k+1)`` (eq. 40).

        Parameters
        ----------
        u : (m,) array_like
            ``u(k)``, finite, with the model's ``m`` entries.

        Raises
        ------
        StepOrderError
            If no :meth:`correct` came since the last :meth:`predict` (or the reset).
        """
        if not self._corrected:  # also before the first correct(): no form yet
            raise StepOrderError('predict() needs a correct() with y(k) first')
        form = self._form
        control = as_real_array('u', u, (form.B_o.shape[1],))
        # eq. 40: x_bar(k+1) = A_o x_bar(k) + B_o u(k) + L_o e_bar(k)
        self.x = form.A_o @ self.x + form.B_o @ control + form.L_o @ self.innovation
        self._corrected = False
        return self.x.copy()
