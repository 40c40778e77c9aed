"""A nonlinear two-link planar arm: full rigid-body dynamics, gravity and friction.

``M(q) q'' + C(q, q') q' + g(q) + F_v q' = tau`` for two uniform links hanging in
a vertical plane (angles from the downward vertical, the second relative to
the first), the equations of the two-link planar arm in Spong, Hutchinson and
Vidyasagar, *Robot Modeling and Control* (Wiley, 2006), Sec. 7.4, with viscous
joint friction added. Parameters (our choice, documented in :data:`ARM`):
``m1 = m2 = 1 kg``, ``l1 = l2 = 0.5 m``, centres of mass at ``l/2``, rod inertias
``m l^2 / 12``, ``g = 9.81 m/s^2``, friction ``0.2 N m s/rad``.

The plant holds ``theta1 = 45 deg, theta2 = 30 deg`` with the gravity torque
``g(q0)``, where ``theta1`` is link 1's angle and ``theta2`` link 2's absolute angle,
both from the downward vertical (so Spong's relative joint angle is
``theta2 - theta1 = -15 deg``; with a relative 30 deg, link 2 would hang at 75 deg
and need 97 % of the most torque gravity allows, leaving no room to excite it).
Its inputs are the joint-torque deviations, its outputs the deviations of
``theta1, theta2``, sampled every 0.05 s (zero-order hold; RK4, 10 sub-steps).
"""

from types import SimpleNamespace
from typing import Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .armax import ArmaxModel
from .exceptions import DivergedError, ParameterError
from .state_space_plant import StateSpacePlant, innovations_armax, noise_for_snr, zero_order_hold
from .validation import as_real_array

__all__ = ['ARM', 'arm_dynamics', 'linearize_arm', 'compare_with_example3', 'TwoLinkArm',
           'two_link_arm']

ARM = SimpleNamespace(m1=1.0, m2=1.0, l1=0.5, l2=0.5, gravity=9.81, friction=0.2,
                      q0=np.radians([45.0, -15.0]), sample_time=0.05, substeps=10)
#: theta = OUTPUT q: theta1 = q1, theta2 = q1 + q2 (link 2's absolute angle)
OUTPUT = np.array([[1.0, 0.0], [1.0, 1.0]])


def _mass_coriolis_gravity(q, dq, p=ARM):
    lc1, lc2 = p.l1 / 2, p.l2 / 2
    inertia1, inertia2 = p.m1 * p.l1 ** 2 / 12, p.m2 * p.l2 ** 2 / 12
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    d11 = p.m1 * lc1 ** 2 + p.m2 * (p.l1 ** 2 + lc2 ** 2 + 2 * p.l1 * lc2 * c2) + inertia1 + \
        inertia2
    d12 = p.m2 * (lc2 ** 2 + p.l1 * lc2 * c2) + inertia2
    d22 = p.m2 * lc2 ** 2 + inertia2
    mass = np.array([[d11, d12], [d12, d22]])
    h = -p.m2 * p.l1 * lc2 * s2
    coriolis = np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])
    # hanging arm: potential -m g lc cos(q), so g(q) = dV/dq
    gravity = np.array([
        (p.m1 * lc1 + p.m2 * p.l1) * p.gravity * np.sin(q[0])
        + p.m2 * lc2 * p.gravity * np.sin(q[0] + q[1]),
        p.m2 * lc2 * p.gravity * np.sin(q[0] + q[1])])
    return mass, coriolis, gravity


def arm_dynamics(state: NDArray, torque: NDArray, p: SimpleNamespace = ARM) -> NDArray:
    """``d/dt [q, q']`` for absolute torques ``tau``.

    Parameters
    ----------
    state : (4,) ndarray
        ``[q1, q2, q1', q2']``, rad and rad/s.
    torque : (2,) ndarray
        Joint torques, N m (absolute, not deviations).
    p : SimpleNamespace
        The arm's masses, lengths, inertias and gravity (:data:`ARM`).

    Returns
    -------
    (4,) ndarray
    """
    q, dq = state[:2], state[2:]
    mass, coriolis, gravity = _mass_coriolis_gravity(q, dq, p)
    ddq = np.linalg.solve(mass, torque - coriolis @ dq - gravity - p.friction * dq)
    return np.concatenate([dq, ddq])


def hold_torque(p: SimpleNamespace = ARM) -> NDArray:
    """The torque that holds ``q0`` at rest: ``g(q0)``."""
    return _mass_coriolis_gravity(p.q0, np.zeros(2), p)[2]


def _step(state, torque, p=ARM):
    h = p.sample_time / p.substeps
    for _ in range(p.substeps):
        k1 = arm_dynamics(state, torque, p)
        k2 = arm_dynamics(state + 0.5 * h * k1, torque, p)
        k3 = arm_dynamics(state + 0.5 * h * k2, torque, p)
        k4 = arm_dynamics(state + h * k3, torque, p)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def linearize_arm(p: SimpleNamespace = ARM
                  ) -> Tuple[NDArray, NDArray, NDArray, NDArray]:
    """Continuous ``(A, B)`` at ``q0`` (central differences) and the ZOH ``(A_d, B_d)``.

    Parameters
    ----------
    p : SimpleNamespace
        The arm's parameters (:data:`ARM`), with its operating point ``q0`` and
        ``sample_time``.

    Returns
    -------
    A : (4, 4) ndarray
    B : (4, 2) ndarray
    A_d : (4, 4) ndarray
    B_d : (4, 2) ndarray
    """
    base = np.concatenate([p.q0, np.zeros(2)])
    torque = hold_torque(p)
    A = np.zeros((4, 4))
    B = np.zeros((4, 2))
    for i in range(4):
        step = np.zeros(4)
        step[i] = 1e-6
        A[:, i] = (arm_dynamics(base + step, torque, p) - arm_dynamics(base - step, torque, p)) \
            / 2e-6
    for i in range(2):
        step = np.zeros(2)
        step[i] = 1e-6
        B[:, i] = (arm_dynamics(base, torque + step, p) - arm_dynamics(base, torque - step, p)) \
            / 2e-6
    A_d, B_d = zero_order_hold(A, B, p.sample_time)
    return A, B, A_d, B_d


def compare_with_example3() -> dict:
    """Poles and DC gains of the arm's linearisation beside Example 3's ``N(z)/Delta(z)``."""
    from .paper_examples import example3_robot
    robot = example3_robot()
    _, _, A_d, B_d = linearize_arm()
    C = np.hstack([OUTPUT, np.zeros((2, 2))])
    return {
        'arm_poles': np.linalg.eigvals(A_d),
        'example3_poles': np.roots(robot.delta),
        'arm_dc_gain': C @ np.linalg.solve(np.eye(4) - A_d, B_d),
        'example3_dc_gain': robot.N.sum(axis=0) / np.polyval(robot.delta, 1.0),
    }


class TwoLinkArm(StateSpacePlant):
    """The nonlinear arm behind the :class:`StateSpacePlant` interface.

    ``A, B, C`` (and :meth:`innovations_model`) are those of the linearisation at
    ``q0``, so ``xi`` measures the linear part; :meth:`step` integrates the
    nonlinear dynamics. Noise: torque disturbances and angle measurement noise
    sized to ``snr_db`` on the linearisation.
    """

    def __init__(self, seed: int = 0, snr_db: float = 30.0, process_fraction: float = 0.5,
                 params: SimpleNamespace = ARM):
        self.params = params
        _, _, A_d, B_d = linearize_arm(params)
        C = np.hstack([OUTPUT, np.zeros((2, 2))])
        G, H = noise_for_snr(A_d, B_d, C, snr_db, process_fraction)
        self._torque_noise = G[:, :2]  # G = [sigma_w B_d, 0]
        super().__init__(A_d, B_d, C, G, H, dt=params.sample_time, seed=seed,
                         name='two_link_arm', input_names=['tau1', 'tau2'],
                         output_names=['theta1', 'theta2'])
        self._sigma_w = float(np.sqrt(np.sum(G[:, :2] ** 2) / np.sum(B_d ** 2)))

    def set_noise_scale(self, factor: float) -> None:
        """Scale the torque disturbance and the measurement noise by ``factor``.

        Parameters
        ----------
        factor : float
            Positive.
        """
        super().set_noise_scale(factor)
        self._sigma_w *= factor

    def reset(self, seed: Optional[int] = None) -> None:
        """Back to rest at ``q0``.

        Parameters
        ----------
        seed : int, optional
            A new seed for the noise; the plant's own by default.
        """
        super().reset(seed)
        self.physical = np.concatenate([self.params.q0, np.zeros(2)])
        self.x = np.zeros(4)

    def output(self) -> NDArray[np.float64]:
        """Deviations of ``theta1, theta2`` from the operating point, plus measurement noise."""
        return OUTPUT @ (self.physical[:2] - self.params.q0) + self.H @ self._noise

    def step(self, u: ArrayLike) -> None:
        """Apply the torque deviation ``u(k)`` (plus the torque disturbance) for one sample.

        Parameters
        ----------
        u : (2,) array_like
            Finite torque deviations about the holding torques, N m.

        Raises
        ------
        DivergedError
            If the integration overflows (a loop that diverged); the arm does not step.
        """
        control = as_real_array('u', u, (2,))
        disturbance = self._sigma_w * self._noise[:2]
        torque = hold_torque(self.params) + control + disturbance
        with np.errstate(over='ignore', invalid='ignore'):
            physical = _step(self.physical, torque, self.params)
        if not np.all(np.isfinite(physical)):
            raise DivergedError(f'{self.name}: the arm simulation overflowed at step {self.k} '
                                f'(joint speeds were {self.physical[2:]}): the loop diverged')
        self.physical = physical
        self.x = np.concatenate([self.physical[:2] - self.params.q0, self.physical[2:]])
        self._noise = self._rng.standard_normal(self.G.shape[1])
        self.k += 1


def two_link_arm(seed: int = 0, snr_db: float = 30.0, schedule: Sequence = ()) -> TwoLinkArm:
    """The nonlinear two-link arm plant (see the module doc).

    Parameters
    ----------
    seed : int
        Seeds the noise.
    snr_db : float
        Per output, sized on the linearisation against unit white torques.
    schedule : sequence
        Must be empty: the nonlinear arm has no switches.

    Returns
    -------
    TwoLinkArm

    Raises
    ------
    ParameterError
        For a non-empty ``schedule``.
    """
    if schedule:
        raise ParameterError('the two_link_arm plant has no schedule')
    return TwoLinkArm(seed=seed, snr_db=snr_db)


def linear_model(plant: TwoLinkArm) -> ArmaxModel:
    """The innovations ARMAX of the arm's linearisation (the 'linear part')."""
    return innovations_armax(plant.A, plant.B, plant.C, *plant.noise_covariances, plant.dt)
