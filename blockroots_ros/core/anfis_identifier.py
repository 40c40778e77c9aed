"""ANFIS beside the recursive ML identifier: it learns what the linear ARMAX misses.

The design (Section 3.3 leaves it open): one ANFIS per output learns online the
residual of the linear one-step prediction, ``r(k) = y(k) - y_hat_lin(k | k-1)``,
from the recent ``z(k) = [y(k-1), u(k-1)]``. Its prediction ``c(k) = N(z(k))``
is taken out of the measurement before the linear machinery sees it: the
identifier's RML update and the observer both use ``y(k) - c(k)``, so the
nonlinear part neither biases theta nor the state estimate. The ANFIS models
start learning once the identifier has made its warm start, with membership
functions spread over the range of ``z`` seen until then.
"""

from typing import List, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .anfis import Anfis
from .armax import ArmaxModel
from .recursive_armax import RecursiveArmax
from .validation import (as_real_array, check_bool, check_instance, check_integer, check_number,
                         is_positive_finite)

__all__ = ['AnfisArmax']


class AnfisArmax:
    """A :class:`RecursiveArmax` with an optional ANFIS correction of the measurement.

    Parameters
    ----------
    estimator : RecursiveArmax
    enabled : bool
        Use and train the ANFIS correction (may change at run time).
    n_mfs : int
        Membership functions per input.
    step_size : float
        Premise gradient step of :meth:`Anfis.partial_fit`.
    """

    def __init__(self, estimator: RecursiveArmax, enabled: bool = False, n_mfs: int = 2,
                 step_size: float = 1e-3):
        self.estimator = check_instance('estimator', estimator, RecursiveArmax)
        self.n_mfs = check_integer('n_mfs', n_mfs, 'a positive integer', 1)
        self.step_size = check_number('step_size', step_size, 'a positive number',
                                      is_positive_finite)
        self.enabled = enabled
        self.reset()

    @property
    def enabled(self) -> bool:
        """Whether the ANFIS correction is used and trained; may change at run time."""
        return self._enabled

    @enabled.setter
    def enabled(self, value: bool) -> None:
        self._enabled = check_bool('enabled', value)

    def reset(self) -> None:
        """Forget the ANFIS models and the history (the estimator is reset separately)."""
        p = self.estimator.p
        self.models: Optional[List[Anfis]] = None
        self._buffer: List[NDArray] = []
        self._y_previous = np.zeros(p)
        self.correction = np.zeros(p)

    @property
    def ready(self) -> bool:
        """Whether the ANFIS models are initialised and in use."""
        return self.enabled and self.models is not None

    def _start(self) -> None:
        data = np.array(self._buffer)
        inputs = self.estimator.p + self.estimator.m
        self.models = [Anfis(inputs, self.n_mfs, 'gbell') for _ in range(self.estimator.p)]
        for model in self.models:
            model.initialise(data)
        self._buffer = []

    def update(self, y: ArrayLike, u_prev: ArrayLike) -> ArmaxModel:
        """``y(k)``, ``u(k-1)``: correct, update the estimator, train the ANFIS models.

        Parameters
        ----------
        y : (p,) array_like
            ``y(k)``; NaN or Inf marks a lost sample.
        u_prev : (m,) array_like
            ``u(k-1)``.

        Returns
        -------
        ArmaxModel
            The estimate after ``y(k)``.
        """
        output = as_real_array('y', y, (self.estimator.p,), finite=False)
        control = as_real_array('u_prev', u_prev, (self.estimator.m,), finite=False)
        z = np.concatenate([self._y_previous, control])
        finite = bool(np.all(np.isfinite(output)) and np.all(np.isfinite(z)))
        correction = np.zeros(self.estimator.p)
        if self.ready and finite:
            correction = np.array([model.predict(z[None, :])[0] for model in self.models])
        model = self.estimator.update(output - correction, control)
        if self.enabled and finite:
            if self.models is None:
                self._buffer.append(z)
                if self.estimator.warm_started or self.estimator.warmup == 0:
                    self._start()
            else:
                residual = self.estimator.last_prediction_error + correction
                for index, anfis in enumerate(self.models):
                    anfis.partial_fit(z, residual[index], step_size=self.step_size)
        if finite:
            self._y_previous = output
        self.correction = correction
        return model
