import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from blockroots_ros.core import NonFiniteError, ParameterError, ShapeError, example2_model
from blockroots_ros.core import relative_parameter_error
from blockroots_ros.core import spectral_radius
from blockroots_ros.core.paper_examples import example1_jet, example3_robot
from blockroots_ros.core.plant_variants import robot_variant
from blockroots_ros.core.plants import armax_example, jet, two_link_robot
from blockroots_ros.core.realization import frequency_response, hinf_norm
from blockroots_ros.core.state_space_plant import PlantSwitch, noise_for_snr


def printed_robot_response(points=512):
    robot = example3_robot()
    z = np.exp(1j * np.linspace(0, np.pi, points))
    return np.array([sum(robot.N[i] * w ** (3 - i) for i in range(4)) / np.polyval(
        robot.delta, w) for w in z])


def test_robot_is_a_4_state_realisation_within_1_percent():
    plant = two_link_robot(uncertainty=0.0)
    assert (plant.n, plant.m, plant.p) == (4, 2, 2)
    printed = printed_robot_response()
    ours = frequency_response(plant.A, plant.B, plant.C)
    error = hinf_norm(ours - printed) / hinf_norm(printed)
    print(f'4-state realisation: |H - H_printed|_inf / |H_printed|_inf = {error:.4f}')
    assert error < 0.01


@pytest.mark.parametrize('uncertainty', [0.01, 0.04])
def test_robot_uncertainty_is_the_requested_fraction(uncertainty):
    nominal = two_link_robot(uncertainty=0.0)
    perturbed = two_link_robot(seed=3, uncertainty=uncertainty)
    base = frequency_response(nominal.A, nominal.B, nominal.C)
    delta = frequency_response(perturbed.A, perturbed.B, perturbed.C) - base
    assert hinf_norm(delta) / hinf_norm(base) == pytest.approx(uncertainty, rel=1e-3)


def test_plants_are_seeded_and_deterministic():
    def outputs(seed):
        plant = two_link_robot(seed=seed)
        values = []
        for k in range(50):
            values.append(plant.output())
            plant.step([np.sin(k), np.cos(k)])
        return np.array(values)
    np.testing.assert_array_equal(outputs(4), outputs(4))
    assert not np.allclose(outputs(4), outputs(5))


@pytest.mark.parametrize('make', [two_link_robot, jet, armax_example])
def test_innovations_model_whitens_the_plant(make):
    plant = make(seed=2)
    model = plant.innovations_model()
    rng = np.random.default_rng(0)
    u = rng.standard_normal((4000, plant.m))
    y = plant.run(u)
    residuals = model.residuals(y, u)[200:]
    np.testing.assert_allclose(np.cov(residuals.T), model.noise_cov, rtol=0.1,
                               atol=0.1 * np.abs(model.noise_cov).max())
    lag_one = residuals[1:].T @ residuals[:-1] / residuals.shape[0]
    assert np.abs(lag_one).max() < 0.1 * np.abs(model.noise_cov).max()
    assert model.is_minimum_phase()


def test_run_is_the_open_loop_of_output_and_step():
    u = np.random.default_rng(3).standard_normal((50, 2))
    plant, twin = jet(seed=4), jet(seed=4)
    expected = []
    for control in u:
        expected.append(twin.output())
        twin.step(control)
    np.testing.assert_array_equal(plant.run(u), np.array(expected))
    assert plant.k == 50
    with pytest.raises(ShapeError, match=r'u must have shape \(N, 2\)'):
        plant.run(np.zeros((5, 3)))
    with pytest.raises(ShapeError, match=r'u must have shape \(2,\), got \(1, 2\)'):
        plant.step(np.zeros((1, 2)))
    with pytest.raises(NonFiniteError, match='u holds 1 NaN or Inf'):
        plant.step([0.0, np.nan])
    assert plant.k == 50  # a refused input does not step the plant


def test_armax_example_is_example2():
    plant = armax_example()
    assert relative_parameter_error(example2_model().theta,
                                    plant.innovations_model().theta) < 1e-20


def test_jet_is_zero_order_hold():
    example = example1_jet()
    plant = jet(dt=0.1)
    A, B, *_ = scipy.signal.cont2discrete((example.A, example.B, example.C, np.zeros((2, 2))),
                                          0.1, method='zoh')
    np.testing.assert_allclose(plant.A, A, atol=1e-12)
    np.testing.assert_allclose(plant.B, B, atol=1e-12)


def test_schedule_switches_to_the_variants():
    plant = two_link_robot(schedule=['unstable@10', 'nonminimum_phase@20'])
    assert spectral_radius(plant.innovations_model(0).A) < 1
    assert spectral_radius(plant.innovations_model(15).A) == pytest.approx(1.03, abs=1e-9)
    model = plant.innovations_model(25)
    zeros = np.linalg.eigvals(-np.linalg.solve(model.B[0], model.B[1]))
    assert np.abs(zeros).max() == pytest.approx(1.3, abs=1e-9)
    for _ in range(12):
        plant.step([0.0, 0.0])
    assert plant.regime.label == 'unstable'


def test_variant_rejects_unknown_kind():
    plant = two_link_robot()
    with pytest.raises(ValueError, match="'unstable', 'unstable_real' or 'nonminimum_phase'"):
        robot_variant(plant.A, plant.B, plant.C, 'faster')


def test_unstable_real_variant_moves_only_the_largest_real_pole():
    plant = two_link_robot()
    A, B, C = robot_variant(plant.A, plant.B, plant.C, 'unstable_real')
    before = np.linalg.eigvals(plant.A)
    real = before[np.abs(before.imag) < 1e-12].real
    expected = np.concatenate([before[before != real.max()], [1.02]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(expected),
                               atol=1e-10)
    np.testing.assert_array_equal(B, plant.B)
    np.testing.assert_array_equal(C, plant.C)
    # the references of Fig. 5 stay within the robot's 20 N m: u = G(1)^-1 r
    dc_gain = C @ np.linalg.solve(np.eye(4) - A, B)
    assert np.abs(np.linalg.solve(dc_gain, [0.5, 0.25])).max() < 1.0
    rotation = np.array([[0.9, -0.3], [0.3, 0.9]])
    with pytest.raises(ValueError, match='needs a plant with a real pole'):
        robot_variant(rotation, np.eye(2), np.eye(2), 'unstable_real')


def test_switch_steps_must_increase():
    plant = two_link_robot()
    with pytest.raises(ValueError, match='increasing'):
        type(plant)(plant.A, plant.B, plant.C, plant.G, plant.H, 0.05,
                    schedule=[PlantSwitch(5), PlantSwitch(5)])


def test_frequency_response_checks_its_system():
    from blockroots_ros.core import ParameterError

    plant = jet()
    response = frequency_response(plant.A, plant.B, plant.C, points=3)
    assert response.shape == (3, 2, 2)
    np.testing.assert_allclose(response[0], plant.C @ np.linalg.solve(
        np.eye(4) - plant.A, plant.B), rtol=1e-12)  # w = 0: the DC gain
    with pytest.raises(ShapeError, match=r'B must have shape \(4, any\), got \(3, 2\)'):
        frequency_response(plant.A, plant.B[:3], plant.C)
    with pytest.raises(ParameterError, match='points must be an integer of at least 2'):
        frequency_response(plant.A, plant.B, plant.C, points=1)


@pytest.mark.parametrize('snr_db', [20.0, 30.0, 60.0])
@pytest.mark.parametrize('process_fraction', [0.0, 0.5, 1.0])
def test_noise_for_snr_gives_the_ratio_on_every_output(snr_db, process_fraction):
    """Output variance from unit white inputs over that from G eps and H eps is the SNR."""
    plant = jet()
    A, B, C = plant.A, plant.B, plant.C
    G, H = noise_for_snr(A, B, C, snr_db, process_fraction)
    signal = np.diag(C @ scipy.linalg.solve_discrete_lyapunov(A, B @ B.T) @ C.T)
    process = np.diag(C @ scipy.linalg.solve_discrete_lyapunov(A, G @ G.T) @ C.T)
    noise = process + np.diag(H @ H.T)
    np.testing.assert_allclose(10 * np.log10(signal / noise), snr_db, rtol=0, atol=1e-9)
    # the process share is at most process_fraction on every output, and reached on one
    np.testing.assert_array_less(process / noise, process_fraction + 1e-12)
    np.testing.assert_allclose(np.max(process / noise), process_fraction, rtol=0, atol=1e-12)


def test_noise_for_snr_refuses_an_unstable_plant():
    plant = jet()
    with pytest.raises(ParameterError, match='unstable'):
        noise_for_snr(1.05 * np.eye(4), plant.B, plant.C, 30.0, 0.5)


SNR_MESSAGE = r'snr_db must be a number of dB in \[-20, 120\]'


@pytest.mark.parametrize('make, keyword, value, message', [
    (two_link_robot, 'seed', None, r'seed must be a non-negative integer \(every plant is '
                                   r'seeded\), got None'),
    (two_link_robot, 'seed', 2.5, 'seed must be a non-negative integer'),
    (jet, 'seed', True, 'seed must be a non-negative integer'),
    (armax_example, 'seed', -1, 'seed must be a non-negative integer'),
    (two_link_robot, 'snr_db', '30', f"{SNR_MESSAGE}, got '30'"),
    (jet, 'snr_db', float('inf'), f'{SNR_MESSAGE}, got inf'),
    (armax_example, 'snr_db', True, f'{SNR_MESSAGE}, got True'),
    (two_link_robot, 'snr_db', 1e300, f'{SNR_MESSAGE}, got 1e\\+300'),
    (jet, 'snr_db', 120.5, f'{SNR_MESSAGE}, got 120.5'),
    (armax_example, 'snr_db', -21, f'{SNR_MESSAGE}, got -21'),
    (two_link_robot, 'uncertainty', '0.04', r'uncertainty must be a number in \[0, 0.5\)'),
    (two_link_robot, 'uncertainty', 0.5, r'uncertainty must be a number in \[0, 0.5\), got 0.5'),
    (jet, 'dt', '0.05', "dt must be a positive number of seconds, got '0.05'"),
    (jet, 'dt', 0.0, 'dt must be a positive number of seconds, got 0.0'),
    (jet, 'process_fraction', 1.5, r'process_fraction must be a number in \[0, 1\], got 1.5'),
])
def test_a_plant_refuses_settings_of_the_wrong_kind_or_range(make, keyword, value, message):
    with pytest.raises(ParameterError, match=f'^{message}'):
        make(**{keyword: value})


@pytest.mark.parametrize('snr_db', [True, '20', float('nan'), None])
def test_example2_data_refuses_an_snr_that_is_not_a_number_of_db(snr_db):
    from blockroots_ros.core import example2_data
    with pytest.raises(ParameterError, match=f'^{SNR_MESSAGE}, got '):
        example2_data(np.random.default_rng(0), snr_db=snr_db)


def test_a_plant_reset_keeps_its_seed_or_takes_a_valid_new_one():
    plant = two_link_robot(seed=np.int64(3))
    assert plant.seed == 3 and type(plant.seed) is int
    plant.reset()
    assert plant.seed == 3
    with pytest.raises(ParameterError, match=r'seed must be a non-negative integer .*, got 1.5'):
        plant.reset(1.5)
    assert plant.seed == 3


def _two_link_arm(**options):
    from blockroots_ros.core.arm import two_link_arm
    return two_link_arm(**options)


@pytest.mark.parametrize('make, options', [
    (two_link_robot, {'schedule': ['unstable_real@20']}),
    (jet, {}),
    (armax_example, {}),
    (_two_link_arm, {}),
], ids=['two_link_robot', 'jet', 'armax_example', 'two_link_arm'])
def test_scaling_the_noise_gives_the_plant_of_the_other_snr(make, options):
    """``set_noise_scale`` is how the plant node changes ``snr_db`` at run time: 30 dB
    scaled by ``10^(-10/20)`` is the plant made at 40 dB, in every regime."""
    scaled = make(snr_db=30.0, seed=4, **options)
    scaled.set_noise_scale(10.0 ** (-(40.0 - 30.0) / 20.0))
    made = make(snr_db=40.0, seed=4, **options)
    np.testing.assert_allclose(scaled.H, made.H, rtol=1e-12, atol=0)
    for step in range(40):  # across the switch at step 20
        if step in (0, 30):
            ours, theirs = scaled.innovations_model(), made.innovations_model()
            np.testing.assert_allclose(ours.theta, theirs.theta, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(ours.noise_cov, theirs.noise_cov, rtol=0,
                                       atol=1e-9 * np.abs(theirs.noise_cov).max())
        u = np.full(scaled.m, 0.1)
        scaled.step(u)
        made.step(u)
        np.testing.assert_allclose(scaled.output(), made.output(), rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize('factor', [0.0, -1.0, float('nan')])
def test_a_noise_scale_that_is_not_positive_is_refused(factor):
    plant = two_link_robot()
    H = plant.H.copy()
    with pytest.raises(ParameterError, match='factor must be positive'):
        plant.set_noise_scale(factor)
    np.testing.assert_array_equal(plant.H, H)


def test_a_state_that_would_overflow_raises_and_the_plant_does_not_step():
    from blockroots_ros.core import DivergedError
    plant = two_link_robot(seed=0)  # its A has rows of |A| summing past 1: A x overflows
    plant.x = np.full(plant.n, 1e308)
    before, output = plant.x.copy(), plant.output()
    with pytest.raises(DivergedError, match=rf'{plant.name}: the state overflowed at step 0 '
                       r'\(\|x\| was 1e\+308\): the loop diverged'):
        plant.step(np.zeros(plant.m))
    np.testing.assert_array_equal(plant.x, before)
    np.testing.assert_array_equal(plant.output(), output)
    assert plant.k == 0
