"""ANFIS: a first-order Takagi-Sugeno fuzzy system trained by Jang's hybrid rule (Jang, 1993).

Layer 1 holds membership functions per input (generalized bell or Gaussian),
layer 2 the rule firing strengths (products), layer 3 normalises them, layer
4 applies each rule's linear consequent and layer 5 sums. Learning is hybrid:
in the forward pass the consequents, which enter linearly, are the least-squares
solution (batch) or a recursive least-squares update (online); in the backward
pass the premise parameters take a gradient step ``-kappa g / |g|``, with the
step size ``kappa`` grown by 10 % after four decreases of the error in a row and
cut by 10 % after two up-down alternations in a row (Jang's heuristics).

No maintained Python package offers this hybrid rule with online RLS, so it is
written here in numpy.
"""

import itertools
from typing import List, NamedTuple, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import ParameterError, ShapeError, StepOrderError
from .validation import as_real_array, check_choice, check_integer, check_number, shape_text

__all__ = ['Anfis', 'FitHistory', 'mackey_glass', 'mackey_glass_dataset', 'ndei']


class FitHistory(NamedTuple):
    """Training record: RMSE per epoch (and on validation data), and the step sizes."""

    rmse: NDArray[np.float64]
    validation_rmse: Optional[NDArray[np.float64]]
    step_size: NDArray[np.float64]


def _gbell(x, a, b, c):
    t = (x - c) / a
    u = np.abs(t) ** (2 * b)
    value = 1.0 / (1.0 + u)
    with np.errstate(divide='ignore', invalid='ignore'):
        d_a = 2 * b * u / (a * (1 + u) ** 2)
        log_t = np.where(t != 0, np.log(np.abs(t) + (t == 0)), 0.0)
        d_b = -2 * log_t * u / (1 + u) ** 2
        d_c = np.where(x != c, 2 * b * u / ((x - c) * (1 + u) ** 2), 0.0)
    return value, np.stack([d_a, d_b, d_c], axis=-1)


def _gauss(x, c, sigma):
    value = np.exp(-((x - c) ** 2) / (2 * sigma ** 2))
    return value, np.stack([value * (x - c) / sigma ** 2,
                            value * (x - c) ** 2 / sigma ** 3], axis=-1)


class Anfis:
    """First-order Sugeno ANFIS.

    Parameters
    ----------
    n_inputs : int
    n_mfs : int
        Membership functions per input (grid rule base: ``n_mfs ** n_inputs`` rules).
    mf : {'gbell', 'gauss'}
    rules : sequence of sequences of int, optional
        A user rule base: each rule lists one membership index per input.
    forgetting : float
        RLS forgetting factor of :meth:`partial_fit`.
    """

    def __init__(self, n_inputs: int, n_mfs: int = 2, mf: str = 'gbell',
                 rules: Optional[Sequence[Sequence[int]]] = None, forgetting: float = 1.0):
        self.n_inputs = check_integer('n_inputs', n_inputs, 'a positive integer', 1)
        self.n_mfs = check_integer('n_mfs', n_mfs, 'a positive integer', 1)
        self.mf = check_choice('mf', mf, ('gbell', 'gauss'))
        grid = list(itertools.product(range(self.n_mfs), repeat=self.n_inputs))
        self.rules = np.array(grid if rules is None else rules, dtype=int)
        if self.rules.ndim != 2 or self.rules.shape[1] != self.n_inputs or np.any(
                self.rules < 0) or np.any(self.rules >= self.n_mfs):
            raise ParameterError(f'rules must be a list of {self.n_inputs} membership indices '
                                 f'in 0..{self.n_mfs - 1}')
        self.forgetting = check_number('forgetting', forgetting, 'a number in (0, 1]',
                                       lambda number: 0.0 < number <= 1.0)
        self.premise: Optional[NDArray] = None
        self.consequents: Optional[NDArray] = None
        self._rls: Optional[NDArray] = None

    # ---------------------------------------------------------------- setup
    def _check(self, X, y=None):
        inputs = as_real_array('X', X)
        if inputs.ndim == 1:
            inputs = inputs[None, :] if inputs.size == self.n_inputs else inputs[:, None]
        if inputs.ndim != 2 or inputs.shape[1] != self.n_inputs:
            raise ShapeError(f'X must have shape (N, {self.n_inputs}), got '
                             f'{shape_text(inputs.shape)}')
        if y is None:
            return inputs
        target = as_real_array('y', y).reshape(-1)
        if target.size != inputs.shape[0]:
            raise ShapeError(f'y must have {inputs.shape[0]} values, got {target.size}')
        return inputs, target

    def initialise(self, X: ArrayLike) -> None:
        """Spread the membership functions evenly over the range of ``X``.

        Parameters
        ----------
        X : (N, n_inputs) array_like
            Representative inputs.
        """
        inputs = self._check(X)
        low, high = inputs.min(axis=0), inputs.max(axis=0)
        span = np.where(high > low, high - low, 1.0)
        centres = np.linspace(0, 1, self.n_mfs)[None, :] * span[:, None] + low[:, None]
        width = span / (2 * max(self.n_mfs - 1, 1))
        if self.mf == 'gbell':
            self.premise = np.stack([np.repeat(width[:, None], self.n_mfs, 1),
                                     np.full((self.n_inputs, self.n_mfs), 2.0), centres], -1)
        else:
            sigma = width / np.sqrt(2 * np.log(2))  # half height at the neighbouring centre
            self.premise = np.stack([centres, np.repeat(sigma[:, None], self.n_mfs, 1)], -1)
        self.consequents = np.zeros((len(self.rules), self.n_inputs + 1))
        self._rls = None

    # ---------------------------------------------------------------- forward
    def _memberships(self, inputs):
        x = inputs[:, :, None]
        if self.mf == 'gbell':
            a, b, c = (self.premise[..., i][None] for i in range(3))
            return _gbell(x, a, b, c)
        c, sigma = (self.premise[..., i][None] for i in range(2))
        return _gauss(x, c, sigma)

    def _layers(self, inputs):
        membership, derivative = self._memberships(inputs)  # (N, d, M), (N, d, M, k)
        chosen = membership[:, np.arange(self.n_inputs)[None, :], self.rules]  # (N, R, d)
        strength = np.prod(chosen, axis=2)  # layer 2
        total = strength.sum(axis=1, keepdims=True) + 1e-300
        normalised = strength / total  # layer 3
        regressor = np.concatenate([inputs, np.ones((inputs.shape[0], 1))], axis=1)
        return membership, derivative, chosen, strength, total, normalised, regressor

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Outputs for ``X`` of shape (N, n_inputs).

        Parameters
        ----------
        X : (N, n_inputs) array_like

        Returns
        -------
        (N,) ndarray

        Raises
        ------
        StepOrderError
            Before :meth:`fit` or :meth:`initialise`.
        """
        if self.premise is None:
            raise StepOrderError('the model has not been fitted')
        inputs = self._check(X)
        *_, normalised, regressor = self._layers(inputs)
        rule_outputs = regressor @ self.consequents.T  # layer 4
        return np.sum(normalised * rule_outputs, axis=1)  # layer 5

    # ---------------------------------------------------------------- learning
    def _least_squares(self, normalised, regressor, target):
        design = (normalised[:, :, None] * regressor[:, None, :]).reshape(target.size, -1)
        solution, *_ = np.linalg.lstsq(design, target, rcond=None)
        self.consequents = solution.reshape(len(self.rules), self.n_inputs + 1)

    def _premise_gradient(self, inputs, target):
        membership, derivative, chosen, strength, total, normalised, regressor = \
            self._layers(inputs)
        rule_outputs = regressor @ self.consequents.T
        output = np.sum(normalised * rule_outputs, axis=1)
        error = output - target  # dE/df for E = 1/2 sum e^2
        d_strength = error[:, None] * (rule_outputs - output[:, None]) / total  # dE/dw_r
        gradient = np.zeros_like(self.premise)
        for i in range(self.n_inputs):
            for j in range(self.n_mfs):
                uses = self.rules[:, i] == j
                if not np.any(uses):
                    continue
                mu = membership[:, i, j]
                safe = np.where(mu > 1e-300, mu, 1e-300)
                d_mu = np.sum(d_strength[:, uses] * strength[:, uses], axis=1) / safe
                gradient[i, j] = np.sum(d_mu[:, None] * derivative[:, i, j, :], axis=0)
        return gradient, np.sqrt(np.mean(error ** 2))

    def fit(self, X: ArrayLike, y: ArrayLike, epochs: int = 100, step_size: float = 0.01,
            validation: Optional[tuple] = None, adapt_step: bool = True) -> FitHistory:
        """Hybrid batch learning (least squares forward, gradient descent backward).

        The parameters of the epoch with the lowest training RMSE are kept.

        Parameters
        ----------
        X : (N, n_inputs) array_like
        y : (N,) array_like
        epochs : int
        step_size : float
            The initial length of the premise step (normalised gradient).
        validation : (X_val, y_val), optional
            Data whose RMSE is recorded each epoch (not used for the fit).
        adapt_step : bool
            Grow the step by 10 % after four decreases of the RMSE in a row and shrink
            it by 10 % after two up-down alternations (Jang's rule).

        Returns
        -------
        FitHistory
            The training (and validation) RMSE per epoch and the step sizes.
        """
        inputs, target = self._check(X, y)
        if self.premise is None:
            self.initialise(inputs)
        kappa = float(step_size)
        errors, checks, steps = [], [], []
        best = (np.inf, None, None)
        for _ in range(int(epochs)):
            *_, normalised, regressor = self._layers(inputs)
            self._least_squares(normalised, regressor, target)
            gradient, rmse = self._premise_gradient(inputs, target)
            errors.append(rmse)
            steps.append(kappa)
            if validation is not None:
                checks.append(np.sqrt(np.mean((self.predict(validation[0]) -
                                               np.asarray(validation[1]).ravel()) ** 2)))
            if rmse < best[0]:
                best = (rmse, self.premise.copy(), self.consequents.copy())
            norm = np.sqrt(np.sum(gradient ** 2))
            if norm > 0:
                self.premise = self.premise - kappa * gradient / norm
                self._keep_valid()
            if adapt_step and len(errors) >= 5:
                recent = np.diff(errors[-5:])
                if np.all(recent < 0):
                    kappa *= 1.1  # four decreases in a row
                elif np.all(recent[:-1] * recent[1:] < 0):
                    kappa *= 0.9  # two up-down alternations in a row
        self.premise, self.consequents = best[1], best[2]
        return FitHistory(np.array(errors), np.array(checks) if validation is not None else None,
                          np.array(steps))

    def _keep_valid(self):
        if self.mf == 'gbell':
            self.premise[..., 0] = np.maximum(np.abs(self.premise[..., 0]), 1e-6)
            self.premise[..., 1] = np.maximum(self.premise[..., 1], 0.05)
        else:
            self.premise[..., 1] = np.maximum(np.abs(self.premise[..., 1]), 1e-6)

    def partial_fit(self, x: ArrayLike, y: float, step_size: float = 1e-3) -> float:
        """One online step: RLS on the consequents, a gradient step on the premise.

        The model must have been initialised (:meth:`initialise` or :meth:`fit`).

        Parameters
        ----------
        x : (n_inputs,) array_like
        y : float
            The target for ``x``.
        step_size : float
            The premise gradient step.

        Returns
        -------
        float
            The prediction error before the update.

        Raises
        ------
        StepOrderError
            Before :meth:`initialise` or :meth:`fit`.
        """
        if self.premise is None:
            raise StepOrderError('call initialise(X) with representative inputs first')
        inputs = self._check(np.asarray(x, dtype=float).reshape(1, -1))
        target = float(y)
        *_, normalised, regressor = self._layers(inputs)
        phi = (normalised[:, :, None] * regressor[:, None, :]).reshape(-1)
        theta = self.consequents.reshape(-1)
        if self._rls is None:
            self._rls = np.eye(phi.size) * 1e3
        error = target - float(phi @ theta)
        P_phi = self._rls @ phi
        gain = P_phi / (self.forgetting + phi @ P_phi)
        theta = theta + gain * error
        self._rls = (self._rls - np.outer(gain, P_phi)) / self.forgetting
        self.consequents = theta.reshape(self.consequents.shape)
        gradient, _ = self._premise_gradient(inputs, np.array([target]))
        norm = np.sqrt(np.sum(gradient ** 2))
        if norm > 0:
            self.premise = self.premise - step_size * gradient / norm
            self._keep_valid()
        return error


def mackey_glass(samples: int, tau: float = 17.0, dt: float = 0.1, x0: float = 1.2
                 ) -> NDArray[np.float64]:
    """``x(t)`` at ``t = 0, 1, 2, ...`` of ``dx/dt = 0.2 x(t-tau) / (1 + x(t-tau)^10) - 0.1 x``.

    Fourth-order Runge-Kutta with step ``dt``; ``x(t) = 0`` for ``t < 0``. The delayed
    value is held over each step.

    Parameters
    ----------
    samples : int
        How many unit-spaced values.
    tau : float
        The delay (17 gives the chaotic series of the ANFIS literature).
    dt : float
        The integration step; ``1 / dt`` steps per sample.
    x0 : float
        ``x(0)``.

    Returns
    -------
    (samples,) ndarray
    """
    per_unit = int(round(1 / dt))
    delay = int(round(tau / dt))
    total = samples * per_unit + 1
    x = np.zeros(total)
    x[0] = x0
    for k in range(total - 1):
        delayed = x[k - delay] if k >= delay else 0.0
        drive = 0.2 * delayed / (1 + delayed ** 10)

        def f(value, drive=drive):
            return drive - 0.1 * value

        k1 = f(x[k])
        k2 = f(x[k] + 0.5 * dt * k1)
        k3 = f(x[k] + 0.5 * dt * k2)
        k4 = f(x[k] + dt * k3)
        x[k + 1] = x[k] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[::per_unit][:samples]


def ndei(target: ArrayLike, prediction: ArrayLike) -> float:
    """Non-dimensional error index: RMSE divided by the standard deviation of the target.

    Parameters
    ----------
    target, prediction : (N,) array_like

    Returns
    -------
    float
    """
    truth = np.asarray(target, dtype=float).ravel()
    return float(np.sqrt(np.mean((truth - np.asarray(prediction).ravel()) ** 2)) / truth.std())


def mackey_glass_dataset() -> List[NDArray]:
    """Jang's set: inputs x(t-18), x(t-12), x(t-6), x(t), output x(t+6), t = 118 .. 1117."""
    series = mackey_glass(1200)
    t = np.arange(118, 1118)
    X = np.column_stack([series[t - 18], series[t - 12], series[t - 6], series[t]])
    y = series[t + 6]
    return [X[:500], y[:500], X[500:], y[500:]]
