"""Recursive MIMO ARMAX estimation: recursive ML (RPEM) and RELS, for online use.

Both update ``theta`` (eq. 42's order) one sample at a time,

``eps(k) = y(k) - Phi(k) theta(k-1)``,
``K(k) = P psi^T (lambda Lambda + psi P psi^T)^-1``,
``theta(k) = theta(k-1) + K eps``, ``P = (P - K psi P) / lambda``,

with ``Phi(k) = I_p kron [-y^T(k-1) .. -y^T(k-l), u^T(k-1) .., e^T(k-1) ..]``
(eq. 42) built from a-posteriori residuals ``e``. RELS uses ``psi = Phi``;
the recursive maximum-likelihood (recursive prediction-error, Ljung and
Soderstrom) method uses the gradient ``psi = D(q^-1)^-1 Phi``, filtered with
the current ``D``, and ``Lambda`` the running innovation covariance. An update
that would make ``D`` non-minimum-phase is halved until it does not.

Started from zero, the recursion can crawl for thousands of samples when ``D``
has roots near the unit circle (Example 2's reach 0.91). ``warmup`` gives it
the off-line start that Ljung and Soderstrom recommend: after ``warmup``
samples the state is replaced once by the batch ML fit of those samples
(``theta``, ``P`` = its covariance, ``Lambda`` = its residual covariance) and
the recursion continues from there. A change detector (``change_threshold``)
restarts it when the plant jumps; ``A`` and ``B`` are then re-fitted by least
squares on the samples since the change until a new warm start takes over;
:meth:`RecursiveArmax.request_restart` does the same on a caller's word, e.g.
an operator's after a change of the plant that they know of.
With a ``fit_executor`` the warm-start fit runs there, off the caller's
thread, and the samples that come meanwhile are replayed from it once it is
in, so the estimates are the same as with the fit in line, only later.
"""

import concurrent.futures
import copy
import warnings
from typing import Any, Callable, Dict, List, Literal, NamedTuple, Optional, Tuple

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel, check_model_dimensions, theta_size
from .armax_fit import _jacobian, _split
from .armax_warm_start import (BATCH_CHECK_LEVEL, check_fit, check_rejects, check_statistic,
                               default_warmup, judge_warm_start, warm_start_fit, with_d_inside)
from .exceptions import DivergedError, FalseAlarmWarning, ParameterError
from .plant_change import (ChangeDetector, check_change_threshold, false_alarm_warning,
                           refit_after_change)
from .polynomial_filter import spectral_radius
from .validation import (as_real_array, check_choice, check_integer, check_number,
                         check_sample_time, is_integer, is_positive_finite)

__all__ = ['BATCH_CHECK_LEVEL', 'RecursiveArmax']

_MINIMUM_PHASE_RADIUS = 0.995
#: A warm start put off for more data is taken at the latest at this many times warmup.
_WARMUP_TRIES = 10


class RecursiveArmax:
    """Online ARMAX estimator with ``update(y, u_prev)``.

    Parameters
    ----------
    p, m : int
        Outputs and inputs.
    order : int
        ``l``.
    method : {'rml', 'rels'}
        Recursive maximum likelihood (filtered regressor) or recursive
        extended least squares (plain regressor).
    forgetting : float
        Forgetting factor ``lambda`` in (0, 1]; with ``forgetting_rate`` it is
        the initial ``lambda(0)``.
    forgetting_rate : float, optional
        ``lambda0`` of the schedule ``lambda(k) = lambda0 lambda(k-1) + (1 - lambda0)``,
        which lets ``lambda`` grow from ``lambda(0)`` towards 1.
    initial_covariance : float
        ``P(0) = initial_covariance * I``.
    initial : ArmaxModel, optional
        ``theta(0)``; zeros by default.
    warmup : int, optional
        If positive, after this many samples re-initialise once from the
        batch ML fit (:func:`fit_armax`, eight random restarts) of the samples
        seen so far, which takes a batch fit's time (tens of ms). A fit is put
        off, and tried again after ``warmup`` more samples up to ten times the
        warm-up length, if the samples are too few, if its ``D`` has a root of
        modulus 0.98 or more, or if it has not converged and its own error bars
        ``trace(covariance) / |theta|^2`` exceed 1 % (a fit within them is
        creeping along a flat valley of the likelihood and is taken). While a
        fit is put off for its ``D`` alone, the recursion goes on from it with
        the roots of ``D`` scaled into 0.97 (``provisional``; not after a
        restart, where the re-fits carry the estimate), and ``warm_started``
        stays false, so a self-tuner keeps its loop open. The rules and the
        figures behind them are in the README's *Warm start*
        (:mod:`~blockroots_ros.core.armax_warm_start` has the fits). ``None``
        (default) picks ``20 d / p`` samples (240 for Example 2), at least
        what :func:`fit_armax` needs; ``0`` disables the warm start.
    dt : float
        Sample time passed to the returned models.
    change_threshold : float, optional
        Detect a change of the plant: once warm-started, the mean over the last
        ``change_window`` samples of the normalised prediction error
        ``e' Lambda^-1 e`` (``p`` on average while the model fits) above this
        restarts the estimator from its current estimate, with ``P =
        restart_covariance I``, a new innovation covariance, the re-fits of
        ``refit_samples`` and a new warm start on the samples after the change.
        It must exceed ``p`` (see :func:`check_change_threshold`); the robot's,
        the jet's and the tank's configs use 8. A threshold that a model which
        fits passes with a chi-square probability above ``FALSE_ALARM_LEVEL``
        (1e-6) per window draws a :class:`FalseAlarmWarning` naming a better one
        (:func:`false_alarm_probability`; 8 does with five outputs or more).
        ``None`` (default) never restarts.
    change_window : int
        Samples in that mean.
    restart_covariance : float
        ``P`` after a restart.
    refit_samples : int, optional
        After a restart, re-fit ``A`` and ``B`` by least squares on the samples
        since the change once there are this many, and again every
        ``ceil(refit_samples / 2)`` samples after that, until the new warm start
        takes over (:func:`refit_after_change`): the recursion from ``P =
        restart_covariance I`` has far to travel when the change moves
        ``theta`` a lot, and a loop on an unstable plant cannot wait for it.
        The fit treats the model as ARX on those samples and keeps the Kalman
        gain ``L_o = D - A`` (eq. 39) of the estimate before the change, so
        ``D = A_new + L_o``; if that ``D`` is not minimum phase, ``D`` is kept.
        ``P`` becomes the fit's covariance for ``A`` and ``B``. ``None``
        (default) picks ``2.5 l (p + m)`` samples, 20 for the robot; ``0``
        turns the re-fit off. docs/known_limits.md, *Plant jumps*, has the
        figures for the schedule.
    fit_executor : concurrent.futures.Executor, optional
        Run the warm-start fits there (they take up to seconds, which a
        real-time loop cannot wait for). Until a fit is in, the recursion goes
        on from the samples as if there were no warm start (``warm_started``
        stays false); the first update after it is done puts the state back to
        where the fit began, takes the fit as it would have in line and replays
        the samples since, so the estimates from then on are the ones of the fit
        in line. A setting changed meanwhile (``method``, ``forgetting``, ...)
        holds from the fit's sample on. ``None`` (default) fits in line. The
        batch checks run there too.
    batch_checks : int
        After the warm start, check the estimate this many times against the
        batch ML fit (:func:`fit_armax`, started from the estimate) of all the
        samples since the start: at twice the warm start's samples, then at each
        doubling (not after a restart). The fit replaces the estimate only if
        the data reject the estimate: if the likelihood-ratio statistic ``(N -
        l) log(det Lambda_estimate / det Lambda_fit)`` exceeds the
        ``batch_check_level`` point of chi-square with ``d`` degrees of freedom
        (51.2 for the robot's ``d = 24``) and the fit's ``D`` has its roots
        inside 0.98. This takes a recursion out of a wrong basin of the
        likelihood that its warm start converged in (the README's *Batch
        checks*). The samples are kept until the last check. ``0`` turns the
        checks off.
    batch_check_level : float
        The chi-square quantile in ``[0, 1)`` the checks' statistic must exceed
        for the fit to replace the estimate (``BATCH_CHECK_LEVEL``, 0.999); the
        false-alarm rate of a check when the estimate is the true model and the
        fit is the exact likelihood maximum. ``0`` takes every fit that is
        likelier than the estimate and whose ``D`` has its roots inside 0.98
        (docs/known_limits.md has what that did on the robot). May change
        between updates.

    Attributes
    ----------
    theta : (d,) ndarray
    samples : int
        Updates made.
    skipped_samples : int
        Samples with NaN or Inf, which were not used to update ``theta``.
    halved_updates : int
        Updates shortened to keep ``D`` minimum phase.
    warm_started : bool
        Whether the batch re-initialisation has happened.
    provisional : bool
        The estimate comes from a warm-start fit put off for a root of ``D``
        at the boundary (see ``warmup``); false once one is taken.
    fitted : bool
        The estimate comes from a batch fit since the last (re)start: the warm
        start, a provisional one or a re-fit after a change.
    warmup_retries : int
        Warm-start fits put off for lack of data.
    restarts : int
        Restarts after a detected change (see ``change_threshold``) or on
        request (:meth:`request_restart`).
    requested_restarts : int
        Those of the restarts that :meth:`request_restart` asked for.
    restart_requested : bool
        A requested restart is still to come (with the next finite sample).
    refits : int
        Least-squares re-fits after restarts (see ``refit_samples``).
    batch_replacements : int
        Batch checks whose fit replaced the estimate (see ``batch_checks``).
    last_check_statistic : float
        The likelihood-ratio statistic of the last batch check (NaN before one).
    change_statistic : float
        The current mean of ``e' Lambda^-1 e`` over ``change_window`` (NaN
        while the window fills or detection is off).
    fit_pending : bool
        A warm-start fit or a batch check is running on ``fit_executor``.
    """

    def __init__(self, p: int, m: int, order: int,
                 method: Literal['rml', 'rels'] = 'rml', forgetting: float = 1.0,
                 forgetting_rate: Optional[float] = None, initial_covariance: float = 100.0,
                 initial: Optional[ArmaxModel] = None, warmup: Optional[int] = None,
                 dt: float = 1.0, change_threshold: Optional[float] = None,
                 change_window: int = 20, restart_covariance: float = 1.0,
                 refit_samples: Optional[int] = None,
                 fit_executor: Optional[concurrent.futures.Executor] = None,
                 batch_checks: int = 3, batch_check_level: float = BATCH_CHECK_LEVEL):
        self.fit_executor = fit_executor
        self._pending: Optional[_PendingFit] = None
        self.p, self.m, self.order = (check_integer(name, value, 'a positive integer', 1)
                                      for name, value in (('p', p), ('m', m), ('order', order)))
        self.dimension = theta_size(self.p, self.m, self.order)
        self.method = method
        self.forgetting = forgetting
        self.forgetting_rate = forgetting_rate
        self.initial_covariance = check_number('initial_covariance', initial_covariance,
                                               'positive', is_positive_finite)
        if initial is not None:
            check_model_dimensions('initial', initial, self.p, self.m, self.order)
        self._initial_theta = np.zeros(self.dimension) if initial is None else initial.theta
        if warmup is None:
            warmup = default_warmup(self.p, self.m, self.order)
        self.warmup = check_integer('warmup', warmup, 'a non-negative integer', 0)
        self.dt = check_sample_time(dt)
        self._change_detector = ChangeDetector(change_window)  # validates the window
        self._take_change_threshold(change_threshold)
        self.restart_covariance = check_number('restart_covariance', restart_covariance,
                                               'positive', is_positive_finite)
        if refit_samples is None:
            refit_samples = -(-5 * self.order * (self.p + self.m) // 2)
        if not is_integer(refit_samples) or refit_samples < 0 or (
                0 < refit_samples <= self.order * (self.p + self.m) + self.order):
            raise ParameterError(f'refit_samples must be 0 (off) or an integer above l (p + m) + l'
                                 f' = {self.order * (self.p + self.m) + self.order}, got '
                                 f'{refit_samples!r}')
        self.refit_samples = int(refit_samples)
        self.batch_checks = check_integer('batch_checks', batch_checks,
                                          'a non-negative integer', 0)
        self.batch_check_level = batch_check_level
        self._build_index()
        self.reset()

    # ------------------------------------------------------------------ settings
    @property
    def method(self) -> str:
        """``'rml'`` or ``'rels'``; may be changed between updates."""
        return self._method

    @method.setter
    def method(self, value: str) -> None:
        self._set('_method', check_choice('method', value, ('rml', 'rels')))

    @property
    def forgetting(self) -> float:
        """The current forgetting factor ``lambda(k)``."""
        return self._forgetting

    @forgetting.setter
    def forgetting(self, value: float) -> None:
        self._set('_forgetting', check_number('forgetting', value, 'a number in [0.5, 1]',
                                              lambda number: 0.5 <= number <= 1.0))

    @property
    def batch_check_level(self) -> float:
        """The batch checks' chi-square level (see the class doc); may change between updates."""
        return self._batch_check_level

    @batch_check_level.setter
    def batch_check_level(self, value: float) -> None:
        level = check_number('batch_check_level', value, 'a number in [0, 1)',
                             lambda number: 0.0 <= number < 1.0)
        self._set('_batch_check_level', level)
        self._set('_check_threshold', float(scipy.stats.chi2.ppf(level, self.dimension)))

    @property
    def check_threshold(self) -> float:
        """The likelihood-ratio statistic a batch check's fit must exceed to be taken."""
        return self._check_threshold

    @property
    def change_threshold(self) -> Optional[float]:
        """The change detector's threshold, or ``None`` (off); may change between updates."""
        return self._change_threshold

    @change_threshold.setter
    def change_threshold(self, value: Optional[float]) -> None:
        self._take_change_threshold(value)

    def _take_change_threshold(self, value: Optional[float]) -> None:
        """Check and set ``change_threshold``; warn if a model that fits would pass it.

        Called straight from ``__init__`` and from the setter, so that the
        warning's ``stacklevel`` names the caller's line in both.
        """
        threshold = check_change_threshold(value, self.p)
        if threshold is not None:
            warning = false_alarm_warning(threshold, self.p, self.change_window)
            if warning:
                warnings.warn(warning, FalseAlarmWarning, stacklevel=3)
        self._set('_change_threshold', threshold)

    @property
    def forgetting_rate(self) -> Optional[float]:
        """``lambda0`` of the forgetting schedule, or ``None`` for a fixed factor."""
        return self._forgetting_rate

    @forgetting_rate.setter
    def forgetting_rate(self, value: Optional[float]) -> None:
        rate = None if value is None else check_number(
            'forgetting_rate', value, 'None or a number in [0, 1)',
            lambda number: 0.0 <= number < 1.0)
        self._set('_forgetting_rate', rate)

    def _set(self, name: str, value: Any) -> None:
        """Set a setting now and, while a fit is pending, from the fit's sample on."""
        setattr(self, name, value)
        if self._pending is not None:
            self._pending.state[name] = value

    # ------------------------------------------------------------------ state
    def reset(self, initial: Optional[ArmaxModel] = None) -> None:
        """Restart from ``theta(0)`` (or ``initial``) and ``P(0)``, clearing the history.

        Parameters
        ----------
        initial : ArmaxModel, optional
            The estimate to start from, of this estimator's sizes; it replaces
            ``theta(0)``, so later resets start from it too.
        """
        if initial is not None:
            check_model_dimensions('initial', initial, self.p, self.m, self.order)
            self._initial_theta = initial.theta
        self._pending = None  # a fit still running is forgotten
        self._start(self._initial_theta, self.initial_covariance)
        self.skipped_samples = 0
        self.halved_updates = 0
        self.warmup_retries = 0
        self.restarts = 0
        self.requested_restarts = 0
        self._restart_requested = False
        self.refits = 0
        self.batch_replacements = 0
        self.last_check_statistic = float('nan')

    def _start(self, theta: NDArray, covariance: float) -> None:
        """Begin a recursion at ``theta`` with ``P = covariance I`` and no history."""
        self.theta = theta.copy()
        self.P = np.eye(self.dimension) * covariance
        self.innovation_covariance = np.eye(self.p)
        self._y_history = np.zeros((self.order, self.p))
        self._u_history = np.zeros((self.order, self.m))
        self._e_history = np.zeros((self.order, self.p))
        self._psi_history = np.zeros((self.order, self.p, self.dimension))
        self._regressor = np.zeros((self.p, self.dimension))
        self.samples = 0
        self.last_prediction_error = np.zeros(self.p)
        self.warm_started = False
        self.provisional = False
        self._refitted = False  # a re-fit after a change has set the estimate
        self._warmup_due = self.warmup
        self._record_y = []
        self._record_u = []
        self._model = None
        self._refit_due = 0  # samples since a change at which to re-fit; 0: none due
        self._check_due = 0  # record length of the next batch check; 0: none due
        self._checks_left = self.batch_checks
        self._change_detector.clear()

    @property
    def change_window(self) -> int:
        """Samples in the change detector's mean."""
        return self._change_detector.window

    @property
    def change_statistic(self) -> float:
        """Mean of ``e' Lambda^-1 e`` over the last ``change_window`` samples, or NaN."""
        return self._change_detector.statistic

    @property
    def restart_requested(self) -> bool:
        """A :meth:`request_restart` whose restart is still to come."""
        return self._restart_requested or (
            self._pending is not None and _RESTART in self._pending.samples)

    def request_restart(self) -> None:
        """Restart with the next sample, as a detected change of the plant does.

        The next :meth:`update` with a finite sample restarts the estimator
        from its current estimate, with ``P = restart_covariance I``, a new
        innovation covariance, the re-fits of ``refit_samples`` and a new warm
        start on the samples from there on (see ``change_threshold``), whether
        or not change detection is on. It is for a change that the caller
        knows of, such as a new payload, or one that the detector misses. It
        is counted in :attr:`restarts` and :attr:`requested_restarts`.

        While a fit runs on ``fit_executor``, the request keeps its place
        among the samples queued for the replay, so that the restart comes
        with the same sample as with the fit in line. A second request before
        the restart has happened changes nothing.
        """
        if self._pending is not None:
            if _RESTART not in self._pending.samples:
                self._pending.samples.append(_RESTART)
        else:
            self._restart_requested = True

    def _restart(self) -> None:
        """Start again from the current estimate after a change (detected or requested)."""
        gain = self._kalman_gain_coefficients(self.theta)
        self._start(self.theta, self.restart_covariance)
        self._checks_left = 0  # the batch checks are for the first warm start only
        self.restarts += 1
        self._gain_before_change = gain
        self._refit_due = self.refit_samples

    def _kalman_gain_coefficients(self, theta: NDArray) -> NDArray:
        """``D_i - A_i`` of ``theta``, shape (l, p, p): ``L_o`` of eq. 39 by blocks."""
        A, _, D = _split(theta, self.p, self.m, self.order)
        return D - A

    @property
    def fitted(self) -> bool:
        """Whether the estimate comes from a batch fit of this recursion's samples.

        True after the warm start, a put-off (``provisional``) warm start or a
        re-fit after a detected change, until the next restart.
        """
        return bool(self.warm_started or self.provisional or self._refitted)

    @property
    def covariance(self) -> NDArray[np.float64]:
        """``P(k)``, the estimate's covariance (up to the noise scale absorbed in Lambda)."""
        return self.P.copy()

    @property
    def model(self) -> ArmaxModel:
        """The current estimate as an :class:`ArmaxModel` (cached until the next update)."""
        if self._model is None:
            p, m, order = self.p, self.m, self.order
            a_end = order * p * p
            b_end = a_end + order * p * m
            theta = self.theta
            self._model = ArmaxModel._trusted(
                theta[:a_end].reshape(order, p, p), theta[a_end:b_end].reshape(order, p, m),
                theta[b_end:].reshape(order, p, p), self.innovation_covariance.copy(), self.dt)
        return self._model

    def _build_index(self) -> None:
        """Index arrays that scatter the lag vector into the Kronecker regressor (eq. 42)."""
        p, m, order = self.p, self.m, self.order
        rows, columns, values = [], [], []
        offset, value_offset = 0, 0
        for width in (p, m, p):  # y lags, u lags, e lags
            for lag in range(order):
                for row in range(p):
                    for column in range(width):
                        rows.append(row)
                        columns.append(offset + lag * p * width + row * width + column)
                        values.append(value_offset + lag * width + column)
            offset += order * p * width
            value_offset += order * width
        self._rows = np.array(rows)
        self._columns = np.array(columns)
        self._values = np.array(values)

    # ------------------------------------------------------------------ update
    def update(self, y: ArrayLike, u_prev: ArrayLike) -> ArmaxModel:
        """Take ``y(k)`` and ``u(k-1)``; return the updated model.

        A sample holding NaN or Inf does not change ``theta``; it is counted
        in :attr:`skipped_samples` and the history carries the prediction in
        place of the missing ``y(k)`` (and the last input in place of ``u``).

        Parameters
        ----------
        y : (p,) array_like
        u_prev : (m,) array_like

        Raises
        ------
        DivergedError
            If the update overflows, as it does on the data of a loop that diverged
            (outputs of some 1e150). The estimate, its covariance, the innovation
            covariance, the histories and the change detector's window are left as
            they were before the sample (a detector that would have signalled a
            change does not restart the estimator); a fit running on
            ``fit_executor`` has the sample queued for its replay.
        """
        # NaN or Inf marks a lost sample, which is counted and skipped below
        output = as_real_array('y', y, (self.p,), finite=False)
        control = as_real_array('u_prev', u_prev, (self.m,), finite=False)
        if self._pending is not None:
            self._pending.samples.append((output.copy(), control.copy()))
            if self._pending.future.done():
                self._take_pending_fit()
                return self.model
        finite = bool(np.isfinite(output).all() and np.isfinite(control).all())
        if not np.isfinite(control).all():
            control = self._u_history[0].copy()
        dropped_u = self._u_history[-1].copy()  # put back if the update overflows
        self._u_history[1:] = self._u_history[:-1]
        self._u_history[0] = control
        lags = np.concatenate([-self._y_history.ravel(), self._u_history.ravel(),
                               self._e_history.ravel()])
        regressor = self._regressor
        regressor[self._rows, self._columns] = lags[self._values]  # Phi(k), eq. 42
        prediction = regressor @ self.theta
        if not finite:
            self.skipped_samples += 1
            output = np.where(np.isfinite(output), output, prediction)
            self._push(output, np.zeros(self.p), regressor)
            return self.model
        error = output - prediction
        D = _split(self.theta, self.p, self.m, self.order)[2]
        if self._method == 'rml':
            # psi(k) = D(q^-1)^-1 Phi(k): the gradient of the prediction
            psi = regressor - np.einsum('ipq,iqd->pd', D, self._psi_history)
        else:
            psi = regressor
        forgetting = self._forgetting
        rate = max(1.0 / (self.samples + 1), 1.0 - forgetting, 0.01)
        with np.errstate(over='ignore', invalid='ignore'):  # a diverged loop's data: below
            P_psi = self.P @ psi.T
            weight = forgetting * self.innovation_covariance + psi @ P_psi
            try:
                gain = np.linalg.solve(weight, P_psi.T).T
            except np.linalg.LinAlgError:
                if np.isfinite(weight).all():
                    raise
                gain = np.full_like(P_psi, np.nan)
            step = gain @ error
            covariance = (self.P - gain @ P_psi.T) / forgetting
            innovation_covariance = self.innovation_covariance + rate * (
                np.outer(error, error) - self.innovation_covariance)
        if not (np.isfinite(step).all() and np.isfinite(covariance).all()
                and np.isfinite(innovation_covariance).all()):
            self._u_history[:-1] = self._u_history[1:]
            self._u_history[-1] = dropped_u
            raise DivergedError(
                f"the identifier's update overflowed (|y(k)| = "
                f'{np.abs(output).max():.3g}, |u(k-1)| = {np.abs(control).max():.3g}): the '
                'data have left the range of floating point, as those of a loop that '
                'diverged do; the estimate is left as it was')
        # judged after the overflow check, so that a diverged loop's sample raises
        # rather than restarting the estimator (a restart cannot follow such data)
        requested, self._restart_requested = self._restart_requested, False
        if requested or self._change_threshold is not None and (
                self.warm_started or self.warmup == 0) and self._detect_change(error):
            # the plant changed: restart from here; y(k) begins the new history and the
            # record of the next warm start
            self._restart()
            self.requested_restarts += requested
            self._u_history[0] = control
            self._push(output, np.zeros(self.p), np.zeros_like(regressor))
            if self.warmup:
                self._record_y.append(output)
                self._record_u.append(control)
            return self.model
        theta = self.theta + step
        for _ in range(10):
            if self._d_radius(theta) < _MINIMUM_PHASE_RADIUS:
                break
            step *= 0.5
            theta = self.theta + step
            self.halved_updates += 1
        else:
            theta = self.theta
        self.theta = theta
        self.P = 0.5 * (covariance + covariance.T)
        self.samples += 1
        self.innovation_covariance = innovation_covariance
        if self._forgetting_rate is not None:
            self._forgetting = self._forgetting_rate * forgetting + (1.0 - self._forgetting_rate)
        self.last_prediction_error = error
        posterior = output - regressor @ theta  # a-posteriori residual
        self._push(output, posterior, psi)
        if self.warmup and (not self.warm_started or self._check_due):
            self._record_y.append(output)
            self._record_u.append(control)
            if self._pending is None:  # one batch fit at a time
                if not self.warm_started and len(self._record_y) >= self._warmup_due:
                    self._warm_start()
                elif self._check_due and len(self._record_y) >= self._check_due:
                    self._batch_check()
        if self._refit_due and not self.warm_started and len(self._record_y) >= self._refit_due:
            self._refit_due += -(-self.refit_samples // 2)  # ceil(refit_samples / 2)
            self._refit_after_change()
        return self.model

    def _detect_change(self, error: NDArray) -> bool:
        """Add ``e' Lambda^-1 e`` of this sample to the window; whether it signals a change."""
        return self._change_detector.add(error, self.innovation_covariance,
                                         self._change_threshold)

    def _push(self, output, residual, psi) -> None:
        self._y_history[1:] = self._y_history[:-1]
        self._y_history[0] = output
        self._e_history[1:] = self._e_history[:-1]
        self._e_history[0] = residual
        self._psi_history[1:] = self._psi_history[:-1]
        self._psi_history[0] = psi
        self._model = None

    @property
    def fit_pending(self) -> bool:
        """Whether a warm-start fit or a batch check is running on :attr:`fit_executor`."""
        return self._pending is not None

    def _recorded(self) -> Tuple[NDArray, NDArray]:
        """The record as ``y, u`` in the batch convention (``y(k)`` with ``u(k)``)."""
        y = np.array(self._record_y)
        # the record pairs y(k) with u(k-1); the batch convention pairs y(k) with u(k)
        u = np.zeros((y.shape[0], self.m))
        u[:-1] = np.array(self._record_u)[1:]
        return y, u

    def _warm_start(self) -> None:
        """Replace the state by the batch ML fit of the recorded samples (see ``warmup``)."""
        y, u = self._recorded()
        self._fit(y, u, self._take_warm_start, (warm_start_fit, y, u, self.order, self.dt))

    def _batch_check(self) -> None:
        """Check the estimate against the batch fit of the record (see ``batch_checks``)."""
        y, u = self._recorded()
        self._checks_left -= 1
        if self._checks_left > 0:
            self._check_due *= 2
        else:  # the last check: the record is no longer needed
            self._check_due = 0
            self._record_y, self._record_u = [], []
        self._fit(y, u, self._take_check, (check_fit, y, u, self.order, self.dt, self.model))

    def _fit(self, y: NDArray, u: NDArray, take: Callable[[NDArray, NDArray, Any], None],
             call: tuple) -> None:
        """Give ``take`` the result of the batch fit ``call``, or start it on ``fit_executor``."""
        if self.fit_executor is None:
            take(y, u, call[0](*call[1:]))
            return
        state = copy.deepcopy({name: value for name, value in vars(self).items()
                               if name not in ('fit_executor', '_pending')})
        future = self.fit_executor.submit(*call)
        self._pending = _PendingFit(future, state, y, u, [], take)

    def _take_pending_fit(self) -> None:
        """Back to the state at the fit's sample, take the fit, replay the samples since."""
        pending, self._pending = self._pending, None
        vars(self).update(pending.state)
        pending.take(pending.y, pending.u, pending.future.result())
        for sample in pending.samples:
            if sample is _RESTART:
                self.request_restart()
            else:
                self.update(*sample)

    def _take_check(self, y: NDArray, u: NDArray, result) -> None:
        """Take the check's fit if the data reject the estimate (see ``batch_checks``)."""
        if result is None:
            return
        self.last_check_statistic = check_statistic(self.model, result, y, u)
        if not check_rejects(self.last_check_statistic, self._check_threshold, result):
            return
        self._take_fit(y, u, result)
        self.batch_replacements += 1

    def _take_warm_start(self, y: NDArray, u: NDArray, result) -> None:
        """Take the warm-start fit ``result`` of ``y, u``, or put it off (see ``warmup``)."""
        if result is None:  # too few samples for fit_armax
            self._warmup_due += self.warmup
            return
        verdict = judge_warm_start(result, self._warmup_due >= _WARMUP_TRIES * self.warmup)
        if verdict != 'take':
            # too few samples to pin the model down: try again with more data
            self._warmup_due += self.warmup
            self.warmup_retries += 1
            if verdict == 'provisional' and not self.restarts:  # go on from its A, B meanwhile
                self._take_fit(y, u, with_d_inside(result, y, u), provisional=True)
            return
        self._take_fit(y, u, result)
        if self._checks_left:  # keep the record for the checks (none after a restart)
            self._check_due = 2 * y.shape[0]
        else:
            self._record_y, self._record_u = [], []

    def _take_fit(self, y: NDArray, u: NDArray, result, provisional: bool = False) -> None:
        """Start the recursion from the batch fit ``result`` of ``y, u``.

        ``provisional`` (a put-off warm start, see ``warmup``) leaves
        ``warm_started`` false, so that the warm start is still due.
        """
        order = self.order
        model = result.model
        self.theta = model.theta
        self.P = 0.5 * (result.covariance + result.covariance.T)
        self.innovation_covariance = model.noise_cov.copy()
        jacobian = _jacobian(model.D, y, u, result.residuals, order)
        self._y_history[:] = y[::-1][:order]
        self._e_history[:] = result.residuals[::-1][:order]
        self._psi_history[:] = -jacobian[::-1][:order]  # psi = d y_hat / d theta = -de/dtheta
        self._u_history[:] = u[::-1][1:order + 1]  # u(k-2), u(k-3), ... before the next update
        self.warm_started = not provisional
        self.provisional = provisional
        self._change_detector.clear()  # judge the warm-started model on its own errors
        self._model = None

    def _refit_after_change(self) -> None:
        """Least-squares ``A, B`` on the samples since the change (see ``refit_samples``)."""
        y = np.array(self._record_y)
        u_prev = np.array(self._record_u)  # u_prev[j] = u(k - 1) for y[j] = y(k)
        refit = refit_after_change(y, u_prev, self.order, self._gain_before_change,
                                   self.theta, _MINIMUM_PHASE_RADIUS)
        if refit is None:
            return  # the samples do not excite every lag yet: wait for more
        order = self.order
        self.theta = refit.theta
        self.P = refit.P
        if refit.innovation_covariance is not None:
            self.innovation_covariance = refit.innovation_covariance
        self._y_history[:] = y[::-1][:order]
        self._u_history[:] = u_prev[::-1][:order]
        self._e_history[:] = refit.residuals[::-1][:order]
        self._psi_history[:] = 0.0
        self._model = None
        self._refitted = True
        self.refits += 1

    def _d_radius(self, theta: NDArray) -> float:
        return spectral_radius(_split(theta, self.p, self.m, self.order)[2])

    def run(self, y: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """Feed a whole record; return ``theta`` after every sample, shape (N, d).

        ``y[k]`` is paired with ``u[k-1]`` (zero before the start).

        Parameters
        ----------
        y : (N, p) array_like
        u : (N, m) array_like

        Returns
        -------
        (N, d) ndarray
        """
        outputs = as_real_array('y', y, (None, self.p), finite=False)
        inputs = as_real_array('u', u, (outputs.shape[0], self.m), finite=False)
        history = np.empty((outputs.shape[0], self.dimension))
        previous = np.zeros(self.m)
        for k in range(outputs.shape[0]):
            self.update(outputs[k], previous)
            previous = inputs[k]
            history[k] = self.theta
        return history


#: Where :meth:`RecursiveArmax.request_restart` came among a pending fit's samples.
_RESTART = object()


class _PendingFit(NamedTuple):
    """A batch fit (warm start or check) running on the executor, and what taking it needs."""

    future: concurrent.futures.Future
    state: Dict[str, Any]  # the estimator's state at the fit's sample
    y: NDArray
    u: NDArray
    # (y, u_prev) of the updates since, and _RESTART where request_restart() came
    samples: List[Any]
    take: Callable[[NDArray, NDArray, Any], None]  # _take_warm_start or _take_check
