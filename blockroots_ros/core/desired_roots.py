"""Desired closed-loop block roots (Section 4.2).

Given as solvents, as eigenvalues with latent vectors, or as eigenvalues with the
default grouping.
"""

from dataclasses import dataclass
from typing import Literal, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import NonFiniteError, ShapeError
from .matrix_polynomial import monic_coefficients
from .solvents import check_conjugate_closed, check_stable, group_eigenvalues
from .solvents import solvent_eigenvalues, solvents_from_eigenvalues
from .validation import check_choice, check_integer

__all__ = ['DesiredRoots']


@dataclass(frozen=True)
class DesiredRoots:
    """Desired closed-loop block roots.

    Attributes
    ----------
    eigenvalues : (m l,) complex ndarray
        The poles to place: the union of the solvents' eigenvalues.
    solvents : (l, m, m) ndarray or None
        The solvents; ``None`` means the controller chooses them, with
        :func:`minimum_gain_solvents`, on the model it has when it closes the
        loop (and again if the model changes a lot).
    order : int
        ``m``, the size of a solvent.
    """

    eigenvalues: NDArray
    solvents: Optional[NDArray]
    order: int

    @classmethod
    def from_eigenvalues(cls, eigenvalues: ArrayLike, order: int,
                         vectors: Optional[Sequence[ArrayLike]] = None,
                         groups: Optional[Sequence[Sequence[int]]] = None,
                         latent: Literal['minimum_gain', 'unit'] = 'minimum_gain'
                         ) -> 'DesiredRoots':
        """From ``m l`` roots.

        With ``vectors`` (and optionally ``groups``) the solvents follow eq. 5.
        Without them, ``latent='minimum_gain'`` (default) leaves the latent
        vectors to the controller, which picks those of smallest ``|K_FB|``;
        ``latent='unit'`` uses the default grouping of :func:`group_eigenvalues`
        with unit latent vectors (block-diagonal solvents).

        Parameters
        ----------
        eigenvalues : (m l,) array_like
            Inside the unit circle, closed under conjugation.
        order : int
            ``m``, the size of a solvent.
        vectors : sequence of (m,) array_like, optional
            A latent vector per eigenvalue (eq. 5).
        groups : sequence of sequences of int, optional
            Which eigenvalues (by index) form each solvent.
        latent : {'minimum_gain', 'unit'}

        Returns
        -------
        DesiredRoots

        Raises
        ------
        UnstableRootsError, ConjugatePairError, ShapeError
            For roots on or outside the unit circle, without their conjugates, or
            not a multiple of ``order``, or that cannot be grouped into real solvents.
        ParameterError
            For another ``latent``.
        """
        values = check_conjugate_closed('desired poles', eigenvalues)
        check_stable('desired poles', values)
        order = check_integer('order', order, 'a positive integer (the solvent size m)', 1)
        if values.size % order:
            raise ShapeError(f'{values.size} desired poles cannot form solvents of size {order}')
        if vectors is None and groups is None and latent == 'minimum_gain':
            if order > 1:
                group_eigenvalues(values, order)  # fails early if no real grouping exists
            return cls(values, None, order)
        check_choice('latent', latent, ('minimum_gain', 'unit'))
        return cls.from_solvents(solvents_from_eigenvalues(values, order, vectors, groups))

    @classmethod
    def from_solvents(cls, solvents: ArrayLike) -> 'DesiredRoots':
        """From the solvents themselves.

        Parameters
        ----------
        solvents : (l, m, m) array_like

        Returns
        -------
        DesiredRoots

        Raises
        ------
        ShapeError, NonFiniteError
            For another shape or NaN/Inf.
        UnstableRootsError
            If an eigenvalue of a solvent is on or outside the unit circle.
        SingularVandermondeError, ConjugatePairError
            If the solvents are not a complete set of a real lambda-matrix.
        """
        stack = np.asarray(solvents)
        if stack.ndim != 3 or stack.shape[1] != stack.shape[2]:
            raise ShapeError(f'desired solvents must have shape (l, m, m), got {stack.shape}')
        if not np.all(np.isfinite(stack)):
            raise NonFiniteError('desired solvents hold NaN or Inf')
        values = solvent_eigenvalues(stack)
        check_stable('desired poles (eigenvalues of the solvents)', values)
        monic_coefficients(stack)  # raises on a singular Vandermonde or unpaired conjugates
        return cls(values, stack, stack.shape[1])

    def unit_solvents(self) -> NDArray:
        """The default-grouping solvents with unit latent vectors."""
        return solvents_from_eigenvalues(self.eigenvalues, self.order)
