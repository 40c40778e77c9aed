"""Errors and warnings raised by the numerical core.

Every error is a subclass of :class:`ValueError` or :class:`TypeError`, so
callers that only know the builtin types still catch them.
"""

__all__ = [
    'ShapeError',
    'NonFiniteError',
    'NotRealError',
    'WrongTypeError',
    'ConjugatePairError',
    'SingularVandermondeError',
    'NotBlockObservableError',
    'NotBlockControllableError',
    'DesignError',
    'UnstableRootsError',
    'InsufficientDataError',
    'ParameterError',
    'ConfigError',
    'McapFileError',
    'StepOrderError',
    'DivergedError',
    'ConvergenceWarning',
    'IllConditionedWarning',
    'FalseAlarmWarning',
]


class ShapeError(ValueError):
    """An array has the wrong number of dimensions or the wrong size."""


class NonFiniteError(ValueError):
    """An array holds NaN or Inf."""


class NotRealError(TypeError):
    """A real array was expected and a complex or non-numeric one was given."""


class WrongTypeError(TypeError):
    """An argument is not the object the function works on (a model, a plant, a record)."""


class ConjugatePairError(ValueError):
    """Complex roots or solvents were given without their complex conjugates."""


class SingularVandermondeError(ValueError):
    """The block Vandermonde matrix of a set of solvents is singular.

    This happens when solvents repeat or share latent structure, so that they
    do not form a complete set for one matrix polynomial.
    """


class _RankError(ValueError):
    """Base for rank tests that report the rank found and the condition number."""

    def __init__(self, message: str, rank: int, expected_rank: int, condition: float):
        super().__init__(message)
        self.rank = rank
        self.expected_rank = expected_rank
        self.condition = condition


class NotBlockObservableError(_RankError):
    """``[C; CA; ...; CA^(l-1)]`` is singular or too ill-conditioned to invert."""


class NotBlockControllableError(_RankError):
    """``[B, AB, ..., A^(l-1) B]`` is singular or too ill-conditioned to invert."""


class DesignError(ValueError):
    """A gain could not be designed (singular DC gain, Riccati failure, ...)."""


class UnstableRootsError(ValueError):
    """Desired closed-loop roots lie on or outside the unit circle."""


class InsufficientDataError(ValueError):
    """There are too few samples, or too little excitation, for the requested fit."""


class ParameterError(ValueError):
    """An argument or setting has a value outside its valid range or set.

    For example a forgetting factor above 1, a covariance that is not positive
    definite, an unknown method name or a malformed plant description.
    """


class ConfigError(ValueError):
    """A loop parameter is missing, of the wrong type, or out of range."""


class McapFileError(ValueError):
    """An MCAP file is missing, truncated, corrupt, or holds what cannot be decoded."""


class StepOrderError(ValueError):
    """A stepping object's methods were called out of order for the current sample."""


class DivergedError(ValueError, FloatingPointError):
    """A plant's state or an estimate has left the range of floating point.

    A loop that diverges grows geometrically until its numbers overflow; past that
    point nothing computed from them means anything. The object that raises it keeps
    its state of before the step (what that covers is in each ``Raises`` section).
    It is also a :class:`FloatingPointError`, which
    the nonlinear arm raised before.
    """


class ConvergenceWarning(UserWarning):
    """An iterative method stopped before meeting its tolerance."""


class IllConditionedWarning(UserWarning):
    """A result was computed from an ill-conditioned matrix and may be inaccurate."""


class FalseAlarmWarning(UserWarning):
    """A change-detector threshold that the errors of a model which fits would pass."""
