"""Block roots (solvents) built from a desired latent structure.

A solvent is built from ``m`` eigenvalues and their latent vectors by eq. 5,
``R = [v_1 ... v_m] diag(lambda_1 .. lambda_m) [v_1 ... v_m]^-1``. A full set
of desired closed-loop roots ``{lambda_1 .. lambda_(m l)}`` is split into ``l``
groups of ``m``, one group a solvent.
"""

from typing import List, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import ConjugatePairError, ShapeError, SingularVandermondeError
from .exceptions import UnstableRootsError
from .validation import as_complex_array, check_integer, shape_text

__all__ = [
    'solvent',
    'group_eigenvalues',
    'solvents_from_eigenvalues',
    'solvent_eigenvalues',
    'check_conjugate_closed',
    'check_stable',
]

_PAIR_TOLERANCE = 1e-9


def _close(a: complex, b: complex) -> bool:
    return abs(a - b) <= _PAIR_TOLERANCE * max(1.0, abs(a), abs(b))


def check_conjugate_closed(name: str, eigenvalues: ArrayLike) -> NDArray[np.complex128]:
    """Return ``eigenvalues`` as a complex vector after checking conjugate pairs.

    Parameters
    ----------
    name : str
        For the message.
    eigenvalues : (n,) array_like

    Returns
    -------
    (n,) complex ndarray

    Raises
    ------
    ConjugatePairError
        If a complex value has no complex conjugate partner in the set.
    """
    values = as_complex_array(name, eigenvalues)
    if values.ndim != 1:
        raise ShapeError(f'{name} must be one-dimensional, got shape {shape_text(values.shape)}')
    unmatched = list(range(values.size))
    while unmatched:
        index = unmatched.pop(0)
        value = values[index]
        if abs(value.imag) <= _PAIR_TOLERANCE * max(1.0, abs(value)):
            continue
        partner = next((j for j in unmatched if _close(values[j], np.conj(value))), None)
        if partner is None:
            raise ConjugatePairError(
                f'{name}[{index}] = {value:.6g} is complex and its conjugate is missing'
            )
        unmatched.remove(partner)
    return values


def check_stable(name: str, eigenvalues: ArrayLike, margin: float = 0.0) -> None:
    """Raise :class:`UnstableRootsError` unless every ``|lambda| < 1 - margin``.

    Discrete-time stability (Remark 3): every root strictly inside the unit circle.

    Parameters
    ----------
    name : str
        For the message.
    eigenvalues : (n,) array_like
    margin : float, optional
        How far inside the unit circle the roots must be.

    Raises
    ------
    UnstableRootsError
        Naming the roots on or outside ``|z| = 1 - margin``.
    NonFiniteError, NotRealError
        For NaN or Inf, or values that are not numbers.
    """
    values = as_complex_array(name, eigenvalues).ravel()  # NaN is not inside the circle
    bad = values[np.abs(values) >= 1.0 - margin]
    if bad.size:
        listed = ', '.join(f'{value:.4g}' for value in bad)
        raise UnstableRootsError(
            f'{name} must lie strictly inside the unit circle (|z| < {1.0 - margin:g}); '
            f'got {listed}'
        )


def solvent(eigenvalues: ArrayLike, vectors: ArrayLike) -> NDArray[np.float64]:
    """Real block root from ``m`` eigenvalues and their latent vectors (eq. 5).

    Parameters
    ----------
    eigenvalues : (m,) array_like
        Latent roots ``lambda_i1 .. lambda_im``; complex values must come with
        their conjugates.
    vectors : (m, m) array_like
        Latent vectors as columns, ``vectors[:, k]`` belonging to
        ``eigenvalues[k]``. The vector of a conjugate root must be the
        conjugate of its partner's vector.

    Returns
    -------
    R : (m, m) ndarray
        ``R = V diag(eigenvalues) V^-1``, real.

    Raises
    ------
    ConjugatePairError
        If a complex root lacks its conjugate, or the vectors of a conjugate
        pair are not conjugate (``R`` would be complex).
    SingularVandermondeError
        If the latent vectors are linearly dependent.
    """
    values = check_conjugate_closed('eigenvalues', eigenvalues)
    order = values.size
    latent_vectors = as_complex_array('vectors', vectors, (order, order))
    condition = np.linalg.cond(latent_vectors)
    if not np.isfinite(condition) or condition > 1e12:
        raise SingularVandermondeError(
            f'the latent vectors are linearly dependent (condition number {condition:.3g})'
        )
    # eq. 5: R = [v_1 .. v_m] diag(lambda) [v_1 .. v_m]^-1
    root = np.linalg.solve(latent_vectors.T, (latent_vectors * values).T).T
    scale = max(1.0, float(np.abs(root).max()))
    if np.abs(root.imag).max() > max(1e-9, 1e3 * np.finfo(float).eps * condition) * scale:
        raise ConjugatePairError(
            'the latent vectors of a conjugate pair of roots must be complex conjugates; '
            'the block root would be complex'
        )
    return np.ascontiguousarray(root.real)


def group_eigenvalues(eigenvalues: ArrayLike, order: int) -> List[NDArray[np.complex128]]:
    """Split ``m l`` desired roots into ``l`` groups of ``m`` (the default grouping).

    The rule, applied to the roots in the order given:

    * a complex pair always stays in one group, so that every solvent is real;
    * each group takes complex pairs while two or more places are free, then
      fills up with real roots;
    * for ``m = 1`` every root is its own (scalar) solvent, complex ones in
      conjugate pairs.

    Parameters
    ----------
    eigenvalues : (m l,) array_like
        Desired roots, closed under conjugation.
    order : int
        ``m``, the size of each solvent.

    Returns
    -------
    groups : list of (m,) ndarray
        One group of eigenvalues per solvent.

    Raises
    ------
    ConjugatePairError
        If a complex root has no conjugate, or if ``m`` is odd and there are
        fewer real roots than groups, so that no grouping keeps every solvent
        real; give the solvents explicitly then.
    """
    values = check_conjugate_closed('eigenvalues', eigenvalues)
    order = check_integer('order', order, 'a positive integer (the solvent size m)', 1)
    if values.size % order:
        raise ShapeError(
            f'the number of desired roots ({values.size}) must be a multiple of m = {order}'
        )
    if order == 1:
        return [values[i:i + 1] for i in range(values.size)]
    reals: List[complex] = []
    pairs: List[complex] = []
    used = [False] * values.size
    for index, value in enumerate(values):
        if used[index]:
            continue
        used[index] = True
        if abs(value.imag) <= _PAIR_TOLERANCE * max(1.0, abs(value)):
            reals.append(complex(value.real, 0.0))
            continue
        partner = next(
            j for j in range(values.size) if not used[j] and _close(values[j], np.conj(value))
        )
        used[partner] = True
        pairs.append(value if value.imag > 0 else np.conj(value))
    groups = []
    for _ in range(values.size // order):
        free = order
        group: List[complex] = []
        while free >= 2 and pairs:
            value = pairs.pop(0)
            group += [value, np.conj(value)]
            free -= 2
        while free and reals:
            group.append(reals.pop(0))
            free -= 1
        if free:
            raise ConjugatePairError(
                f'cannot group these roots into real {order}x{order} solvents: with m odd '
                'each solvent needs a real root; give the solvents explicitly'
            )
        groups.append(np.array(group, dtype=np.complex128))
    return groups


def _default_vectors(group: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Unit latent vectors: ``e_k`` for a real root, ``e_k -/+ i e_(k+1)`` for a pair.

    The resulting solvent is the real Jordan (block-diagonal) form of the group.
    """
    order = group.size
    vectors = np.zeros((order, order), dtype=np.complex128)
    k = 0
    while k < order:
        if abs(group[k].imag) > _PAIR_TOLERANCE * max(1.0, abs(group[k])):
            vectors[k, k] = vectors[k, k + 1] = 1.0
            vectors[k + 1, k] = -1j
            vectors[k + 1, k + 1] = 1j
            k += 2
        else:
            vectors[k, k] = 1.0
            k += 1
    return vectors


def solvents_from_eigenvalues(
    eigenvalues: ArrayLike,
    order: int,
    vectors: Optional[Sequence[ArrayLike]] = None,
    groups: Optional[Sequence[Sequence[int]]] = None,
) -> NDArray:
    """Build ``l`` solvents from ``m l`` desired roots (Remark 2, eq. 5).

    Parameters
    ----------
    eigenvalues : (m l,) array_like
        The desired roots, closed under conjugation.
    order : int
        ``m``, the size of each solvent.
    vectors : sequence of l (m, m) array_like, optional
        Latent vectors for each group, columns in the group's order. By
        default unit vectors, which give block-diagonal real solvents.
    groups : sequence of l sequences of m int, optional
        Indices into ``eigenvalues`` for each solvent. By default
        :func:`group_eigenvalues` decides.

    Returns
    -------
    solvents : (l, m, m) ndarray
        Real for ``m >= 2``; for ``m = 1`` complex roots give complex scalar
        solvents in conjugate pairs.
    """
    values = check_conjugate_closed('eigenvalues', eigenvalues)
    order = check_integer('order', order, 'a positive integer (the solvent size m)', 1)
    if groups is None:
        grouped = group_eigenvalues(values, order)
    else:
        flat = sorted(index for group in groups for index in group)
        if flat != list(range(values.size)) or any(len(group) != order for group in groups):
            raise ShapeError(
                f'groups must split the indices 0..{values.size - 1} into groups of {order}'
            )
        grouped = [values[list(group)] for group in groups]
    if vectors is not None and len(vectors) != len(grouped):
        raise ShapeError(f'vectors must hold {len(grouped)} matrices, got {len(vectors)}')
    if order == 1:
        scalars = np.array([group[0] for group in grouped]).reshape(-1, 1, 1)
        return np.ascontiguousarray(scalars.real) if np.all(scalars.imag == 0) else scalars
    roots = []
    for index, group in enumerate(grouped):
        group_vectors = _default_vectors(group) if vectors is None else vectors[index]
        roots.append(solvent(group, group_vectors))
    return np.array(roots)


def solvent_eigenvalues(solvents: ArrayLike) -> NDArray[np.complex128]:
    """The union of the solvents' eigenvalues: the roots a placement assigns.

    Parameters
    ----------
    solvents : (l, m, m) array_like

    Returns
    -------
    (l m,) complex ndarray
        Solvent by solvent, in order.

    Raises
    ------
    ShapeError, NonFiniteError, ConjugatePairError
        As :func:`~blockroots_ros.core.matrix_polynomial.as_solvent_stack`.
    """
    from .matrix_polynomial import as_solvent_stack
    stack = as_solvent_stack('solvents', solvents)
    if not np.any(stack.imag):
        stack = stack.real  # real solvents: the real eigenvalue routine, as before
    return np.concatenate([np.linalg.eigvals(matrix) for matrix in stack]).astype(np.complex128)
