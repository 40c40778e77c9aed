"""The adaptive block observer (eq. 39-40): the Kalman gain is ``L_o = D_hat - A_hat``."""

from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, InnovationsForm
from .exceptions import ShapeError

__all__ = ['AdaptiveBlockObserver']


class AdaptiveBlockObserver:
    """Adaptive block observer (eq. 39-40) in block observable coordinates.

    ``e_bar(k) = y(k) - C_o x_bar(k)`` and
    ``x_bar(k+1) = A_o x_bar(k) + B_o u(k) + L_o e_bar(k)`` with the current
    estimates and ``L_o = D_hat - A_hat``, so no Riccati equation is solved.

    Parameters
    ----------
    outputs : int
        ``p``.
    order : int
        ``l``; the state has ``n = l p`` entries.
    """

    def __init__(self, outputs: int, order: int):
        self.p, self.order = int(outputs), int(order)
        self.n = self.p * self.order
        self.reset()

    def reset(self) -> None:
        """Zero state, no pending correction."""
        self.x = np.zeros(self.n)
        self.innovation = np.zeros(self.p)
        self.missing_samples = 0
        self._form: Optional[InnovationsForm] = None

    def correct(self, y: ArrayLike, model: ArmaxModel) -> NDArray[np.float64]:
        """Take ``y(k)`` and the model for step ``k``; return ``x_bar(k)``.

        A ``y`` holding NaN counts as a lost sample: the innovation is set to zero.
        """
        output = np.asarray(y, dtype=np.float64).reshape(-1)
        if output.shape != (self.p,):
            raise ShapeError(f'y must have shape ({self.p},), got {output.shape}')
        if (model.outputs, model.order) != (self.p, self.order):
            raise ShapeError(f'the model must have p = {self.p}, l = {self.order}')
        self._form = model.innovations_form()  # L_o = D - A (eq. 39)
        if np.all(np.isfinite(output)):
            self.innovation = output - self.x[-self.p:]  # eq. 40: e_bar = y - C_o x_bar
        else:
            self.missing_samples += 1
            self.innovation = np.zeros(self.p)
        return self.x.copy()

    @property
    def form(self) -> Optional[InnovationsForm]:
        """The innovations form used by the last :meth:`correct`."""
        return self._form

    def predict(self, u: ArrayLike) -> NDArray[np.float64]:
        """Take the applied ``u(k)``; return ``x_bar(k+1)`` (eq. 40)."""
        if self._form is None:
            raise RuntimeError('predict() needs a correct() first')
        form = self._form
        self.x = form.A_o @ self.x + form.B_o @ np.asarray(u, dtype=np.float64) + \
            form.L_o @ self.innovation
        return self.x.copy()
