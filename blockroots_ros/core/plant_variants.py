"""How a plant changes during a run: the variants of a plant, and the entries of a schedule.

:func:`robot_variant` makes an unstable or a non-minimum-phase variant of a
block observable 2x2 plant (the jumps of issue 4); :func:`schedule_switch`
reads one entry of a schedule, given as a :class:`PlantSwitch`, as
``'<variant>@<step>'`` or as a plant file's mapping.
"""

from typing import Any, Mapping, Tuple

import numpy as np
from numpy.typing import NDArray

from .exceptions import ParameterError
from .state_space_plant import PlantSwitch
from .validation import check_choice, is_integer

__all__ = ['SWITCH_KEYS', 'checked_switch_step', 'robot_variant', 'schedule_switch']


def robot_variant(A: NDArray, B: NDArray, C: NDArray, kind: str
                  ) -> Tuple[NDArray, NDArray, NDArray]:
    """An unstable or a non-minimum-phase variant of a block observable 2x2 plant.

    ``'unstable'`` moves the dominant (largest-modulus) pole pair radially to
    modulus 1.03. On the robot that also makes the DC gain nearly singular:
    holding the Fig. 5 references then needs about 36 N m, beyond its 20 N m
    limits. ``'unstable_real'`` moves the largest real pole to 1.02 instead (on
    the robot 0.876, a mode that turns unstable at +0.4 /s; the references need
    0.3 N m). ``'nonminimum_phase'`` moves the largest transmission zero, an
    eigenvalue of ``-B_1^-1 B_2``, to 1.3 by changing ``B_2``; a complex pair of
    zeros ``z, conj(z)`` becomes the real zeros ``{1.3, |z|}``.

    Parameters
    ----------
    A : (n, n) ndarray
        The plant in block observable form (``n = 2 l``).
    B : (n, 2) ndarray
    C : (2, n) ndarray
    kind : {'unstable', 'unstable_real', 'nonminimum_phase'}

    Returns
    -------
    A, B, C : ndarray
        The variant, of the same shapes: ``A`` changed for the unstable kinds,
        ``B`` for ``'nonminimum_phase'``.

    Raises
    ------
    ParameterError
        For another ``kind``, or ``'unstable_real'`` on a plant without a real pole.
    """
    check_choice('variant', kind, ('unstable', 'unstable_real', 'nonminimum_phase'))
    if kind in ('unstable', 'unstable_real'):
        values, vectors = np.linalg.eig(A)
        moved = values.copy()
        if kind == 'unstable_real':
            real = np.flatnonzero(np.abs(values.imag) <= 1e-12 * max(1.0, np.abs(values).max()))
            if real.size == 0:
                raise ParameterError("variant 'unstable_real' needs a plant with a real pole")
            moved[real[np.argmax(values[real].real)]] = 1.02
        else:
            order = np.argsort(-np.abs(values))
            for index in order[:2] if abs(values[order[0]].imag) > 0 else order[:1]:
                moved[index] = values[index] / abs(values[index]) * 1.03
        return (vectors @ np.diag(moved) @ np.linalg.inv(vectors)).real, B, C
    if kind == 'nonminimum_phase':
        outputs = C.shape[0]
        degree = A.shape[0] // outputs
        blocks = B.reshape(degree, outputs, -1)[::-1]  # B_1, B_2
        zero_matrix = -np.linalg.solve(blocks[0], blocks[1])
        values, vectors = np.linalg.eig(zero_matrix)
        target = int(np.argmax(np.abs(values)))
        if abs(values[target].imag) > 0:
            # a complex pair becomes the real zeros {1.3, |z|}, in the pair's real basis
            basis = np.column_stack([vectors[:, target].real, vectors[:, target].imag])
            moved = basis @ np.diag([1.3, abs(values[target])]) @ np.linalg.inv(basis)
        else:
            shifted = values.real.copy()
            shifted[target] = 1.3
            moved = (vectors @ np.diag(shifted) @ np.linalg.inv(vectors)).real
        new_second = -blocks[0] @ moved
        new_blocks = np.array([blocks[0], new_second])
        return A, np.concatenate(list(new_blocks[::-1]), axis=0), C
    raise ParameterError("variant must be 'unstable', 'unstable_real' or 'nonminimum_phase', got "
                         f'{kind!r}')


def schedule_switch(item: Any, A: NDArray, B: NDArray, C: NDArray) -> PlantSwitch:
    """One entry of a plant's schedule as a :class:`PlantSwitch`.

    Parameters
    ----------
    item : PlantSwitch, str or mapping
        A switch; ``'<kind>@<step>'`` for the :func:`robot_variant` ``kind`` of
        ``(A, B, C)`` at ``step``; or a mapping with ``step`` and either
        ``variant`` or any of ``A``, ``B``, ``C`` and ``label``.
    A : (n, n) ndarray
    B : (n, m) ndarray
    C : (p, n) ndarray
        The plant the variants are made from, in block observable form.

    Returns
    -------
    PlantSwitch

    Raises
    ------
    ParameterError
        For an entry of another type, an unknown key or a step that is not an
        integer.
    """
    if isinstance(item, PlantSwitch):
        return item
    if isinstance(item, str) and '@' in item:
        kind, _, step = item.partition('@')
        variant = robot_variant(A, B, C, kind.strip())
        return PlantSwitch(int(step), *variant, label=kind.strip())
    if isinstance(item, Mapping):
        step = checked_switch_step(item)
        if 'variant' in item:
            variant = robot_variant(A, B, C, str(item['variant']))
            return PlantSwitch(step, *variant, label=str(item['variant']))
        return PlantSwitch(step, item.get('A'), item.get('B'), item.get('C'),
                           str(item.get('label', '')))
    raise ParameterError(f'cannot read schedule entry {item!r}')


#: The keys of a schedule entry in a plant file (an ARMAX plant's also takes ``D``).
SWITCH_KEYS = frozenset({'step', 'A', 'B', 'C', 'label', 'variant'})


def checked_switch_step(item: Mapping, keys: frozenset = SWITCH_KEYS) -> int:
    """The ``step`` of a schedule entry, which must have only ``keys``.

    Parameters
    ----------
    item : mapping
        A schedule entry of a plant file.
    keys : frozenset of str
        The keys it may have; :data:`SWITCH_KEYS` by default.

    Returns
    -------
    int
        Its ``step``.

    Raises
    ------
    ParameterError
        For an unknown key or a step that is not an integer.
    """
    unknown = set(item) - keys
    if unknown:
        raise ParameterError(f'schedule entry {dict(item)!r}: unknown key(s) '
                             f'{", ".join(sorted(map(str, unknown)))}; an entry takes '
                             f'{", ".join(sorted(keys))}')
    step = item.get('step')
    if not is_integer(step):
        raise ParameterError(f'schedule entry {dict(item)!r}: step must be an integer sample '
                             f'index, got {step!r}')
    return int(step)
