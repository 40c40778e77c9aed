import concurrent.futures

import numpy as np
import pytest
import scipy.stats

from blockroots_ros.core import (
    ArmaxModel,
    FalseAlarmWarning,
    ParameterError,
    ShapeError,
    RecursiveArmax,
    check_change_threshold,
    example2_data,
    example2_model,
    fit_armax,
    prbs,
    relative_parameter_error,
    simulate_armax_snr,
    simulate_switched,
)


@pytest.mark.parametrize('seed', [0, 3, 5])
def test_rml_is_within_twice_batch_ml(seed):
    data = example2_data(np.random.default_rng(seed), samples=5000)
    batch = relative_parameter_error(data.model.theta, fit_armax(data.y, data.u, 2).model.theta)
    errors = {}
    for method in ('rml', 'rels'):
        estimator = RecursiveArmax(2, 2, 2, method=method)
        estimator.run(data.y, data.u)
        errors[method] = relative_parameter_error(data.model.theta, estimator.theta)
    print(f'seed {seed}: batch {batch:.4%}, RML {errors["rml"]:.4%}, RELS {errors["rels"]:.4%}')
    assert errors['rml'] <= 2 * batch


def test_warm_start_equals_the_batch_fit_of_the_same_samples(rng):
    data = example2_data(rng, samples=400)
    estimator = RecursiveArmax(2, 2, 2, warmup=300)
    estimator.run(data.y[:300], data.u[:300])
    assert estimator.warm_started
    batch = fit_armax(data.y[:300], np.vstack([data.u[:299], np.zeros((1, 2))]), 2, restarts=8)
    np.testing.assert_allclose(estimator.theta, batch.model.theta, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(estimator.covariance, batch.covariance, rtol=1e-9, atol=1e-12)


def test_warm_start_takes_a_fit_that_is_still_creeping():
    """A batch fit that runs out of iterations in a flat valley still beats the recursion.

    The jet at 60 dB with a PRBS of 5: the likelihood is nearly flat along its weakly
    reached modes, and the warm-start fit of 480 samples is still creeping when its
    iterations run out. Refusing it, as before, left the recursion on its own (the
    ``warmup=0`` run here) until the last try, at ten times the warm-up length.
    """
    from blockroots_ros.core.plants import jet
    plant = jet(seed=0, snr_db=60.0)
    u = 5.0 * prbs(480, 2, np.random.default_rng(10))
    y = plant.run(u)
    true_theta = plant.innovations_model().theta
    warm = RecursiveArmax(2, 2, 2, dt=plant.dt)
    warm.run(y, u)
    alone = RecursiveArmax(2, 2, 2, dt=plant.dt, warmup=0)
    alone.run(y, u)
    warm_xi = relative_parameter_error(true_theta, warm.theta)
    alone_xi = relative_parameter_error(true_theta, alone.theta)
    print(f'xi after 480 samples: warm-started {warm_xi:.3g}, recursion alone {alone_xi:.3g}')
    assert warm.warm_started
    assert warm_xi < 0.05 and alone_xi > 10 * warm_xi


@pytest.mark.parametrize('seed', [1, 6])
def test_a_warm_start_put_off_for_a_boundary_root_of_d_is_provisional(seed):
    """The jet at 80 dB after 240 samples of a held PRBS: the fit converges with a root of
    ``D`` at the stability boundary (the true ``D``'s roots are at 0.94 and below), so the
    warm start is put off; the recursion goes on from the fit's ``A, B`` with ``D``'s roots
    scaled into 0.97, and a self-tuner still sees no warm start."""
    from blockroots_ros.core.plants import jet
    from blockroots_ros.core.polynomial_filter import spectral_radius
    from blockroots_ros.core.self_tuning import EstimatorStatus
    plant = jet(seed=seed, snr_db=80.0)
    u = 5.0 * np.repeat(prbs(80, 2, np.random.default_rng(seed)), 3, axis=0)
    y = plant.run(u)
    fit = fit_armax(y, u, 2, dt=plant.dt, restarts=8)
    assert spectral_radius(fit.model.D) >= 0.98
    estimator = RecursiveArmax(2, 2, 2, dt=plant.dt)
    assert estimator.warmup == 240
    estimator.run(y, u)
    alone = RecursiveArmax(2, 2, 2, dt=plant.dt, warmup=0)
    alone.run(y, u)
    assert estimator.provisional and not estimator.warm_started
    assert estimator.warmup_retries == 1
    assert not EstimatorStatus.of(estimator).ready
    np.testing.assert_allclose(spectral_radius(estimator.model.D), 0.97, atol=0.01)
    true_theta = plant.innovations_model().theta
    a_b = slice(0, true_theta.size - 8)  # theta = (A, B, D), D has l p^2 = 8
    error = estimator.theta[a_b] - true_theta[a_b]
    alone_xi = relative_parameter_error(true_theta, alone.theta)
    print(f'seed {seed}: A, B part of xi {error @ error / (true_theta @ true_theta):.3g}, '
          f'recursion alone xi {alone_xi:.3g}')
    assert error @ error < 1e-3 * (true_theta @ true_theta) and alone_xi > 0.1
    np.testing.assert_allclose(estimator.theta[a_b], fit.model.theta[a_b], atol=0.02)


def test_a_batch_check_replaces_only_an_estimate_the_data_reject(rng):
    """At twice the warm start's samples the estimate meets the batch fit of them all.

    An estimate with ``A, B`` 20 % off and the warm start's tight ``P`` (a wrong basin
    the recursion would stay in) is rejected by the likelihood-ratio test and replaced;
    the warm-started one is kept, and with it every later estimate.
    """
    data = example2_data(rng, samples=700)
    honest, spoiled = (RecursiveArmax(2, 2, 2, warmup=240) for _ in range(2))
    off = RecursiveArmax(2, 2, 2, warmup=240, batch_checks=0)
    for estimator in (honest, spoiled, off):
        feed(estimator, data.y, data.u, 0, 240)
        assert estimator.warm_started
    spoiled.theta[:16] *= 1.2
    spoiled_xi = relative_parameter_error(data.model.theta, spoiled.theta)
    threshold = 51.18  # chi-square, 24 degrees of freedom, 99.9 %
    for estimator in (honest, spoiled, off):
        feed(estimator, data.y, data.u, 240, 480)
    assert np.isnan(off.last_check_statistic) and off.batch_replacements == 0
    assert honest.last_check_statistic < threshold and honest.batch_replacements == 0
    assert spoiled.last_check_statistic > threshold and spoiled.batch_replacements == 1
    np.testing.assert_array_equal(honest.theta, off.theta)
    fixed_xi = relative_parameter_error(data.model.theta, spoiled.theta)
    print(f'xi: spoiled {spoiled_xi:.3g}, after the check {fixed_xi:.3g}, kept '
          f'{relative_parameter_error(data.model.theta, honest.theta):.3g}')
    assert spoiled_xi > 0.02 and fixed_xi < spoiled_xi / 10
    for estimator in (honest, off):
        feed(estimator, data.y, data.u, 480, 700)
    np.testing.assert_array_equal(honest.theta, off.theta)


@pytest.mark.parametrize('level', [0.9, 0.999, 0.99999])
def test_batch_check_threshold_is_the_chi_square_quantile_of_its_level(level):
    estimator = RecursiveArmax(2, 2, 2, batch_check_level=level)
    d = estimator.dimension
    assert d == 24
    np.testing.assert_allclose(estimator.check_threshold, scipy.stats.chi2.ppf(level, d),
                               rtol=1e-12)
    # the chi-square tail beyond the threshold is 1 - level
    np.testing.assert_allclose(scipy.stats.chi2.sf(estimator.check_threshold, d), 1 - level,
                               rtol=1e-9)
    estimator.batch_check_level = 0.0
    assert estimator.check_threshold == 0.0


def test_batch_check_level_0_takes_a_likelier_fit_the_default_level_keeps_out(rng):
    """The same warm-started estimate, checked at 480 samples at levels 0.999 and 0.

    At 0.999 the statistic is below the threshold (51.2) and the estimate stays; at level
    0, set between updates, any fit likelier than the estimate replaces it.
    """
    data = example2_data(rng, samples=480)
    default, eager = (RecursiveArmax(2, 2, 2, warmup=240) for _ in range(2))
    for estimator in (default, eager):
        feed(estimator, data.y, data.u, 0, 240)
    eager.batch_check_level = 0.0  # a run-time change, as the node's parameter makes it
    for estimator in (default, eager):
        feed(estimator, data.y, data.u, 240, 480)
    statistic = default.last_check_statistic
    print(f'statistic {statistic:.3g}, thresholds {default.check_threshold:.3g} and 0')
    assert eager.last_check_statistic == statistic
    assert 0.0 < statistic < default.check_threshold
    assert default.batch_replacements == 0 and eager.batch_replacements == 1
    assert not np.allclose(default.theta, eager.theta, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize('level', [-0.1, 1.0, 1.5, float('nan'), True, '0.9', None])
def test_bad_batch_check_levels_are_refused(level):
    with pytest.raises(ValueError, match=r'batch_check_level must be a number in \[0, 1\)'):
        RecursiveArmax(2, 2, 2, batch_check_level=level)
    estimator = RecursiveArmax(2, 2, 2)
    with pytest.raises(ValueError, match='batch_check_level'):
        estimator.batch_check_level = level
    assert estimator.batch_check_level == 0.999  # nothing changed


@pytest.mark.parametrize('batch_checks', [-1, 1.5, None, True])
def test_bad_batch_checks_are_refused(batch_checks):
    with pytest.raises(ValueError, match='batch_checks must be a non-negative integer'):
        RecursiveArmax(2, 2, 2, batch_checks=batch_checks)


def test_rml_recovers_from_a_parameter_jump():
    base = example2_model()
    A = base.A.copy()
    A[0] += np.diag([0.2, -0.2])
    jumped = ArmaxModel(A, base.B * 1.3, base.D)
    assert jumped.is_stable()
    for seed in (0, 1):
        data = example2_data(np.random.default_rng(seed), samples=5000)
        y = simulate_switched([data.model, jumped], [2500], data.u, data.e)
        estimator = RecursiveArmax(2, 2, 2, method='rml', forgetting=0.99)
        history = estimator.run(y, data.u)
        after = np.array([relative_parameter_error(jumped.theta, t) for t in history[2500:]])
        recovered = int(np.argmax(after < 0.02)) if np.any(after < 0.02) else None
        print(f'seed {seed}: xi under 2 % {recovered} samples after the jump')
        assert recovered is not None and recovered <= 1500


def jumped_example2():
    base = example2_model()
    A = base.A.copy()
    A[0] += np.diag([0.2, -0.2])
    return ArmaxModel(A, base.B * 1.3, base.D)


@pytest.mark.parametrize('seed', [0, 1])
def test_change_detector_restarts_once_after_a_jump(seed):
    jumped = jumped_example2()
    data = example2_data(np.random.default_rng(seed), samples=4000)
    y = simulate_switched([data.model, jumped], [2000], data.u, data.e)
    estimator = RecursiveArmax(2, 2, 2, change_threshold=8.0, restart_covariance=1.0)
    restarted_at, previous = [], np.zeros(2)
    for k in range(4000):
        before = estimator.theta
        estimator.update(y[k], previous)
        previous = data.u[k]
        if estimator.restarts > len(restarted_at):
            restarted_at.append(k)
            checks_before = (estimator.last_check_statistic, estimator.batch_replacements)
            # it starts again from its estimate, with P = restart_covariance I
            np.testing.assert_array_equal(estimator.theta, before)
            np.testing.assert_array_equal(estimator.covariance, np.eye(estimator.dimension))
            assert not estimator.warm_started
    print(f'seed {seed}: restarted at {restarted_at}')
    assert len(restarted_at) == 1 and 2000 <= restarted_at[0] < 2020
    # the new warm start fits the samples after the change
    assert estimator.warm_started
    assert relative_parameter_error(jumped.theta, estimator.theta) < 0.01
    # the batch checks ran after the first warm start (at 480, 960 and 1920), not after this
    assert np.isfinite(checks_before[0])
    assert (estimator.last_check_statistic, estimator.batch_replacements) == checks_before
    assert estimator._record_y == []  # and the record is not kept for them


@pytest.mark.parametrize('seed', [0, 1])
def test_a_requested_restart_is_the_restart_a_detected_change_makes(seed):
    """With detection off, request_restart() before the sample at which the detector
    restarts the estimator gives that run's estimates at every sample after, through
    the re-fits and the new warm start; without the request the recursion crawls."""
    jumped = jumped_example2()
    data = example2_data(np.random.default_rng(seed), samples=4000)
    y = simulate_switched([data.model, jumped], [2000], data.u, data.e)
    detected = RecursiveArmax(2, 2, 2, change_threshold=8.0)
    estimates = []
    for k in range(y.shape[0]):
        feed(detected, y, data.u, k, k + 1)
        estimates.append((detected.restarts, detected.theta, detected.P))
    restart = [restarts for restarts, _, _ in estimates].index(1)
    assert 2000 <= restart < 2020
    requested, alone = RecursiveArmax(2, 2, 2), RecursiveArmax(2, 2, 2)
    for k in range(y.shape[0]):
        if k == restart:
            assert not requested.restart_requested
            requested.request_restart()
            requested.request_restart()  # a second request before the restart: no change
            assert requested.restart_requested
        for estimator in (requested, alone):
            feed(estimator, y, data.u, k, k + 1)
        np.testing.assert_allclose(requested.theta, estimates[k][1], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(requested.P, estimates[k][2], rtol=1e-12, atol=1e-14)
    assert detected.restarts == requested.restarts == requested.requested_restarts == 1
    assert detected.requested_restarts == 0 and not requested.restart_requested
    assert requested.warm_started and requested.refits == detected.refits > 0
    xi = {name: relative_parameter_error(jumped.theta, estimator.theta)
          for name, estimator in (('requested', requested), ('alone', alone))}
    print(f'seed {seed}: restart requested at {restart}; xi at 4000: {xi}')
    assert xi['requested'] < 0.01 and xi['requested'] < 0.5 * xi['alone']


def test_a_requested_restart_waits_for_a_finite_sample_and_reset_forgets_it(rng):
    data = example2_data(rng, samples=400)
    estimator = RecursiveArmax(2, 2, 2, warmup=240)
    feed(estimator, data.y, data.u, 0, 300)
    theta = estimator.theta.copy()
    estimator.request_restart()
    estimator.update([np.nan, 0.0], data.u[299])  # a lost sample: skipped, no restart yet
    assert estimator.restarts == 0 and estimator.restart_requested
    feed(estimator, data.y, data.u, 301, 302)
    assert estimator.restarts == estimator.requested_restarts == 1
    assert not estimator.restart_requested and not estimator.warm_started
    np.testing.assert_allclose(estimator.covariance, np.eye(estimator.dimension) * 1.0)
    assert relative_parameter_error(theta, estimator.theta) < 1e-3  # from where it was
    estimator.request_restart()
    estimator.reset()
    assert not estimator.restart_requested and estimator.restarts == 0
    feed(estimator, data.y, data.u, 0, 10)
    assert estimator.restarts == 0


@pytest.mark.parametrize('delay', [1, 40])
def test_a_restart_requested_while_a_fit_is_pending_comes_with_the_same_sample(rng, delay):
    """The request made at sample 250, while the warm start of samples 0-239 runs on
    the executor, keeps its place among the samples replayed from the fit."""
    data = example2_data(rng, samples=900)
    executor = HeldExecutor()
    deferred = RecursiveArmax(2, 2, 2, warmup=240, fit_executor=executor)
    in_line = RecursiveArmax(2, 2, 2, warmup=240)
    for k in range(900):
        if k == 250:
            assert deferred.fit_pending and not deferred.restart_requested
            for estimator in (deferred, in_line):
                estimator.request_restart()
            assert deferred.restart_requested and deferred.restarts == 0
        if executor.held and k >= 250 + delay:  # and the new warm start's at once
            executor.release()
        for estimator in (deferred, in_line):
            feed(estimator, data.y, data.u, k, k + 1)
        if k > 250 + delay and not executor.held and not deferred.fit_pending:
            np.testing.assert_allclose(deferred.theta, in_line.theta, rtol=1e-10, atol=1e-12)
    assert deferred.requested_restarts == in_line.requested_restarts == 1
    assert deferred.warm_started and in_line.warm_started  # the new warm start, from 250
    np.testing.assert_allclose(deferred.theta, in_line.theta, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize('seed', [0, 1])
def test_a_restart_refits_a_and_b_by_least_squares_on_the_samples_since(seed):
    """20 samples after the restart, A and B are the least-squares ARX fit of those
    samples and D - A (the Kalman gain, eq. 39) is the one from before the change, and
    so every 10 samples after; the estimate is then far closer than the recursion
    restarted from P = I gets alone."""
    jumped = jumped_example2()
    data = example2_data(np.random.default_rng(seed), samples=2200)
    y = simulate_switched([data.model, jumped], [2000], data.u, data.e)
    runs = {}
    for refit in (20, 0):
        estimator = RecursiveArmax(2, 2, 2, change_threshold=8.0, refit_samples=refit)
        previous, restart, gain_before, refitted_at = np.zeros(2), None, None, {}
        for k in range(2100):
            theta_before, refits_before = estimator.theta, estimator.refits
            estimator.update(y[k], previous)
            previous = data.u[k]
            if k == 1999:
                assert estimator.warm_started and estimator.fitted
            if restart is None and estimator.restarts:
                restart = k
                gain_before = theta_before[16:] - theta_before[:8]  # D - A
                assert not estimator.fitted  # the recursion restarted from P = I
            if estimator.refits > refits_before:
                refitted_at[k - restart + 1] = estimator.theta.copy()  # samples since
        runs[refit] = (estimator, restart, refitted_at)
    assert not runs[0][0].fitted  # no re-fit and no new warm start yet
    estimator, restart, refitted_at = runs[20]
    assert 2000 <= restart < 2020 and not estimator.warm_started and estimator.fitted
    assert list(refitted_at) == list(range(20, 2100 - restart + 1, 10))
    for samples in (20, max(refitted_at)):
        # the fit, done here independently:
        # y(k) = -A1 y(k-1) - A2 y(k-2) + B1 u(k-1) + B2 u(k-2)
        rows = range(restart + 2, restart + samples)
        regressors = np.array([np.concatenate([-y[k - 1], -y[k - 2], data.u[k - 1],
                                               data.u[k - 2]]) for k in rows])
        coefficients = np.linalg.lstsq(regressors, y[list(rows)], rcond=None)[0]
        A = np.stack([coefficients[0:2].T, coefficients[2:4].T])
        B = np.stack([coefficients[4:6].T, coefficients[6:8].T])
        theta = refitted_at[samples]
        np.testing.assert_allclose(theta[:8], A.ravel(), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(theta[8:16], B.ravel(), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(theta[16:] - theta[:8], gain_before, atol=1e-12)
    refitted = relative_parameter_error(jumped.theta, estimator.theta)
    alone = relative_parameter_error(jumped.theta, runs[0][0].theta)
    print(f'seed {seed}: restart at {restart}; xi 100 samples after the jump: refitted '
          f'{refitted:.3g}, recursion alone {alone:.3g}')
    assert runs[0][0].refits == 0
    assert refitted < 0.3 * alone


@pytest.mark.parametrize('refit_samples', [-1, 2.5, 5, 10])
def test_bad_refit_samples_are_refused(refit_samples):
    with pytest.raises(ValueError, match='refit_samples must be 0'):
        RecursiveArmax(2, 2, 2, refit_samples=refit_samples)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_change_detector_stays_quiet_without_a_change(seed):
    data = example2_data(np.random.default_rng(seed), samples=4000)
    estimator = RecursiveArmax(2, 2, 2, change_threshold=8.0)
    estimator.run(data.y, data.u)
    assert estimator.restarts == 0
    assert 1.0 < estimator.change_statistic < 4.0  # about p = 2 while the model fits
    # and off by default
    assert np.isnan(RecursiveArmax(2, 2, 2).change_statistic)


def test_cold_start_recursion_converges_on_a_simple_process(rng):
    model = ArmaxModel([[[-0.7]]], [[[1.0]]], [[[0.4]]])
    data = simulate_armax_snr(model, prbs(3000, 1, rng), 20.0, rng)
    for method in ('rml', 'rels'):
        estimator = RecursiveArmax(1, 1, 1, method=method, warmup=0)
        estimator.run(data.y, data.u)
        assert relative_parameter_error(model.theta, estimator.theta) < 0.01


def test_non_finite_samples_are_skipped_and_counted(rng):
    data = example2_data(rng, samples=300)
    estimator = RecursiveArmax(2, 2, 2, warmup=0)
    estimator.run(data.y[:100], data.u[:100])
    before = estimator.theta.copy()
    estimator.update([np.nan, 1.0], data.u[99])
    assert estimator.skipped_samples == 1
    np.testing.assert_array_equal(estimator.theta, before)
    estimator.update(data.y[101], [np.inf, 0.0])
    assert estimator.skipped_samples == 2
    estimator.update(data.y[102], data.u[101])
    assert np.all(np.isfinite(estimator.theta))


@pytest.mark.parametrize('method', ['rml', 'rels'])
@pytest.mark.parametrize('size', [1e160, 1e200, 1e300])
@pytest.mark.parametrize('change_threshold', [None, 13.6])
def test_an_update_that_overflows_raises_and_leaves_the_estimator_as_it_was(
        rng, method, size, change_threshold):
    """Outputs of a diverged loop: the update's squares overflow. It says so, and the
    estimator goes on as if the sample had never come (tested against a copy). With the
    change detector on and its window full, such a sample would pass any threshold: it
    raises all the same, and neither the window nor the estimator restarts."""
    import copy

    from blockroots_ros.core import DivergedError
    data = example2_data(rng, samples=300)
    estimator = RecursiveArmax(2, 2, 2, method=method, warmup=0,
                               change_threshold=change_threshold, change_window=5)
    estimator.run(data.y[:100], data.u[:100])
    if change_threshold is not None:
        assert np.isfinite(estimator.change_statistic)  # the window is full
    untouched = copy.deepcopy(estimator)
    with pytest.raises(DivergedError, match=r"the identifier's update overflowed \(\|y\(k\)\| = "
                       r'1e\+(160|200|300), \|u\(k-1\)\| = .*the estimate is left as it was'):
        estimator.update([size, 1.0], data.u[99])
    for name in ('theta', 'P', 'innovation_covariance'):
        np.testing.assert_array_equal(getattr(estimator, name), getattr(untouched, name), name)
    assert estimator.samples == untouched.samples
    assert estimator.restarts == untouched.restarts
    np.testing.assert_equal(estimator.change_statistic, untouched.change_statistic)
    for k in range(100, 120):
        estimator.update(data.y[k], data.u[k - 1])
        untouched.update(data.y[k], data.u[k - 1])
    np.testing.assert_array_equal(estimator.theta, untouched.theta)
    np.testing.assert_equal(estimator.change_statistic, untouched.change_statistic)


def test_a_large_finite_sample_still_restarts_the_estimator(rng):
    """The overflow check comes first, but data that do not overflow are a change."""
    data = example2_data(rng, samples=300)
    estimator = RecursiveArmax(2, 2, 2, warmup=0, change_threshold=13.6, change_window=5)
    estimator.run(data.y[:100], data.u[:100])
    restarts = estimator.restarts
    estimator.update([1e6, 1.0], data.u[99])
    assert estimator.restarts == restarts + 1


def test_forgetting_schedule():
    estimator = RecursiveArmax(1, 1, 1, forgetting=0.95, forgetting_rate=0.99, warmup=0)
    expected = 0.95
    for k in range(5):
        estimator.update([0.1 * k], [1.0])
        expected = 0.99 * expected + 0.01
        assert estimator.forgetting == pytest.approx(expected)


def test_reset_and_method_switch(rng):
    data = example2_data(rng, samples=200)
    estimator = RecursiveArmax(2, 2, 2, warmup=0)
    estimator.run(data.y, data.u)
    estimator.method = 'rels'
    estimator.reset()
    assert estimator.samples == 0 and np.all(estimator.theta == 0)
    np.testing.assert_array_equal(estimator.covariance, np.eye(24) * 100.0)
    model = estimator.update(data.y[0], data.u[0])
    assert isinstance(model, ArmaxModel) and model.theta.shape == (24,)


def test_reset_from_a_model_starts_there_and_later_resets_too(rng):
    """``reset(initial)``, e.g. to go on from a model fitted elsewhere, replaces ``theta(0)``."""
    data = example2_data(rng, samples=200)
    truth = example2_model()
    estimator = RecursiveArmax(2, 2, 2, warmup=0)
    estimator.run(data.y, data.u)
    estimator.reset(truth)
    assert estimator.samples == 0 and estimator.restarts == 0
    np.testing.assert_array_equal(estimator.theta, truth.theta)
    np.testing.assert_array_equal(estimator.covariance, np.eye(24) * 100.0)
    estimator.run(data.y[:50], data.u[:50])
    estimator.reset()
    np.testing.assert_array_equal(estimator.theta, truth.theta)
    fresh = RecursiveArmax(2, 2, 2, warmup=0, initial=truth)
    np.testing.assert_array_equal(estimator.run(data.y, data.u), fresh.run(data.y, data.u))


def test_bad_arguments():
    with pytest.raises(ValueError, match="method must be 'rml' or 'rels'"):
        RecursiveArmax(2, 2, 2, method='rls')
    with pytest.raises(ValueError, match=r'forgetting must be a number in \[0.5, 1\]'):
        RecursiveArmax(2, 2, 2, forgetting=1.5)
    with pytest.raises(ValueError, match='p must be a positive integer'):
        RecursiveArmax(0, 2, 2)
    estimator = RecursiveArmax(2, 2, 2)
    with pytest.raises(ShapeError, match=r'y must have shape \(2,\), got \(3,\)'):
        estimator.update([1.0, 2.0, 3.0], [0.0, 0.0])
    with pytest.raises(ShapeError, match=r'u_prev must have shape \(2,\), got \(2, 1\)'):
        estimator.update([1.0, 2.0], [[0.0], [0.0]])  # no silent flattening
    with pytest.raises(ValueError, match='change_threshold must be positive'):
        RecursiveArmax(2, 2, 2, change_threshold=-1.0)
    with pytest.raises(ValueError, match='must be positive .or None., got True'):
        RecursiveArmax(2, 2, 2, change_threshold=True)
    with pytest.raises(ValueError, match='change_window must be a positive integer'):
        RecursiveArmax(2, 2, 2, change_window=0)
    with pytest.raises(ValueError, match='restart_covariance must be positive'):
        RecursiveArmax(2, 2, 2, restart_covariance=0.0)


@pytest.mark.parametrize('keyword, value, message', [
    ('p', True, 'p must be a positive integer, got True'),
    ('order', 2.0, 'order must be a positive integer, got 2.0'),
    ('forgetting', True, r'forgetting must be a number in \[0.5, 1\], got True'),
    ('forgetting', '0.99', r"forgetting must be a number in \[0.5, 1\], got '0.99'"),
    ('forgetting', None, r'forgetting must be a number in \[0.5, 1\], got None'),
    ('forgetting_rate', '0.9', r'forgetting_rate must be None or a number in \[0, 1\)'),
    ('initial_covariance', True, 'initial_covariance must be positive, got True'),
    ('initial_covariance', None, 'initial_covariance must be positive, got None'),
    ('warmup', True, 'warmup must be a non-negative integer, got True'),
    ('warmup', 240.5, 'warmup must be a non-negative integer, got 240.5'),
    ('dt', '0.05', "dt must be a positive number of seconds, got '0.05'"),
    ('dt', float('nan'), 'dt must be a positive number of seconds, got nan'),
    ('restart_covariance', '1', "restart_covariance must be positive, got '1'"),
    ('refit_samples', True, 'refit_samples must be 0 .off. or an integer above'),
    ('batch_checks', 2.0, 'batch_checks must be a non-negative integer, got 2.0'),
    ('batch_check_level', True, r'batch_check_level must be a number in \[0, 1\), got True'),
])
def test_a_setting_of_the_wrong_kind_is_refused_not_converted(keyword, value, message):
    """``True`` is not a forgetting factor of 1, nor ``2.0`` an order of 2."""
    arguments = {'p': 2, 'm': 2, 'order': 2, keyword: value}
    with pytest.raises(ParameterError, match=f'^{message}'):
        RecursiveArmax(**arguments)


@pytest.mark.parametrize('name, value', [('forgetting', True), ('forgetting', '1'),
                                         ('forgetting_rate', True), ('batch_check_level', '0')])
def test_a_run_time_setting_of_the_wrong_kind_leaves_the_setting(name, value):
    estimator = RecursiveArmax(2, 2, 2, forgetting=0.99, forgetting_rate=0.5)
    before = getattr(estimator, name)
    with pytest.raises(ParameterError, match=f'^{name} must be '):
        setattr(estimator, name, value)
    assert getattr(estimator, name) == before


class HeldExecutor(concurrent.futures.Executor):
    """Runs each call at once but hands its result over only when ``release`` is called,
    like a worker that takes ``release``'s caller as long as it likes."""

    def __init__(self):
        self.held = []

    def submit(self, fn, /, *args, **kwargs):
        self.held.append((concurrent.futures.Future(), fn(*args, **kwargs)))
        return self.held[-1][0]

    def release(self):
        for future, result in self.held:
            future.set_result(result)
        self.held = []


def feed(estimator, y, u, start, stop):
    for k in range(start, stop):
        estimator.update(y[k], u[k - 1] if k else np.zeros(u.shape[1]))


@pytest.mark.parametrize('seed', [0, 1])
@pytest.mark.parametrize('delay', [1, 37])
def test_a_fit_on_an_executor_gives_the_estimates_of_the_fit_in_line(seed, delay):
    """The warm start and its batch checks, and after a jump the change detector's restart,
    re-fits and new warm start, as in line: once a fit handed over ``delay`` samples late
    is in, every later estimate is the in-line one; until then the recursion goes on
    without it."""
    jumped = jumped_example2()
    data = example2_data(np.random.default_rng(seed), samples=2600)
    y = simulate_switched([data.model, jumped], [1200], data.u, data.e)
    settings = dict(change_threshold=8.0, warmup=240)
    in_line = RecursiveArmax(2, 2, 2, **settings)
    executor = HeldExecutor()
    deferred = RecursiveArmax(2, 2, 2, fit_executor=executor, **settings)
    released = 0
    for k in range(y.shape[0]):
        feed(in_line, y, data.u, k, k + 1)
        feed(deferred, y, data.u, k, k + 1)
        if deferred.fit_pending:
            if deferred._pending.take == deferred._take_warm_start:
                assert not deferred.warm_started  # a check runs on a warm-started estimate
            if not executor.held:
                continue
            executor.held_since = getattr(executor, 'held_since', k)
            if k - executor.held_since == delay:
                executor.release()
                del executor.held_since
                released += 1
        elif not executor.held:
            np.testing.assert_allclose(deferred.theta, in_line.theta, rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(deferred.P, in_line.P, rtol=1e-10, atol=1e-14)
            assert deferred.warm_started == in_line.warm_started
    print(f'seed {seed}, delay {delay}: {released} fits handed over late, restarts '
          f'{deferred.restarts}, refits {deferred.refits}')
    assert released >= 2 and deferred.restarts == in_line.restarts == 1
    assert (deferred.skipped_samples, deferred.halved_updates, deferred.warmup_retries,
            deferred.refits, deferred.batch_replacements) == (
                in_line.skipped_samples, in_line.halved_updates, in_line.warmup_retries,
                in_line.refits, in_line.batch_replacements)
    assert deferred.last_check_statistic == in_line.last_check_statistic


def test_a_provisional_warm_start_on_an_executor_gives_the_estimates_in_line():
    """The jet's put-off warm start of 240 samples (see the provisional test above),
    handed over 20 samples late: until then the recursion goes on alone, from then on
    the estimates are those of the fit in line."""
    from blockroots_ros.core.plants import jet
    plant = jet(seed=1, snr_db=80.0)
    u = 5.0 * np.repeat(prbs(100, 2, np.random.default_rng(1)), 3, axis=0)
    y = plant.run(u)
    in_line = RecursiveArmax(2, 2, 2, dt=plant.dt)
    executor = HeldExecutor()
    deferred = RecursiveArmax(2, 2, 2, dt=plant.dt, fit_executor=executor)
    for k in range(y.shape[0]):
        feed(in_line, y, u, k, k + 1)
        feed(deferred, y, u, k, k + 1)
        if k == 259:
            assert deferred.fit_pending and not deferred.provisional and in_line.provisional
            executor.release()
        if k >= 260:
            assert deferred.provisional and not deferred.warm_started
            np.testing.assert_allclose(deferred.theta, in_line.theta, rtol=1e-10, atol=1e-12)
    assert deferred.warmup_retries == in_line.warmup_retries == 1


def test_a_setting_changed_while_a_fit_is_pending_holds_from_the_fit_on(rng):
    data = example2_data(rng, samples=400)
    executor = HeldExecutor()
    deferred = RecursiveArmax(2, 2, 2, warmup=240, fit_executor=executor)
    in_line = RecursiveArmax(2, 2, 2, warmup=240)
    feed(deferred, data.y, data.u, 0, 250)
    feed(in_line, data.y, data.u, 0, 240)
    assert deferred.fit_pending and not deferred.warm_started and in_line.warm_started
    deferred.method, deferred.forgetting = 'rels', 0.99
    in_line.method, in_line.forgetting = 'rels', 0.99
    executor.release()
    feed(deferred, data.y, data.u, 250, 400)
    feed(in_line, data.y, data.u, 240, 400)
    assert deferred.method == 'rels' and deferred.forgetting == 0.99
    np.testing.assert_allclose(deferred.theta, in_line.theta, rtol=1e-10, atol=1e-12)


def test_reset_forgets_a_pending_fit(rng):
    data = example2_data(rng, samples=300)
    executor = HeldExecutor()
    estimator = RecursiveArmax(2, 2, 2, warmup=240, fit_executor=executor)
    feed(estimator, data.y, data.u, 0, 250)
    assert estimator.fit_pending
    estimator.reset()
    executor.release()
    feed(estimator, data.y, data.u, 0, 10)
    assert not estimator.fit_pending and not estimator.warm_started and estimator.samples == 10


@pytest.mark.parametrize('outputs', [1, 2, 3])
def test_a_change_threshold_must_exceed_the_number_of_outputs(outputs):
    # the detector's statistic averages p while the model fits
    with pytest.raises(ValueError, match=f'must exceed the number of outputs p = {outputs}'):
        RecursiveArmax(outputs, 2, 2, change_threshold=float(outputs))
    with pytest.warns(FalseAlarmWarning, match='passes it with probability'):
        estimator = RecursiveArmax(outputs, 2, 2, change_threshold=outputs + 0.5)
    with pytest.raises(ValueError, match='must exceed the number of outputs'):
        estimator.change_threshold = outputs - 0.5
    assert estimator.change_threshold == outputs + 0.5  # the refused value changed nothing
    assert check_change_threshold(None, outputs) is None


@pytest.mark.parametrize('outputs, warned', [(2, False), (4, False), (5, True), (6, True)])
def test_a_change_threshold_a_fitting_model_would_pass_draws_a_warning(outputs, warned):
    """The configs' 8 is 13 standard deviations of the window mean above p = 2; with five
    outputs it is under 4, and white innovations would pass it now and then."""
    import warnings
    suggested = outputs + 13 * np.sqrt(2 * outputs / 20)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        estimator = RecursiveArmax(outputs, 1, 1, change_threshold=8.0)
        estimator.change_threshold = 8.0  # at run time too
    messages = [str(w.message) for w in caught if issubclass(w.category, FalseAlarmWarning)]
    assert len(messages) == (2 if warned else 0)
    if warned:
        assert f'p = {outputs} outputs and a 20-sample window' in messages[0]
        assert f'take about {suggested:.3g}' in messages[0]
        assert [w.filename for w in caught] == [__file__] * 2  # the lines that set it
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        estimator.change_threshold = suggested  # the suggestion does not warn


def test_a_warm_start_fit_on_a_worker_leaves_other_threads_warnings_alone():
    """The fit runs on fit_executor's thread in real time; silencing its own warnings
    must not change the process-wide filters the other threads warn through."""
    import threading
    import time
    import warnings

    from blockroots_ros.core.armax_warm_start import warm_start_fit
    data = example2_data(np.random.default_rng(4), samples=1500)
    started, fitted = threading.Event(), []

    def fit():
        started.set()
        fitted.append(warm_start_fit(data.y, data.u, 2, 1.0))

    filters = list(warnings.filters)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        worker = threading.Thread(target=fit)
        worker.start()
        started.wait()
        time.sleep(0.05)  # inside the fit (about a second here)
        busy = worker.is_alive()
        warnings.warn('from the main thread during the fit', UserWarning, stacklevel=1)
        worker.join()
    assert busy and fitted[0] is not None
    assert [str(item.message) for item in caught] == ['from the main thread during the fit']
    assert warnings.filters == filters
