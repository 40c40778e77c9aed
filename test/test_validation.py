import re

import numpy as np
import pytest

from blockroots_ros.core import NonFiniteError, NotRealError, ParameterError, ShapeError
from blockroots_ros.core.validation import (as_complex_array, as_real_array, check_amplitudes,
                                            check_bool, check_choice, check_integer, check_limits,
                                            check_number, is_positive_finite, real_numbers)


@pytest.mark.parametrize('choices, listed', [
    (('clip',), "'clip'"),
    (('clip', 'scale'), "'clip' or 'scale'"),
    (('robust', 'balanced', 'gain'), "'robust', 'balanced' or 'gain'"),
])
def test_check_choice_names_the_argument_and_every_choice(choices, listed):
    assert check_choice('saturation', choices[-1], choices) == choices[-1]
    with pytest.raises(ValueError, match=f"^saturation must be {listed}, got 'wrap'$"):
        check_choice('saturation', 'wrap', choices)


def test_check_choice_refuses_what_is_not_a_string():
    with pytest.raises(ValueError, match=r"^method must be 'rml' or 'rels', got None$"):
        check_choice('method', None, ('rml', 'rels'))
    with pytest.raises(ParameterError, match="^variant must be 'unstable', got array"):
        check_choice('variant', np.array(['unstable', 'x']), ('unstable',))  # no single `in`


@pytest.mark.parametrize('value', [3, 3.0, np.int64(3), np.float32(3.0)])
def test_check_number_returns_a_float_of_any_real_number_it_accepts(value):
    result = check_number('gain', value, 'positive', lambda number: number > 0)
    assert result == 3.0 and type(result) is float


@pytest.mark.parametrize('value', [True, '3', None, float('nan'), -1.0, [3.0]])
def test_check_number_names_the_setting_and_what_it_must_be(value):
    with pytest.raises(ValueError, match=r'^gain must be positive, got '):
        check_number('gain', value, 'positive', lambda number: number > 0)


@pytest.mark.parametrize('value', [np.array([1.0, 2.0]), np.array([1, 2]), [1.0, 2.0],
                                   np.array([1.0 + 0j, 2.0]), np.matrix([[1.0, 2.0]])])
def test_as_real_array_returns_a_plain_float_copy_whatever_it_is_given(value):
    array = as_real_array('x', value)
    assert type(array) is np.ndarray and array.dtype == np.float64
    np.testing.assert_array_equal(array.ravel(), [1.0, 2.0])
    array[...] = 0.0
    assert np.asarray(value).ravel()[0] == 1.0  # the caller's data are untouched


@pytest.mark.parametrize('value, error, message', [
    (np.array([1.0, np.nan]), NonFiniteError, 'x holds 1 NaN or Inf'),
    (np.array([1.0, 2.0, 3.0]), ShapeError, r'x must have shape \(2,\), got \(3,\)'),
    (np.array([1.0, 1j]), NotRealError, 'x must be real'),
    (np.array(['a', 'b']), NotRealError, 'x must be a real numeric array'),
    (np.array([True, False]), NotRealError, 'x must be a real numeric array, got dtype bool'),
    ([True, 1.0], NotRealError, r'x must be a real numeric array, got a bool in \[True, 1.0\]'),
    (((1.0,), (np.True_,)), NotRealError, 'x must be a real numeric array, got a bool in'),
])
def test_as_real_array_refuses_with_the_name(value, error, message):
    with pytest.raises(error, match=message):
        as_real_array('x', value, (2,))


@pytest.mark.parametrize('value', [True, False, np.bool_(True)])
def test_check_bool_returns_a_python_bool(value):
    result = check_bool('anfis', value)
    assert result == bool(value) and type(result) is bool


@pytest.mark.parametrize('value', [0, 1, 'false', 'true', None, 1.0])
def test_check_bool_refuses_what_is_not_a_bool(value):
    with pytest.raises(ParameterError, match=f'anfis must be True or False, got '
                                             f'{re.escape(repr(value))}'):
        check_bool('anfis', value)


@pytest.mark.parametrize('value, expected', [
    ([0.5, 1j], [0.5, 1j]),
    (np.array([1, 2]), [1.0, 2.0]),
    ((0.5 - 0.25j, 2.0), [0.5 - 0.25j, 2.0]),
])
def test_as_complex_array_returns_a_complex_copy(value, expected):
    array = as_complex_array('poles', value, (2,))
    assert array.dtype == np.complex128
    np.testing.assert_array_equal(array, expected)


@pytest.mark.parametrize('value, error, message', [
    (['0.5', 0.4], NotRealError, 'poles must be a numeric array, got dtype <U'),
    ([True, 0.4], NotRealError, r'poles must be a numeric array, got a bool in \[True, 0.4\]'),
    (np.array([True, False]), NotRealError, 'poles must be a numeric array, got dtype bool'),
    ([0.5, np.nan], NonFiniteError, 'poles holds 1 NaN or Inf'),
    ([0.5, 0.4, 0.3], ShapeError, r'poles must have shape \(2,\), got \(3,\)'),
])
def test_as_complex_array_refuses_strings_bools_and_nan(value, error, message):
    with pytest.raises(error, match=f'^{message}'):
        as_complex_array('poles', value, (2,))


@pytest.mark.parametrize('value', [1, 7, np.int64(3)])
def test_check_integer_returns_an_int_of_any_integer_it_accepts(value):
    result = check_integer('hold', value, 'an integer of at least 1', 1)
    assert result == int(value) and type(result) is int


@pytest.mark.parametrize('value', [0, -2, True, 2.0, '3', None])
def test_check_integer_names_the_setting_and_what_it_must_be(value):
    with pytest.raises(ParameterError, match=f'hold must be an integer of at least 1, got '
                                             f'{re.escape(repr(value))}'):
        check_integer('hold', value, 'an integer of at least 1', 1)


@pytest.mark.parametrize('value, expected', [
    (1.0, [1.0, 1.0]),
    (2, [2.0, 2.0]),
    ([0.5, 2.5], [0.5, 2.5]),
    (np.array([0.0, 3.0]), [0.0, 3.0]),
    ((np.float32(0.25),), [0.25, 0.25]),
])
def test_check_amplitudes_takes_one_number_or_one_per_input(value, expected):
    amplitude = check_amplitudes('excitation', value, 2)
    assert amplitude.dtype == np.float64
    np.testing.assert_array_equal(amplitude, expected)


@pytest.mark.parametrize('value', [True, 'large', None, [1.0, 2.0, 3.0], [], [-0.1, 1.0],
                                   [np.nan, 1.0], [np.inf], [[1.0], [2.0, 3.0]], [True, 1.0]])
def test_check_amplitudes_refuses_anything_else(value):
    with pytest.raises(ParameterError,
                       match=r'^excitation must be one or 2 non-negative numbers, got '):
        check_amplitudes('excitation', value, 2)


@pytest.mark.parametrize('value, default, expected', [
    (None, -np.inf, [-np.inf, -np.inf]),
    (None, np.inf, [np.inf, np.inf]),
    (-20, -np.inf, [-20.0, -20.0]),
    ([-1.0, -2.5], -np.inf, [-1.0, -2.5]),
    (np.array([np.inf, 5.0]), np.inf, [np.inf, 5.0]),
    (np.float32(3.0), np.inf, [3.0, 3.0]),
])
def test_check_limits_takes_none_one_number_or_one_per_input(value, default, expected):
    limits = check_limits('u_max', value, 2, default)
    assert limits.dtype == np.float64
    np.testing.assert_array_equal(limits, expected)


@pytest.mark.parametrize('value', [True, '5', [1.0, '2'], [True, 1.0], [1.0, 2.0, 3.0], [],
                                   [np.nan, 1.0], [[1.0], [2.0, 3.0]]])
def test_check_limits_refuses_bools_strings_nan_and_the_wrong_count(value):
    with pytest.raises(ParameterError,
                       match=r'^u_min must be one or 2 numbers \(inf for no limit\), got '):
        check_limits('u_min', value, 2, -np.inf)


@pytest.mark.parametrize('value, expected', [
    (1.5, np.array(1.5)), ([1, 2.5], np.array([1.0, 2.5])),
    ([[0.5, 0.0], [0.0, np.float32(0.5)]], np.array([[0.5, 0.0], [0.0, 0.5]])),
])
def test_real_numbers_keeps_the_shape(value, expected):
    numbers = real_numbers(value)
    assert numbers.dtype == np.float64 and numbers.shape == expected.shape
    np.testing.assert_array_equal(numbers, expected)


@pytest.mark.parametrize('value', [True, '1.5', None, [1.0, 'yes'], [1.0, np.True_],
                                   [[1.0], [2.0, 3.0]]])
def test_real_numbers_is_none_for_anything_but_real_numbers(value):
    assert real_numbers(value) is None


@pytest.mark.parametrize('number, expected', [(1e-300, True), (3.0, True), (0.0, False),
                                              (-1.0, False), (np.inf, False),
                                              (np.nan, False)])
def test_is_positive_finite(number, expected):
    assert is_positive_finite(number) is expected


def _wrong_type_calls():
    """Public core calls given a number, an array or None where they take a core object."""
    from blockroots_ros.core import (AnfisArmax, armax_plant, instability_evidence,
                                     parameter_error_bound, summarize)
    from blockroots_ros.core.plants import two_link_robot
    from blockroots_ros.core.simulation import simulate
    plant = two_link_robot()
    return [
        ('model', lambda bad: parameter_error_bound(bad, np.zeros((50, 2)), np.zeros((50, 2)))),
        ('model', lambda bad: instability_evidence(bad, np.eye(24))),
        ('model', lambda bad: armax_plant(bad, np.eye(2), 0, 'x')),
        ('estimator', lambda bad: AnfisArmax(bad)),
        ('plant', lambda bad: simulate(bad, None, np.zeros((5, 2)))),
        ('controller', lambda bad: simulate(plant, bad, np.zeros((5, 2)))),
        ('record', lambda bad: summarize(bad)),
    ]


@pytest.mark.parametrize('bad, type_name', [(None, 'NoneType'), (np.eye(2), 'ndarray'),
                                            (2.0, 'float')])
def test_a_core_object_argument_of_another_type_is_named(bad, type_name):
    from blockroots_ros.core import WrongTypeError
    from blockroots_ros.core.validation import check_instance
    for name, call in _wrong_type_calls():
        with pytest.raises(WrongTypeError, match=f'^{name} must be an? [A-Za-z]+, got '
                                                 f'{type_name}$'):
            call(bad)
    with pytest.raises(TypeError, match='^x must be a str, got float$'):
        check_instance('x', 1.0, str)
    assert check_instance('x', 'text', str) == 'text'


def test_solvent_and_root_checks_refuse_nan_and_bad_shapes():
    from blockroots_ros.core import block_transpose, check_stable, solvent_eigenvalues
    with pytest.raises(NonFiniteError, match='^desired poles holds 1 NaN or Inf value'):
        check_stable('desired poles', [0.5, np.nan])  # NaN is not inside the unit circle
    with pytest.raises(NotRealError, match='^desired poles must be a numeric array'):
        check_stable('desired poles', 'abc')
    with pytest.raises(ShapeError, match=r'^solvents must have shape \(l, m, m\) with l >= 1, '
                                         r'got \(1, 3, 5\)$'):
        solvent_eigenvalues(np.ones((3, 5)))
    with pytest.raises(NonFiniteError, match='^solvents holds 4 NaN or Inf'):
        solvent_eigenvalues(np.full((2, 2), np.nan))
    values = solvent_eigenvalues([[[0.5, 0.1], [0.0, 0.4]], [[0.3, 0.0], [0.0, 0.2]]])
    np.testing.assert_allclose(values, [0.5, 0.4, 0.3, 0.2], rtol=0, atol=1e-15)
    assert values.dtype == np.complex128
    with pytest.raises(ParameterError, match='^block_size must be a positive integer, got 0$'):
        block_transpose(np.ones((4, 2)), 0)


@pytest.mark.parametrize('function, arguments, message', [
    ('theta_size', (2, None, 2), '^inputs must be a positive integer, got None$'),
    ('example2_data', (3,), '^rng must be a Generator, got int$'),
    ('simulate_switched', ('abc', [], np.zeros((5, 2)), np.zeros((5, 2))),
     '^models must be a non-empty sequence of ArmaxModel, got str$'),
    ('load_plant_file', (1,), '^path must be a str or PathLike, got int$'),  # open(1): stdout
    ('make_plant', (None,), '^name must be a str, got NoneType$'),
    ('spectral_radius', ('abc',), '^coefficients must be a real numeric array'),
    ('polynomial_filter', (np.ones((1, 2, 3)), np.ones((5, 3))),
     r'^coefficients must have shape \(l, p, p\) with l >= 1, got \(1, 2, 3\)$'),
    ('noise_scale_for_snr', (np.ones(2), np.ones(3), 20.0),
     r'^noise_energy must have shape \(2, any\)'),
    ('armax_loss', (None, np.zeros((9, 2)), np.zeros((9, 2))),
     '^model must be an ArmaxModel, got NoneType$'),
])
def test_core_functions_name_a_bad_argument(function, arguments, message):
    import blockroots_ros.core as core
    with pytest.raises((ValueError, TypeError), match=message) as error:
        getattr(core, function)(*arguments)
    assert type(error.value).__name__ in core.exceptions.__all__  # ours, not numpy's
