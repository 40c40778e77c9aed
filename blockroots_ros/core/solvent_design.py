"""Choosing solvents for given eigenvalues: the freedom of Section 4.2, used for small gains.

The same closed-loop eigenvalues can be assigned by many sets of solvents; the
latent vectors (and the grouping of eigenvalues into solvents) decide the
feedback gain. :func:`minimum_gain_solvents` picks them to minimise
``|K_FB|_F`` for a given model, which keeps the control effort and the noise
fed back small. It starts from the plant's own latent vectors
(Theorem 1: ``v_i = T_c1 V_i``), from unit vectors and, if given, from the
solvents in use, and refines with L-BFGS over the real parameters of the
latent vectors, on the exact gradient of the cost (:meth:`_GainEvaluator.cost`).
"""

import itertools
from typing import List, NamedTuple, Optional, Sequence, Tuple

import numpy as np
import scipy.optimize
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from .canonical_forms import _controllability_transform
from .exceptions import ConjugatePairError, DesignError, ShapeError
from .matrix_polynomial import VANDERMONDE_CONDITION_LIMIT, _vandermonde
from .solvents import _PAIR_TOLERANCE, check_conjugate_closed, group_eigenvalues
from .solvents import solvents_from_eigenvalues
from .validation import as_real_array, as_square_matrix, check_choice, check_integer

__all__ = ['SEARCH_STARTS', 'SolventChoice', 'minimum_gain_solvents', 'robust_solvents',
           'choose_solvents']

#: Random starts per grouping in a full search of :func:`minimum_gain_solvents`, besides
#: the unit-vector and plant starts and the solvents in use. The cost has many local
#: minima. On 40 models whose ``A, B`` coefficients are 1 % off the jet's own, the search
#: came within 1 % of the smallest gain found on 25, 30, 37 and 39 of them with 0, 1, 4
#: and 8 random starts (``benchmarks/solvent_search.py --perturbed 40 --starts 0 1 4 8``,
#: which also prints the time per search; README, *A full search takes four random
#: starts*).
SEARCH_STARTS = 4


class SolventChoice(NamedTuple):
    """Solvents chosen for a set of eigenvalues.

    Attributes
    ----------
    solvents : (l, m, m) ndarray
    gain_norm : float
        ``|K_FB|_F`` they give on the model they were chosen for.
    groups : list of (m,) ndarray
        The eigenvalues of each solvent.
    """

    solvents: NDArray
    gain_norm: float
    groups: List[NDArray]


def _is_complex(value: complex) -> bool:
    return abs(value.imag) > _PAIR_TOLERANCE * max(1.0, abs(value))


def _groupings(eigenvalues: NDArray, order: int, limit: int = 12) -> List[List[NDArray]]:
    """Distinct groupings into real solvents (conjugate pairs kept together), at most ``limit``."""
    units: List[List[complex]] = []
    used = [False] * eigenvalues.size
    for index, value in enumerate(eigenvalues):
        if used[index]:
            continue
        used[index] = True
        if _is_complex(value):
            partner = next(j for j in range(eigenvalues.size) if not used[j]
                           and abs(eigenvalues[j] - np.conj(value)) <= 1e-9 * max(1, abs(value)))
            used[partner] = True
            units.append([value, np.conj(value)])
        else:
            units.append([value])
    found: List[List[NDArray]] = []
    seen = set()

    def place(remaining, groups):
        if len(found) >= limit:
            return
        if not remaining:
            key = tuple(sorted(tuple(sorted(np.round(g, 12), key=lambda z: (z.real, z.imag)))
                               for g in groups))
            if key not in seen:
                seen.add(key)
                found.append([np.array(g, dtype=complex) for g in groups])
            return
        unit, rest = remaining[0], remaining[1:]
        for index, group in enumerate(groups):
            if len(group) + len(unit) <= order:
                groups[index] = group + unit
                place(rest, groups)
                groups[index] = group
            if not group:
                break  # empty groups are interchangeable

    place(units, [[] for _ in range(eigenvalues.size // order)])
    if not found:
        found.append(group_eigenvalues(eigenvalues, order))
    return found


def _vectors_from_parameters(group: NDArray, parameters: NDArray) -> NDArray:
    """Latent vectors from a real (m, m) matrix: a real root takes a column, a pair two (a, b)."""
    order = group.size
    columns = parameters.reshape(order, order)
    vectors = np.zeros((order, order), dtype=complex)
    k = 0
    while k < order:
        if _is_complex(group[k]):
            a, b = columns[:, k], columns[:, k + 1]
            vectors[:, k] = a + 1j * b
            vectors[:, k + 1] = a - 1j * b
            k += 2
        else:
            vectors[:, k] = columns[:, k]
            k += 1
    return vectors


def _canonical_group(group: NDArray) -> NDArray:
    """Order a group so that every complex pair is adjacent, upper half first."""
    ordered: List[complex] = []
    rest = list(group)
    while rest:
        value = rest.pop(0)
        if _is_complex(value):
            partner = min(range(len(rest)), key=lambda j: abs(rest[j] - np.conj(value)))
            rest.pop(partner)
            upper = value if value.imag > 0 else np.conj(value)
            ordered += [upper, np.conj(upper)]
        else:
            ordered.append(complex(value.real, 0.0))
    return np.array(ordered)


class _GainEvaluator:
    """``|K|_F`` for solvents on one model, with the controllability transform done once."""

    def __init__(self, A: NDArray, B: NDArray):
        self.m = B.shape[1]
        self.degree = A.shape[0] // self.m
        self.transform = _controllability_transform(A, B)
        self.inverse = np.linalg.inv(self.transform)
        controllable = self.inverse @ A @ self.transform
        self.last_row = controllable[-self.m:, :]  # -[A_l, ..., A_1]

    def _desired_row(self, solvents: NDArray) -> Tuple[NDArray, NDArray]:
        """``(V_R, [S_1^l ... S_l^l] V_R^-1)``: the last row that places ``solvents``."""
        vandermonde = _vandermonde(solvents, 'right')
        if np.linalg.cond(vandermonde) > VANDERMONDE_CONDITION_LIMIT:
            raise DesignError('singular Vandermonde')
        powers = np.concatenate([np.linalg.matrix_power(s, self.degree) for s in solvents], axis=1)
        # desired last row of A_c - B_c K_c is [S_1^l ... S_l^l] V_R^-1
        return vandermonde, np.linalg.solve(vandermonde.T, powers.T).T

    def gain(self, solvents: NDArray) -> NDArray:
        _, desired_row = self._desired_row(solvents)
        gain_c = self.last_row - desired_row  # eq. 45, in block controllable form
        return np.real_if_close(gain_c @ self.inverse, tol=1e6)

    def cost(self, groups: Sequence[NDArray], parameters: NDArray, balanced: bool
             ) -> Tuple[float, NDArray]:
        """The search's cost at ``parameters`` and its exact gradient.

        The cost is ``log |K|_F``, plus ``log cond(X)`` if ``balanced``, with ``X``
        the closed-loop eigenvectors scaled to unit length. ``X`` is built from the
        latent vectors (``x_i = T [v_i; lambda_i v_i; ...; lambda_i^(l-1) v_i]``, the
        eigenvectors of the block companion form that the solvents' right Vandermonde
        diagonalises), not by ``eig`` of ``A - B K``. The search used to take forward
        differences (L-BFGS-B's step of 1e-8): on the jet's path to its smallest gain
        they were off by up to a few percent of the gradient, and near the minimum by
        more than all of it; with ``eig`` in the cost they were noise. Where L-BFGS
        stopped then moved with the CPU's rounding (README, *The search follows the
        exact gradient*).

        Both gradients are adjoints: with ``G = dcost/dK``, the gain of eq. 45,
        ``K = (last_row - P V_R^-1) T^-1`` with ``P = [S_1^l ... S_l^l]``, gives
        ``dcost = -<Z, dP - R dV_R>`` (``Z = G T^-T V_R^-T``, ``R = P V_R^-1``); the
        powers of ``S_i`` pass that on to ``dS_i``, and ``S_i = X_i Lambda_i X_i^-1``
        (eq. 5) to the latent vectors, ``dS_i = (dX_i Lambda_i - S_i dX_i) X_i^-1``.

        Raises
        ------
        DesignError, ConjugatePairError, numpy.linalg.LinAlgError
            Where the parameters give no valid design.
        """
        vectors, solvents = _latent_solvents(groups, parameters)
        order, degree = self.m, self.degree
        vandermonde, desired_row = self._desired_row(solvents)
        gain = (self.last_row - desired_row) @ self.inverse  # eq. 45
        squared_norm = float(np.sum(np.abs(gain) ** 2))
        if not (np.isfinite(squared_norm) and squared_norm > 0):
            raise DesignError('no finite nonzero gain')
        value = 0.5 * np.log(squared_norm)
        adjoint = (gain / squared_norm) @ np.linalg.solve(vandermonde, self.inverse).T  # Z
        vandermonde_adjoint = desired_row.T @ adjoint  # R^T Z, against dV_R
        vector_gradients = []
        for index, solvent in enumerate(solvents):
            columns = slice(index * order, (index + 1) * order)
            powers = [np.eye(order, dtype=complex)]
            for _ in range(degree):
                powers.append(powers[-1] @ solvent)
            # cost against d(S^p): -Z_i for p = l (P), R^T Z blocks for p < l (V_R)
            by_power = [(degree, -adjoint[:, columns])]
            by_power += [(power, vandermonde_adjoint[power * order:(power + 1) * order, columns])
                         for power in range(1, degree)]
            solvent_gradient = np.zeros((order, order), dtype=complex)  # against dS_i
            for power, weight in by_power:
                for left in range(power):  # d(S^p) = sum_q S^q dS S^(p-1-q)
                    solvent_gradient += powers[left].T @ weight @ powers[power - 1 - left].T
            scaled = solvent_gradient @ np.linalg.inv(vectors[index]).T
            vector_gradients.append(scaled * groups[index] - solvent.T @ scaled)
        gradient = np.concatenate(vector_gradients, axis=1)  # against dX, (m, n)
        if balanced:
            condition, condition_gradient = self._eigenvector_condition(groups, vectors)
            value += condition
            gradient = gradient + condition_gradient
        return float(value), _parameter_gradient(groups, gradient)

    def _eigenvector_condition(self, groups: Sequence[NDArray], vectors: Sequence[NDArray]
                               ) -> Tuple[float, NDArray]:
        """``log cond(X)`` of the unit closed-loop eigenvectors, and its gradient against dX."""
        eigenvalues = np.concatenate(list(groups))
        latent = np.concatenate(list(vectors), axis=1)
        weights = np.stack([eigenvalues ** power for power in range(self.degree)])  # (l, n)
        companion = (weights[:, None, :] * latent[None, :, :]).reshape(latent.shape[1], -1)
        eigenvectors = self.transform @ companion
        lengths = np.linalg.norm(eigenvectors, axis=0)
        unit = eigenvectors / lengths
        left, singular, right = np.linalg.svd(unit)
        # d log(s_1 / s_n) = Re(u_1^H dN w_1) / s_1 - Re(u_n^H dN w_n) / s_n
        unit_gradient = (np.outer(left[:, 0].conj(), right[0].conj()) / singular[0]
                         - np.outer(left[:, -1].conj(), right[-1].conj()) / singular[-1])
        # through the unit scaling N_i = x_i / |x_i|
        along = np.real(np.sum(unit_gradient * unit, axis=0))
        eigenvector_gradient = (unit_gradient - along * unit.conj()) / lengths
        stacked = (self.transform.T @ eigenvector_gradient).reshape(self.degree, self.m, -1)
        gradient = np.einsum('pc,prc->rc', weights, stacked)  # through x_i = T [v_i; ...]
        return float(np.log(singular[0] / singular[-1])), gradient


def _latent_solvents(groups: Sequence[NDArray], parameters: NDArray
                     ) -> Tuple[List[NDArray], NDArray]:
    """``(latent vectors, solvents)`` for ``parameters``: ``S_i = X_i Lambda_i X_i^-1`` (eq. 5).

    The solvents stay complex (their imaginary parts are rounding); a solvent with
    more than rounding in them raises :class:`ConjugatePairError`.
    """
    order = groups[0].size
    vectors, stack = [], []
    for index, group in enumerate(groups):
        block = parameters[index * order * order:(index + 1) * order * order]
        latent = _vectors_from_parameters(group, block)
        vectors.append(latent)
        stack.append(np.linalg.solve(latent.T, (latent * group).T).T)
    solvents = np.array(stack)
    if np.abs(solvents.imag).max() > 1e-8 * max(1.0, np.abs(solvents).max()):
        raise ConjugatePairError('complex solvent')
    return vectors, solvents


def _solvents_for(groups: Sequence[NDArray], parameters: NDArray) -> NDArray:
    return _latent_solvents(groups, parameters)[1].real


def _parameter_gradient(groups: Sequence[NDArray], vector_gradient: NDArray) -> NDArray:
    """The gradient against the real parameters from ``G`` with ``dcost = Re <G, dX>``.

    A real root's column is a parameter column; a pair's ``a, b`` give the vectors
    ``a + i b`` and ``a - i b`` (see :func:`_vectors_from_parameters`).
    """
    order = groups[0].size
    blocks = []
    for index, group in enumerate(groups):
        weight = vector_gradient[:, index * order:(index + 1) * order]
        block = np.zeros((order, order))
        k = 0
        while k < order:
            if _is_complex(group[k]):
                block[:, k] = (weight[:, k] + weight[:, k + 1]).real
                block[:, k + 1] = (weight[:, k + 1] - weight[:, k]).imag
                k += 2
            else:
                block[:, k] = weight[:, k].real
                k += 1
        blocks.append(block.ravel())
    return np.concatenate(blocks)


def _start_from_solvents(solvents: NDArray, eigenvalues: NDArray):
    """``(groups, parameters)`` that rebuild ``solvents`` in :func:`_solvents_for`, or ``None``.

    ``None`` if their eigenvalues are not ``eigenvalues`` (the desired roots have
    changed since they were chosen) or a solvent is defective.
    """
    available = list(range(eigenvalues.size))
    scale = max(1.0, float(np.abs(eigenvalues).max()))
    groups, parameters = [], []
    for solvent in solvents:
        values, vectors = np.linalg.eig(solvent)
        group = []
        for value in values:
            pick = min(available, key=lambda j: abs(eigenvalues[j] - value))
            if abs(eigenvalues[pick] - value) > 1e-6 * scale:
                return None
            available.remove(pick)
            group.append(eigenvalues[pick])
        group = _canonical_group(np.array(group))
        columns = np.zeros((group.size, group.size))
        taken = list(range(values.size))
        k = 0
        while k < group.size:
            index = min(taken, key=lambda j: abs(values[j] - group[k]))
            taken.remove(index)
            if _is_complex(group[k]):  # the upper root's vector a + i b gives (a, b)
                taken.remove(min(taken, key=lambda j: abs(values[j] - group[k + 1])))
                columns[:, k], columns[:, k + 1] = vectors[:, index].real, vectors[:, index].imag
                k += 2
            else:
                columns[:, k] = vectors[:, index].real
                k += 1
        if np.linalg.cond(_vectors_from_parameters(group, columns.ravel())) > 1e8:
            return None  # no basis of latent vectors
        groups.append(group)
        parameters.append(columns.ravel())
    return groups, np.concatenate(parameters)


def _plant_start(evaluator_A: NDArray, evaluator: _GainEvaluator, groups) -> NDArray:
    """Parameters from the plant's latent vectors ``v_i = T_c1 V_i`` (Theorem 1)."""
    values, vectors = np.linalg.eig(evaluator_A)
    latent = evaluator.inverse[:evaluator.m] @ vectors
    order = groups[0].size
    available = list(range(values.size))
    parameters = []
    for group in groups:
        columns = np.zeros((order, order))
        k = 0
        while k < order:
            target = group[k]
            pick = min(available, key=lambda j: abs(values[j] - target))
            available.remove(pick)
            vector = latent[:, pick]
            if _is_complex(group[k]):
                if abs(vector.imag).max() < 1e-12:
                    partner = min(available, key=lambda j: abs(values[j] - np.conj(target)))
                    available.remove(partner)
                    columns[:, k], columns[:, k + 1] = vector.real, latent[:, partner].real
                else:
                    conjugate = min(available,
                                    key=lambda j: abs(values[j] - np.conj(values[pick])))
                    available.remove(conjugate)
                    columns[:, k], columns[:, k + 1] = vector.real, vector.imag
                k += 2
            else:
                if abs(vector.imag).max() > 1e-12:  # a real root takes one of a complex pair
                    conjugate = min(available,
                                    key=lambda j: abs(values[j] - np.conj(values[pick])))
                    columns[:, k] = vector.real
                    if k + 1 < order and not _is_complex(group[k + 1]):
                        available.remove(conjugate)
                        columns[:, k + 1] = vector.imag
                        k += 1
                else:
                    columns[:, k] = vector.real
                k += 1
        parameters.append(columns.ravel())
    return np.concatenate(parameters)


def minimum_gain_solvents(A: ArrayLike, B: ArrayLike, eigenvalues: ArrayLike,
                          starts: int = SEARCH_STARTS, seed: int = 0, max_groupings: int = 6,
                          objective: str = 'balanced', initial: Optional[ArrayLike] = None,
                          refine_only: bool = False) -> SolventChoice:
    """Solvents with the given eigenvalues that minimise ``|K_FB|_F`` for ``(A, B)``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
        A block controllable pair, ``n = m l``.
    eigenvalues : (n,) array_like
        The closed-loop eigenvalues, closed under conjugation.
    starts : int
        Random starts per grouping, besides the plant's latent vectors and
        unit vectors (``SEARCH_STARTS`` by default; see there).
    seed : int
    max_groupings : int
        How many groupings of the eigenvalues into solvents to try.
    objective : {'balanced', 'gain'}
        ``'gain'`` minimises ``|K_FB|_F``; ``'balanced'`` (default) minimises
        ``|K_FB|_F cond(X)`` with ``X`` the closed-loop eigenvectors, which also
        keeps the placed poles insensitive to model errors and the transients
        free of peaking (the criterion of robust pole placement).
    initial : (l, m, m) array_like, optional
        Solvents to start from as well, typically the ones in use when the
        model has moved: the choice then costs no more than keeping them. The
        minimum-gain solvents of a model can need far more gain on a model a
        little different (over ten times for a relative change of 1e-3 in the
        jet's ``A_o``), and the search from the other starts does not always
        find as good a minimum again. Ignored if their eigenvalues are not
        ``eigenvalues`` (unless ``refine_only``).
    refine_only : bool
        Only refine ``initial``, with no other grouping or start: one local
        search instead of one per grouping and start, for following a model
        that moves a little.

    Returns
    -------
    SolventChoice

    Raises
    ------
    NotBlockControllableError
        If ``(A, B)`` is not block controllable.
    DesignError
        If no start gives a valid design, or ``refine_only`` is asked for without
        ``initial`` solvents of these eigenvalues.
    """
    state = as_square_matrix('A', A)
    inputs = as_real_array('B', B, (state.shape[0], None))
    values = check_conjugate_closed('eigenvalues', eigenvalues)
    order = inputs.shape[1]
    evaluator = _GainEvaluator(state, inputs)
    check_choice('objective', objective, ('balanced', 'gain'))
    starts = check_integer('starts', starts, 'a non-negative integer', 0)
    seed = check_integer('seed', seed, 'a non-negative integer', 0)
    max_groupings = check_integer('max_groupings', max_groupings, 'a positive integer', 1)
    if order == 1:
        return _scalar_solvents(evaluator, values)
    rng = np.random.default_rng(seed)
    searches = []  # (groups, starts)
    for raw_groups in itertools.islice(_groupings(values, order),
                                       0 if refine_only else max_groupings):
        groups = [_canonical_group(group) for group in raw_groups]
        size = len(groups) * order * order
        candidates = [np.tile(np.eye(order).ravel(), len(groups))]
        try:
            candidates.append(_plant_start(state, evaluator, groups))
        except (ValueError, np.linalg.LinAlgError):
            pass
        candidates += [rng.normal(size=size) for _ in range(starts)]
        searches.append((groups, candidates))
    if initial is not None:
        solvents_in_use = as_real_array('initial', initial, (None, order, order))
        if solvents_in_use.shape[0] * order != state.shape[0]:
            raise ShapeError(f'initial must have shape ({state.shape[0] // order}, {order}, '
                             f'{order}), got {solvents_in_use.shape}')
        start = _start_from_solvents(solvents_in_use, values)
        if start is not None:
            searches.append((start[0], [start[1]]))
    if refine_only and not searches:
        raise DesignError('refine_only needs initial solvents with the requested eigenvalues')
    best: Optional[SolventChoice] = None
    best_cost = np.inf
    for groups, candidates in searches:

        def cost(parameters, groups=groups):
            try:
                value, gradient = evaluator.cost(groups, parameters, objective == 'balanced')
            except (np.linalg.LinAlgError, DesignError, ConjugatePairError):
                return 1e12, np.zeros(parameters.size)
            if not (np.isfinite(value) and np.all(np.isfinite(gradient))):
                return 1e12, np.zeros(parameters.size)
            return value, gradient

        for start in candidates:
            result = scipy.optimize.minimize(cost, start, method='L-BFGS-B', jac=True,
                                             options={'maxiter': 200})
            if result.fun >= 1e11:
                continue
            if best is None or result.fun < best_cost:
                solvents = _solvents_for(groups, result.x)
                best_cost = result.fun
                best = SolventChoice(solvents, float(np.linalg.norm(evaluator.gain(solvents))),
                                     [g.copy() for g in groups])
    if best is None:
        raise DesignError('no choice of latent vectors gave a valid design')
    return best


def _scalar_solvents(evaluator: '_GainEvaluator', values: NDArray) -> SolventChoice:
    """With ``m = 1`` a solvent is its eigenvalue: there is no latent vector to choose.

    The solvents are those of :func:`~blockroots_ros.core.solvents.solvents_from_eigenvalues`:
    complex eigenvalues give complex scalar solvents in conjugate pairs.
    """
    solvents = solvents_from_eigenvalues(values, 1)
    return SolventChoice(solvents, float(np.linalg.norm(evaluator.gain(solvents))),
                         [solvent.ravel().astype(complex) for solvent in solvents])


def robust_solvents(A: ArrayLike, B: ArrayLike, eigenvalues: ArrayLike) -> SolventChoice:
    """Solvents whose latent vectors come from a robust eigenstructure.

    The closed-loop eigenvectors ``X`` of robust pole placement
    (:func:`scipy.signal.place_poles`, Kautsky-Nichols-Van Dooren / Tits-Yang,
    which minimise their conditioning) give the latent vectors by Theorem 1,
    ``v_i = T_c1 X_i``; eq. 5 then builds the solvents from the default
    grouping of :func:`group_eigenvalues`. The block-root gain of these
    solvents is the robust gain: same eigenvalues, same eigenvectors.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
        A block controllable pair, ``n = m l``.
    eigenvalues : (n,) array_like
        The closed-loop eigenvalues, closed under conjugation.

    Returns
    -------
    SolventChoice
        ``gain_norm`` is ``|K_FB|_F`` of these solvents on ``(A, B)``.

    Raises
    ------
    NotBlockControllableError
        If ``(A, B)`` is not block controllable.
    DesignError
        If the robust placement fails or its latent vectors give a complex solvent.
    """
    state = as_square_matrix('A', A)
    inputs = as_real_array('B', B, (state.shape[0], None))
    values = check_conjugate_closed('eigenvalues', eigenvalues)
    order = inputs.shape[1]
    evaluator = _GainEvaluator(state, inputs)
    if order == 1:
        return _scalar_solvents(evaluator, values)
    try:
        placed = scipy.signal.place_poles(state, inputs, values)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise DesignError(f'robust placement failed: {error}') from error
    latent = evaluator.inverse[:order] @ placed.X  # Theorem 1: v_i = T_c1 X_i
    computed = placed.computed_poles
    groups = [_canonical_group(group) for group in group_eigenvalues(values, order)]
    available = list(range(computed.size))
    stack = []
    for group in groups:
        picks = []
        for value in group:
            pick = min(available, key=lambda j: abs(computed[j] - value))
            available.remove(pick)
            picks.append(pick)
        vectors = latent[:, picks]
        root = np.linalg.solve(vectors.T, (vectors * computed[picks]).T).T
        stack.append(root)
    solvents = np.array(stack)
    if np.abs(solvents.imag).max() > 1e-7 * max(1.0, np.abs(solvents).max()):
        raise DesignError('robust latent vectors gave a complex solvent')
    solvents = np.ascontiguousarray(solvents.real)
    return SolventChoice(solvents, float(np.linalg.norm(evaluator.gain(solvents))), groups)


def choose_solvents(A: ArrayLike, B: ArrayLike, eigenvalues: ArrayLike,
                    objective: str = 'robust', seed: int = 0,
                    initial: Optional[ArrayLike] = None) -> SolventChoice:
    """Solvents for ``eigenvalues`` on ``(A, B)`` by ``objective``.

    ``'robust'`` -- :func:`robust_solvents` (fast, well-conditioned, the default);
    ``'gain'`` and ``'balanced'`` -- :func:`minimum_gain_solvents` with
    ``SEARCH_STARTS`` random starts per grouping (about a second), which also starts from
    ``initial``, the solvents in use.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
        A block controllable pair, ``n = m l``.
    eigenvalues : (n,) array_like
        The closed-loop eigenvalues, closed under conjugation.
    objective : {'robust', 'gain', 'balanced'}
    seed : int
        Seeds the random starts of the searches.
    initial : (l, m, m) array_like, optional
        For the searches: solvents to start from as well.

    Returns
    -------
    SolventChoice

    Raises
    ------
    ParameterError
        For another ``objective``.
    NotBlockControllableError, DesignError
        As :func:`robust_solvents` and :func:`minimum_gain_solvents`.
    """
    check_choice('objective', objective, ('robust', 'gain', 'balanced'))
    seed = check_integer('seed', seed, 'a non-negative integer', 0)
    if objective == 'robust':
        return robust_solvents(A, B, eigenvalues)
    return minimum_gain_solvents(A, B, eigenvalues, seed=seed, objective=objective,
                                 initial=initial)
