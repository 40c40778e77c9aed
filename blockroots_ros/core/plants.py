"""The example plants of the paper, seeded and deterministic (no ROS).

Each is a :class:`~blockroots_ros.core.state_space_plant.StateSpacePlant`, whose
"true" model for identification is its own innovations-form ARMAX
(:meth:`~blockroots_ros.core.state_space_plant.StateSpacePlant.innovations_model`).

Plants:

* :func:`two_link_robot` -- Example 3's transfer matrix ``N(z) / Delta(z)``,
  T = 0.05 s (Hendricks, Jannerup and Sorensen, 2008), realised with 4 states,
  plus the uncertainty ``delta H`` (4 % of ``H`` by default).
* :func:`jet` -- Example 1's continuous model (Stevens and Lewis, 2003), sampled
  by zero-order hold.
* :func:`armax_example` -- Example 2's ARMAX process.
* :func:`~blockroots_ros.core.arm.two_link_arm` -- a nonlinear two-link arm.
* :func:`~blockroots_ros.core.plant_files.plant_from_config` /
  :func:`~blockroots_ros.core.plant_files.load_plant_file` -- a user's plant from
  a dictionary or YAML file, as ``A, B, C`` or as ARMAX coefficients
  (:mod:`~blockroots_ros.core.plant_files`).

:func:`make_plant` builds any of them by name. Their schedules of switches are read by
:func:`~blockroots_ros.core.plant_variants.schedule_switch`.
"""

from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .armax import ArmaxModel
from .canonical_forms import block_observable_form, observable_form_coefficients
from .exceptions import ParameterError
from .paper_examples import example1_jet, example2_armax, example3_robot
from .plant_variants import schedule_switch
from .realization import frequency_response, hinf_norm, ho_kalman, markov_parameters
from .state_space_plant import StateSpacePlant, check_seed, noise_for_snr, zero_order_hold
from .validation import check_instance, check_number, check_snr

__all__ = [
    'PLANT_NAMES',
    'make_plant',
    'two_link_robot',
    'jet',
    'armax_example',
    'armax_plant',
]

PLANT_NAMES = ('two_link_robot', 'jet', 'armax_example', 'two_link_arm')


# -------------------------------------------------------------------- the plants

def _robot_nominal():
    robot = example3_robot()
    markov = markov_parameters(robot.N, robot.delta, 200)
    realization = ho_kalman(markov, 4)
    return block_observable_form(realization.A, realization.B, realization.C)


def _scaled_perturbation(A, B, C, direction, relative: float):
    """Perturb the ARMAX coefficients along ``direction`` so that |dH|_inf = relative |H|_inf."""
    outputs = C.shape[0]
    degree = A.shape[0] // outputs
    nominal = frequency_response(A, B, C)
    reference = hinf_norm(nominal)
    a_coefficients = observable_form_coefficients(A, outputs)
    b_coefficients = B.reshape(degree, outputs, -1)[::-1]
    da, db = direction

    def build(scale):
        stack_a = a_coefficients * (1 + scale * da)
        stack_b = b_coefficients * (1 + scale * db)
        from .canonical_forms import observable_realization
        return observable_realization(stack_a, stack_b)

    def error(scale):
        form = build(scale)
        return hinf_norm(frequency_response(form.A, form.B, form.C) - nominal) / reference

    low, high = 0.0, 1.0
    while error(high) < relative and high < 1e3:
        high *= 2.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        if error(middle) < relative:
            low = middle
        else:
            high = middle
    form = build(low)
    return form.A, form.B, form.C


def two_link_robot(seed: int = 0, snr_db: float = 30.0, uncertainty: float = 0.04,
                   process_fraction: float = 0.5,
                   schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """Example 3's two-link robot, linearised at theta1 = 45 deg, theta2 = 30 deg, T = 0.05 s.

    The printed ``H(z) = (N_1 z^3 + ... + N_4) / Delta(z)`` has, with its
    4-decimal coefficients, McMillan degree 8 (every root of ``Delta`` twice).
    It is realised with 4 states by Ho-Kalman on 200 Markov parameters, which
    keeps it within 0.9 % of ``H`` in the H-infinity norm, and put in block
    observable form. The uncertainty ``delta H`` then scales the ARMAX
    coefficients by ``1 + s d`` along a seeded random direction ``d``, with
    ``s`` chosen so that ``|delta H|_inf = uncertainty |H|_inf``.

    Inputs are the joint torques, outputs the two joint-angle deviations.

    Parameters
    ----------
    seed : int
        Seeds both the uncertainty and the noise.
    snr_db : float
        Per output, against a unit-variance white torque on both joints.
    uncertainty : float
        ``|delta H|_inf / |H|_inf``; 0 for the nominal model.
    process_fraction : float
        Share of the noise variance from torque disturbances (the rest is
        measurement noise).
    schedule : sequence of PlantSwitch or str
        Switches; the strings ``'unstable@K'`` and ``'nonminimum_phase@K'``
        switch to :func:`robot_variant` at step ``K``.
    """
    uncertainty = check_number('uncertainty', uncertainty, 'a number in [0, 0.5)',
                               lambda number: 0.0 <= number < 0.5)
    nominal = _robot_nominal()
    A, B, C = nominal.A, nominal.B, nominal.C
    rng = np.random.default_rng(check_seed(seed))
    direction = (rng.uniform(-1, 1, size=(2, 2, 2)), rng.uniform(-1, 1, size=(2, 2, 2)))
    if uncertainty > 0:
        A, B, C = _scaled_perturbation(A, B, C, direction, uncertainty)
    G, H = noise_for_snr(A, B, C, snr_db, process_fraction)
    switches = [schedule_switch(item, A, B, C) for item in schedule]
    return StateSpacePlant(A, B, C, G, H, dt=0.05, seed=seed, schedule=switches,
                           name='two_link_robot', input_names=['tau1', 'tau2'],
                           output_names=['theta1', 'theta2'])


def jet(seed: int = 0, snr_db: float = 30.0, dt: float = 0.05, process_fraction: float = 0.5,
        schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """Example 1's jet (Mach 0.8, 40,000 ft; Stevens and Lewis, 2003), ZOH at ``dt``.

    States (beta, yaw rate, roll rate, bank angle), inputs (rudder, aileron).

    Parameters
    ----------
    seed : int
        Seeds the noise.
    snr_db : float
        Per output, against a unit-variance white input on both surfaces.
    dt : float
        The sample time, seconds.
    process_fraction : float
        Share of each output's noise variance (at most) from process noise entering
        with the inputs; the rest is measurement noise.
    schedule : sequence of PlantSwitch or str
        Switches such as ``'nonminimum_phase@1500'`` (:func:`robot_variant`).

    Returns
    -------
    StateSpacePlant
    """
    model = example1_jet()
    A, B = zero_order_hold(model.A, model.B, dt)
    G, H = noise_for_snr(A, B, model.C, snr_db, process_fraction)
    switches = [schedule_switch(item, A, B, model.C) for item in schedule]
    return StateSpacePlant(A, B, model.C, G, H, dt=dt, seed=seed, schedule=switches, name='jet',
                           input_names=['rudder', 'aileron'], output_names=['y1', 'y2'])


def armax_plant(model: ArmaxModel, noise_cov: NDArray, seed: int, name: str,
                schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """An ARMAX process as a plant: its innovations form driven by white innovations.

    Parameters
    ----------
    model : ArmaxModel
        With ``D`` minimum phase.
    noise_cov : (p, p) ndarray
        The innovations covariance, positive definite.
    seed : int
        Seeds the innovations.
    name : str
        The plant's name in reports.
    schedule : sequence of PlantSwitch, str or mapping
        Switches (:func:`~blockroots_ros.core.plant_variants.schedule_switch`).

    Returns
    -------
    StateSpacePlant
        With ``G = L_o chol(noise_cov)``, ``H = chol(noise_cov)`` and the model's ``dt``.
    """
    check_instance('model', model, ArmaxModel)
    form = model.innovations_form()
    root = np.linalg.cholesky(noise_cov)
    switches = [schedule_switch(item, form.A_o, form.B_o, form.C_o) for item in schedule]
    return StateSpacePlant(form.A_o, form.B_o, form.C_o, form.L_o @ root, root, dt=model.dt,
                           seed=seed, schedule=switches, name=name)


def armax_example(seed: int = 0, snr_db: float = 20.0,
                  schedule: Sequence[Any] = ()) -> StateSpacePlant:
    """Example 2's ARMAX process as an innovations-form plant, at ``snr_db`` per output.

    The innovations covariance is diagonal and sized as in :func:`example2_data`
    (against a unit-amplitude PRBS on both inputs).

    Parameters
    ----------
    seed : int
        Seeds the innovations.
    snr_db : float
        Per output.
    schedule : sequence of PlantSwitch or str
        Switches (:func:`robot_variant` kinds, ``'<kind>@<step>'``).

    Returns
    -------
    StateSpacePlant
        With ``dt = 1`` s, as the example's.
    """
    from .armax_data import simulate_armax_snr
    from .signals import prbs

    snr_db = check_snr(snr_db)
    example = example2_armax()
    model = ArmaxModel(example.A, example.B, example.D)
    sizing = simulate_armax_snr(model, prbs(4000, 2, np.random.default_rng(0)), snr_db,
                                np.random.default_rng(0))
    return armax_plant(model, sizing.model.noise_cov, seed, 'armax_example', schedule)


def make_plant(name: str, **options) -> StateSpacePlant:
    """Build a plant by name (:data:`PLANT_NAMES`) or from a YAML file path.

    Parameters
    ----------
    name : str
        ``'two_link_robot'``, ``'jet'``, ``'armax_example'``, ``'two_link_arm'``, or
        a ``.yaml``/``.yml`` plant file (:func:`load_plant_file`).
    **options
        Passed on to the builder (``seed``, ``snr_db``, ``schedule``, ...).

    Returns
    -------
    StateSpacePlant

    Raises
    ------
    ParameterError
        For an unknown name.
    """
    check_instance('name', name, str)
    from .arm import two_link_arm
    builders = {'two_link_robot': two_link_robot, 'jet': jet, 'armax_example': armax_example,
                'two_link_arm': two_link_arm}
    if name in builders:
        return builders[name](**options)
    if name.endswith(('.yaml', '.yml')):
        from .plant_files import load_plant_file
        return load_plant_file(name, **options)
    raise ParameterError(f'unknown plant {name!r}; choose one of {", ".join(PLANT_NAMES)} '
                         'or give a .yaml file')
