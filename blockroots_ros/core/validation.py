"""Input validation shared by the numerical core.

Each public core function validates its input once, with these helpers, so
that every error names the offending argument and states the expected and the
actual shape.
"""

from typing import Callable, Optional, Sequence, Tuple, Type, TypeVar, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import NonFiniteError, NotRealError, ParameterError, ShapeError, WrongTypeError

__all__ = ['as_real_array', 'as_complex_array', 'as_square_matrix', 'check_amplitudes',
           'check_bool', 'check_choice', 'check_instance', 'check_limits', 'check_number',
           'check_integer',
           'check_sample_time', 'check_snr', 'is_integer', 'is_positive_finite',
           'is_real_number', 'real_numbers', 'shape_text', 'SNR_RANGE_DB']

Dimension = Optional[int]
Expected = TypeVar('Expected')

#: The plant noise SNRs accepted, dB: from noise 10 times the signal's amplitude to
#: a millionth of it (the plant node's ``snr_db`` range too).
SNR_RANGE_DB = (-20.0, 120.0)


def shape_text(shape: Sequence[Union[int, str, None]]) -> str:
    """Format a shape such as ``(4, None)`` as ``'(4, any)'``.

    Parameters
    ----------
    shape : sequence of int, str or None
        ``None`` is printed as ``any``.

    Returns
    -------
    str
    """
    parts = ['any' if size is None else str(size) for size in shape]
    if len(parts) == 1:
        return f'({parts[0]},)'
    return '(' + ', '.join(parts) + ')'


def _check_shape(name: str, array: np.ndarray, shape: Optional[Sequence[Dimension]]) -> None:
    if shape is None:
        return
    if array.ndim != len(shape) or any(
        expected is not None and expected != actual
        for expected, actual in zip(shape, array.shape)
    ):
        raise ShapeError(
            f'{name} must have shape {shape_text(shape)}, got {shape_text(array.shape)}'
        )


def _check_finite(name: str, array: np.ndarray) -> None:
    if not np.all(np.isfinite(array)):
        count = int(np.size(array) - np.count_nonzero(np.isfinite(array)))
        raise NonFiniteError(f'{name} holds {count} NaN or Inf value(s)')


def _numeric_array(name: str, value: ArrayLike, expected: str) -> np.ndarray:
    """``value`` as a new array of numbers (int, float or complex), else NotRealError.

    A string is not converted ('0.5' would become 0.5), nor a bool (True would
    become 1), alone, as an array or in a list ([True, 1.0] would become [1.0, 1.0]).
    """
    try:
        array = np.array(value, copy=True)
    except (TypeError, ValueError) as error:
        raise NotRealError(f'{name} must be {expected}: {error}') from error
    if array.dtype == object or not np.issubdtype(array.dtype, np.number):
        raise NotRealError(f'{name} must be {expected}, got dtype {array.dtype}')
    if isinstance(value, (list, tuple)) and any(
            isinstance(item, (bool, np.bool_)) for item in np.ravel(
                np.asarray(value, dtype=object))):
        raise NotRealError(f'{name} must be {expected}, got a bool in {value!r}')
    return array


def as_real_array(
    name: str,
    value: ArrayLike,
    shape: Optional[Sequence[Dimension]] = None,
    finite: bool = True,
) -> NDArray[np.float64]:
    """Return ``value`` as a new float64 array after checking it.

    Parameters
    ----------
    name : str
        Name used in error messages, e.g. ``'A'``.
    value : array_like
        The input.
    shape : sequence of int or None, optional
        Expected shape; ``None`` entries match any size.
    finite : bool, optional
        Reject NaN and Inf (default).

    Returns
    -------
    array : ndarray of float64
        A copy, so that later changes by the caller cannot alter stored state.

    Raises
    ------
    NotRealError
        If the value is complex with a non-zero imaginary part, or not numeric (a bool
        is not a number here, alone or in a list).
    ShapeError
        If the shape does not match.
    NonFiniteError
        If ``finite`` and the value holds NaN or Inf.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:  # not a subclass (matrix)
        array = value.copy()  # the common case, checked per sample in the loop: keep it quick
    else:
        array = _numeric_array(name, value, 'a real numeric array')
        if np.iscomplexobj(array):
            if np.any(array.imag != 0):
                raise NotRealError(f'{name} must be real, got complex values')
            array = array.real
        array = array.astype(np.float64)
    _check_shape(name, array, shape)
    if finite:
        _check_finite(name, array)
    return array


def as_complex_array(
    name: str,
    value: ArrayLike,
    shape: Optional[Sequence[Dimension]] = None,
) -> NDArray[np.complex128]:
    """Return ``value`` as a finite complex128 array, checked like :func:`as_real_array`.

    Parameters
    ----------
    name : str
        Used in error messages.
    value : array_like
    shape : sequence of int or None, optional
        Expected shape; ``None`` entries match any size.

    Returns
    -------
    ndarray of complex128
        A copy.
    """
    array = _numeric_array(name, value, 'a numeric array').astype(np.complex128)
    _check_shape(name, array, shape)
    _check_finite(name, array)
    return array


def as_square_matrix(name: str, value: ArrayLike, size: Dimension = None) -> NDArray[np.float64]:
    """Return a finite real square matrix, of order ``size`` when given.

    Parameters
    ----------
    name : str
        Used in error messages.
    value : (n, n) array_like
    size : int, optional
        The order ``n`` required.

    Returns
    -------
    (n, n) ndarray of float64
        A copy.

    Raises
    ------
    ShapeError, NonFiniteError, NotRealError
        As :func:`as_real_array`, or for a matrix that is not square.
    """
    matrix = as_real_array(name, value)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ShapeError(f'{name} must be a square matrix, got shape {shape_text(matrix.shape)}')
    if size is not None and matrix.shape[0] != size:
        raise ShapeError(
            f'{name} must have shape {shape_text((size, size))}, got {shape_text(matrix.shape)}'
        )
    return matrix


def is_real_number(value: object) -> bool:
    """Whether ``value`` is a Python or NumPy int or float, not a bool (NaN included).

    Parameters
    ----------
    value : object
        Anything; a bool, a string or an array is not a real number here, so that
        YAML's ``yes`` or ``'1.5'`` is refused rather than converted.

    Returns
    -------
    bool
    """
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


def is_positive_finite(number: float) -> bool:
    """Whether ``number`` is above zero and finite: the ``valid`` test of many settings.

    Parameters
    ----------
    number : float

    Returns
    -------
    bool
    """
    return 0.0 < number < np.inf


def real_numbers(value: object) -> Optional[NDArray[np.float64]]:
    """``value`` as a float array of its own shape if every entry is a real number, else None.

    A real number is what :func:`is_real_number` says: a bool or a string (YAML's
    ``yes``, ``'1.5'``), ``None`` or a ragged nesting makes the answer None.

    Parameters
    ----------
    value : object
        A number, or a nesting of lists, tuples or arrays of them.

    Returns
    -------
    ndarray or None
    """
    try:
        items = np.asarray(value, dtype=object)
    except ValueError:  # nesting too ragged even for an object array
        return None
    if not all(is_real_number(item) for item in items.flat):
        return None
    return np.array(items, dtype=float)


def check_number(name: str, value: object, expected: str,
                 valid: Callable[[float], bool]) -> float:
    """Return ``value`` as a float if it is a real number that ``valid`` accepts.

    Parameters
    ----------
    name : str
        The setting's name, for the message.
    value : object
        A Python or NumPy int or float; a bool, a string or NaN is refused.
    expected : str
        What a valid value is, for the message (``'a positive number'``).
    valid : callable
        ``valid(float(value))`` says whether a number is acceptable.

    Raises
    ------
    ParameterError
        ``"<name> must be <expected>, got <value>"``.
    """
    if not is_real_number(value) or np.isnan(value) or not valid(float(value)):
        raise ParameterError(f'{name} must be {expected}, got {value!r}')
    return float(value)


def is_integer(value: object) -> bool:
    """Whether ``value`` is a Python or NumPy int, not a bool.

    Parameters
    ----------
    value : object
        Anything; a float such as ``2.0`` or ``2.5`` is not an integer here.

    Returns
    -------
    bool
    """
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def check_integer(name: str, value: object, expected: str, minimum: int) -> int:
    """Return ``value`` as an int if it is an integer of at least ``minimum``.

    Parameters
    ----------
    name : str
        The setting's name, for the message.
    value : object
        A Python or NumPy int; a bool, a float or a string is refused.
    expected : str
        What a valid value is, for the message (``'a positive integer'``).
    minimum : int

    Raises
    ------
    ParameterError
        ``"<name> must be <expected>, got <value>"``.
    """
    if not is_integer(value) or value < minimum:
        raise ParameterError(f'{name} must be {expected}, got {value!r}')
    return int(value)


def check_bool(name: str, value: object) -> bool:
    """Return ``value`` as a bool if it is a Python or NumPy bool.

    Parameters
    ----------
    name : str
        The setting's name, for the message.
    value : object
        Anything; ``0``, ``1`` or the string ``'false'`` is not a bool here.

    Returns
    -------
    bool

    Raises
    ------
    ParameterError
        ``"<name> must be True or False, got <value>"``.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f'{name} must be True or False, got {value!r}')
    return bool(value)


def _per_input(value: object, size: int) -> Optional[NDArray[np.float64]]:
    """``value`` as ``size`` floats (one number is repeated), or None if it is not that."""
    numbers = real_numbers(value)
    if numbers is None:
        return None
    numbers = numbers.ravel()
    if numbers.size == 1:
        numbers = np.full(size, numbers[0])
    return numbers if numbers.shape == (size,) else None


def check_amplitudes(name: str, value: object, size: int) -> NDArray[np.float64]:
    """Return ``value`` as ``size`` non-negative amplitudes, one per input.

    Parameters
    ----------
    name : str
        The setting's name, for the message.
    value : float or (size,) array_like
        One number for every input, or one number per input. Bools and strings
        are refused.
    size : int
        The number of inputs ``m``.

    Returns
    -------
    (size,) ndarray

    Raises
    ------
    ParameterError
        ``"<name> must be one or <size> non-negative numbers, got <value>"``.
    """
    amplitude = _per_input(value, size)
    if amplitude is None or not np.all(np.isfinite(amplitude)) or np.any(amplitude < 0):
        raise ParameterError(f'{name} must be one or {size} non-negative numbers, got {value!r}')
    return amplitude


def check_limits(name: str, value: object, size: int, default: float) -> NDArray[np.float64]:
    """Return input limits ``value`` as ``size`` numbers, one per input.

    Parameters
    ----------
    name : str
        The setting's name, for the message (``'u_min'``).
    value : None, float or (size,) array_like
        ``None`` for no limit, one number for every input, or one per input.
        An infinite limit is no limit; NaN, bools and strings are refused.
    size : int
        The number of inputs ``m``.
    default : float
        The limit that ``None`` stands for (``-inf`` or ``inf``).

    Returns
    -------
    (size,) ndarray

    Raises
    ------
    ParameterError
        ``"<name> must be one or <size> numbers (inf for no limit), got <value>"``.
    """
    if value is None:
        return np.full(size, float(default))
    limits = _per_input(value, size)
    if limits is None or np.any(np.isnan(limits)):
        raise ParameterError(f'{name} must be one or {size} numbers (inf for no limit), '
                             f'got {value!r}')
    return limits


def check_sample_time(dt: object) -> float:
    """Return ``dt`` as a float if it is a positive, finite number of seconds.

    Parameters
    ----------
    dt : object
        The sample time; a bool or a string is refused.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        ``"dt must be a positive number of seconds, got <dt>"``.
    """
    return check_number('dt', dt, 'a positive number of seconds', is_positive_finite)


def check_snr(snr_db: object) -> float:
    """Return ``snr_db`` as a float if it is a number of decibels in :data:`SNR_RANGE_DB`.

    Parameters
    ----------
    snr_db : object
        A signal-to-noise ratio in dB; a bool, a string, NaN, inf or a value out of
        the range is refused (1e300 dB would overflow the noise variance).

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        ``"snr_db must be a number of dB in [-20, 120], got <snr_db>"``.
    """
    low, high = SNR_RANGE_DB
    return check_number('snr_db', snr_db, f'a number of dB in [{low:g}, {high:g}]',
                        lambda number: low <= number <= high)


def check_instance(name: str, value: object,
                   expected: Union[Type[Expected], Tuple[type, ...]]) -> Expected:
    """Return ``value`` if it is an ``expected``, else raise :class:`WrongTypeError`.

    For the arguments that are objects of the core (an ``ArmaxModel``, a plant, a
    record), which would otherwise fail later on a missing attribute.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
    expected : type or tuple of type

    Returns
    -------
    object
        ``value`` itself.

    Raises
    ------
    WrongTypeError
        ``"<name> must be a(n) <expected>, got <type>"``.
    """
    if not isinstance(value, expected):
        names = ' or '.join(kind.__name__ for kind in
                            (expected if isinstance(expected, tuple) else (expected,)))
        article = 'an' if names[0] in 'AEIOUaeiou' else 'a'
        raise WrongTypeError(f'{name} must be {article} {names}, got {type(value).__name__}')
    return value


def check_choice(name: str, value: object, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``; else raise a ParameterError naming them.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
    choices : sequence of str

    Raises
    ------
    ParameterError
        ``"<name> must be 'a', 'b' or 'c', got <value>"``.
    """
    if not isinstance(value, str) or value not in choices:  # an array has no single `in`
        quoted = [repr(choice) for choice in choices]
        listed = quoted[0] if len(quoted) == 1 else ', '.join(quoted[:-1]) + ' or ' + quoted[-1]
        raise ParameterError(f'{name} must be {listed}, got {value!r}')
    return value
