"""Loop parameters: one flat set shared by the ROS nodes and the offline simulator.

The files in ``config/`` are ROS 2 parameter files (``--params-file``); the
offline simulator reads the same files. :data:`DEFAULTS` lists every
parameter with its default; :func:`build_plant`, :func:`build_controller` and
:func:`build_reference` turn a parameter set into core objects, validating it
first so that a bad configuration fails before the run starts.
"""

import difflib
import os
import warnings
from typing import Any, Dict, Iterable, Mapping, Optional

import numpy as np

from .core.exceptions import ConfigError
from .core.plants import PLANT_NAMES, make_plant
from .core.state_space_plant import StateSpacePlant
from .core.recursive_armax import BATCH_CHECK_LEVEL
from .core.self_tuning import UNSTABLE_EVIDENCE, DesiredRoots, SelfTuningController
from .core.simulation import square_wave
from .core.validation import is_integer, is_real_number, real_numbers

__all__ = ['DEFAULTS', 'NODE_PARAMETERS', 'NODE_NAMES', 'unknown_parameters',
           'load_parameters', 'config_path', 'shipped_file', 'plant_file_path',
           'desired_roots', 'build_plant', 'check_loop_parameters',
           'build_controller', 'build_reference', 'finite_numbers', 'ConfigError']


DEFAULTS: Dict[str, Any] = {
    'plant': 'two_link_robot',
    'order': 2,
    'outputs': 2,
    'inputs': 2,
    'seed': 0,
    'snr_db': 30.0,
    'uncertainty': 0.04,
    'sample_time': 0.05,
    'schedule': [''],
    'desired_poles_real': [0.85, 0.8, 0.75, 0.7],
    'desired_poles_imag': [0.0, 0.0, 0.0, 0.0],
    'desired_solvents': [0.0],
    'solvent_choice': 'robust',
    'identifier_method': 'rml',
    'forgetting': 1.0,
    'dither': 0.1,
    'excitation': 1.0,
    'excitation_hold': 1,
    'u_min': [-20.0, -20.0],
    'u_max': [20.0, 20.0],
    'design_method': 'controllable',
    'close_loop_xi': 0.01,
    'max_gain_norm': 1e4,
    'rechoose_change': 0.1,
    'rechoose_interval': 50,
    'anfis': False,
    'estimate_delay': 0,
    # the change detector is on unless a file turns it off (0): without it, and with
    # forgetting 1, the estimate cannot follow a plant that changes
    'change_threshold': 8.0,
    'restart_covariance': 1.0,
    'refit_samples': -1,
    'batch_checks': 3,
    'batch_check_level': BATCH_CHECK_LEVEL,
    'unstable_evidence': UNSTABLE_EVIDENCE,
    'saturation': 'clip',
    'adaptation': True,
    'reference_amplitude': [0.5, 0.25],
    'reference_period': 600,
    'reference_start': 0,
}


#: Parameters that only the nodes read (rates, topics, log files, timeouts; the
#: offline simulator has no use for them), and those rclpy gives every node. A
#: parameter file may set them beside the loop's :data:`DEFAULTS`.
NODE_PARAMETERS = frozenset({
    'diagnostics_period', 'discovery_period', 'flush_interval', 'input_timeout',
    'lockstep_timeout', 'loop', 'mode', 'nice', 'overwrite', 'path', 'paused', 'publish_clock',
    'publish_reference', 'rate', 'realtime_priority', 'start_offset', 'startup_timeout',
    'steps', 'topics', 'wait_for_subscribers', 'warmup',
    'use_sim_time', 'start_type_description_service',
})
#: The names of this package's nodes: a parameter file's sections for them (and ``/**``)
#: are read, those for other nodes are not.
NODE_NAMES = frozenset({'plant_simulator', 'ml_identifier', 'block_observer',
                        'block_root_controller', 'mcap_logger', 'mcap_replay'})


def unknown_parameters(names: Iterable[str]) -> Dict[str, Optional[str]]:
    """The names that no part of the package reads, each with its closest known name.

    A name is known if it is in :data:`DEFAULTS` or :data:`NODE_PARAMETERS`, or is one
    of rclpy's ``qos_overrides.*``. The closest known name (``difflib``, ``None`` if
    nothing is close) is for the error message: a misspelt ``forgeting`` would
    otherwise leave ``forgetting`` at its default without a word.
    """
    known = sorted(set(DEFAULTS) | NODE_PARAMETERS)
    unknown: Dict[str, Optional[str]] = {}
    for name in names:
        name = str(name)
        if name in DEFAULTS or name in NODE_PARAMETERS or name.startswith('qos_overrides.'):
            continue
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.75)
        unknown[name] = close[0] if close else None
    return unknown


def _describe_unknown(unknown: Mapping[str, Optional[str]]) -> str:
    return ', '.join(f'{name!r}' + (f' (did you mean {close!r}?)' if close else '')
                     for name, close in unknown.items())


def _applies_here(section_name: str) -> bool:
    """Whether a parameter file's section is for ``/**`` or one of :data:`NODE_NAMES`."""
    last = str(section_name).rstrip('/').rsplit('/', 1)[-1]
    return last in ('**', '*') or last in NODE_NAMES


def _flatten(parameters: Mapping, prefix: str = '') -> Dict[str, Any]:
    """Nested mappings flattened as ROS reads them, with dots.

    ``{'qos_overrides': {'/y': ...}}`` gives ``qos_overrides./y...``; lists and
    scalars are values.
    """
    flat: Dict[str, Any] = {}
    for key, value in parameters.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def shipped_file(name: str) -> str:
    """A file of the package's ``config/``: in the installed share folder, else the source tree.

    A name that is in neither gives the path where it would be (the share folder's when
    the package is installed), for the error message.
    """
    source = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                          'config', name)
    try:
        from ament_index_python.packages import get_package_share_directory
        candidate = os.path.join(get_package_share_directory('blockroots_ros'), 'config', name)
    except (ImportError, LookupError, ValueError, OSError):
        return source  # not installed, or no ament index in this environment
    if os.path.isfile(candidate) or not os.path.isdir(os.path.dirname(source)):
        return candidate
    return source


def config_path(plant: str) -> str:
    """The shipped parameter file for a plant (:func:`shipped_file` of ``<plant>.yaml``)."""
    return shipped_file(f'{plant}.yaml')


def plant_file_path(name: str) -> str:
    """The plant file that ``plant`` names.

    The path as given if that file exists, or if it has a folder; else the shipped file
    of that name in ``config/`` (``quadruple_tank_plant.yaml``), so that a parameter
    file can name a shipped plant file from any working directory.
    """
    if os.path.isfile(name) or os.path.isabs(name) or os.path.dirname(name):
        return name
    shipped = shipped_file(name)
    return shipped if os.path.isfile(shipped) else name


#: Parameters that take one number or one per input (``dynamic_typing`` on the node).
_AMPLITUDES = frozenset({'dither', 'excitation'})


def _type_error(key: str, value: Any) -> Optional[str]:
    """What ``value`` must be to stand for the parameter ``key``, or None if it may.

    The kind is that of the :data:`DEFAULTS` value, as the nodes declare it: a bool
    needs a bool, an integer an integer, a number a number (an integer is taken), a
    string a string, a list of strings strings. A list of numbers is checked by
    :func:`finite_numbers` where it is read, and an amplitude by the controller.
    """
    default = DEFAULTS[key]
    if key in _AMPLITUDES:
        return None
    if isinstance(default, bool):
        return None if isinstance(value, (bool, np.bool_)) else 'true or false'
    if isinstance(default, int):
        return None if is_integer(value) else 'an integer'
    if isinstance(default, float):
        return None if is_real_number(value) else 'a number'
    if isinstance(default, str):
        return None if isinstance(value, str) else 'a string'
    if all(isinstance(item, str) for item in default):
        strings = isinstance(value, (list, tuple)) and all(isinstance(item, str)
                                                           for item in value)
        return None if strings else 'a list of strings'
    return None


def _check_types(parameters: Mapping[str, Any], where: str) -> None:
    for key, value in parameters.items():
        if key in DEFAULTS:
            expected = _type_error(key, value)
            if expected is not None:
                raise ConfigError(f'{where}{key} must be {expected}, got {value!r}')


def load_parameters(path: Optional[str] = None, overrides: Optional[Mapping] = None
                    ) -> Dict[str, Any]:
    """Merge :data:`DEFAULTS`, the sections of ``path`` for this package, then ``overrides``.

    Parameters
    ----------
    path : str, optional
        A ROS 2 parameter file. Its ``ros__parameters`` sections for ``/**`` and for
        the nodes of :data:`NODE_NAMES` (under any namespace) are merged in file
        order; sections for other nodes are skipped, with a ``UserWarning`` naming
        them, since the nodes of this package would not read them either.
    overrides : mapping, optional
        Values that win over the file; a ``None`` value is skipped.

    Returns
    -------
    parameters : dict
        Every key of :data:`DEFAULTS`, plus whatever node-only parameters
        (:data:`NODE_PARAMETERS`) the file sets.

    Raises
    ------
    ConfigError
        If the file cannot be read or parsed, is not a mapping of node names to
        parameters, or it or ``overrides`` sets a parameter that nothing reads
        (:func:`unknown_parameters`; a misspelt name would leave the real one at its
        default), or sets one to a value of the wrong kind: ``anfis: 'false'`` or
        ``seed: 1.7`` are refused, not read as true and 1.
    """
    import yaml

    parameters = dict(DEFAULTS)
    if path is not None:
        try:
            with open(path, encoding='utf-8') as stream:
                content = yaml.safe_load(stream) or {}
        except OSError as error:
            raise ConfigError(f'cannot read parameter file {path}: {error}') from error
        except yaml.YAMLError as error:
            raise ConfigError(f'parameter file {path} is not valid YAML: {error}') from error
        if not isinstance(content, Mapping):
            raise ConfigError(f'parameter file {path} must map node names to parameters')
        skipped = []
        for section_name, section in content.items():
            if not (isinstance(section, Mapping)
                    and isinstance(section.get('ros__parameters'), Mapping)):
                raise ConfigError(f'parameter file {path}: section {section_name!r} must '
                                  'hold a ros__parameters mapping')
            if not _applies_here(section_name):
                skipped.append(str(section_name))
                continue
            values = _flatten(section['ros__parameters'])
            unknown = unknown_parameters(values)
            if unknown:
                raise ConfigError(f'parameter file {path}, section {section_name!r}: no node '
                                  f'of blockroots_ros reads {_describe_unknown(unknown)}')
            _check_types(values, f'parameter file {path}, section {section_name!r}: ')
            parameters.update(values)
        if skipped:
            warnings.warn(f'parameter file {path}: sections {", ".join(skipped)} are for '
                          f'no node of blockroots_ros ({", ".join(sorted(NODE_NAMES))} or '
                          '/**) and were skipped', UserWarning, stacklevel=2)
    if overrides:
        values = {key: value for key, value in overrides.items() if value is not None}
        unknown = unknown_parameters(values)
        if unknown:
            raise ConfigError(f'no node of blockroots_ros reads {_describe_unknown(unknown)}')
        _check_types(values, '')
        parameters.update(values)
    return parameters


def finite_numbers(name: str, value: object, count: Optional[int] = None) -> np.ndarray:
    """``value`` as a finite float vector (of ``count`` entries), else :class:`ConfigError`.

    Nested lists are flattened. A bool or a string is refused, not converted: YAML
    reads ``yes`` as true and ``'1.5'`` as a string, and neither is a number here.
    """
    values = real_numbers(value)
    if values is None:
        raise ConfigError(f'{name} must be a list of numbers, got {value!r}')
    values = values.ravel()
    if count is not None:
        _check_count(name, values, count)
    if not np.all(np.isfinite(values)):
        raise ConfigError(f'{name} holds NaN or Inf')
    return values


def _check_count(name: str, values: np.ndarray, count: int) -> None:
    """Raise :class:`ConfigError` unless the flat ``values`` hold ``count`` entries."""
    if values.size != count:
        raise ConfigError(f'{name} must hold {count} numbers, got {values.size}')


def _numbers(parameters: Mapping, key: str, count: Optional[int] = None) -> np.ndarray:
    return finite_numbers(key, parameters[key], count)


def desired_roots(parameters: Mapping, inputs: int, order: int) -> DesiredRoots:
    """``DesiredRoots`` from ``desired_solvents`` (if given) or ``desired_poles_real/imag``."""
    count = inputs * order
    try:
        given = finite_numbers('desired_solvents', parameters.get('desired_solvents', []))
        # [] or [0.0] mean "none" (ROS parameters cannot be empty arrays)
        if given.size > 1 or (given.size == 1 and given[0] != 0.0):
            _check_count('desired_solvents', given, order * inputs * inputs)
            return DesiredRoots.from_solvents(given.reshape(order, inputs, inputs))
        real = _numbers(parameters, 'desired_poles_real')
        imag = _numbers(parameters, 'desired_poles_imag')
        if real.size != count:
            raise ConfigError(f'desired_poles_real must hold n = m l = {count} poles for this '
                              f'plant and order, got {real.size}')
        if imag.size != real.size:
            raise ConfigError(f'desired_poles_imag must hold {real.size} numbers like '
                              f'desired_poles_real, got {imag.size}')
        latent = 'unit' if parameters.get('solvent_choice') == 'unit' else 'minimum_gain'
        return DesiredRoots.from_eigenvalues(real + 1j * imag, inputs, latent=latent)
    except ConfigError:
        raise
    except ValueError as error:
        raise ConfigError(f'desired roots: {error}') from error


def build_plant(parameters: Mapping) -> StateSpacePlant:
    """The plant named by ``plant`` (a built-in name or a YAML file)."""
    name = str(parameters['plant'])
    options: Dict[str, Any] = {'seed': int(parameters['seed'])}
    schedule = [item for item in (parameters.get('schedule', []) or []) if item]
    uncertainty = _setting(parameters, 'uncertainty')
    if name != 'two_link_robot' and uncertainty != DEFAULTS['uncertainty']:
        raise ConfigError(f'uncertainty {uncertainty!r} is the model uncertainty of the '
                          f'two-link robot; the plant {name} has none to set')
    if name == 'two_link_robot':
        options.update(snr_db=float(parameters['snr_db']),
                       uncertainty=float(parameters['uncertainty']), schedule=schedule)
    elif name == 'jet':
        options.update(snr_db=float(parameters['snr_db']), dt=float(parameters['sample_time']),
                       schedule=schedule)
    elif name == 'armax_example':
        options.update(snr_db=float(parameters['snr_db']), schedule=schedule)
    elif name == 'two_link_arm':
        options.update(snr_db=float(parameters['snr_db']), schedule=schedule)
    elif name.endswith(('.yaml', '.yml')):
        if schedule:
            raise ConfigError(f'schedule {schedule!r} switches the built-in plants; a plant '
                              f"file's switches go in its own schedule ({name})")
        name = plant_file_path(name)
        options.update(snr_db=float(parameters['snr_db']))
    else:
        raise ConfigError(f'unknown plant {name!r}; choose one of {", ".join(PLANT_NAMES)} or '
                          'a .yaml file')
    try:
        return make_plant(name, **options)
    except ConfigError:
        raise
    except ValueError as error:
        raise ConfigError(f'plant {name}: {error}') from error


def check_loop_parameters(parameters: Mapping, plant: StateSpacePlant) -> None:
    """Refuse a ``sample_time``, ``outputs``, ``inputs`` or ``order`` the plant does not have.

    The nodes stamp sample ``k`` at ``k T`` with their ``sample_time`` and match the
    loop's messages by those stamps, so a plant with another ``T`` (the robot's 0.05 s,
    Example 2's 1 s, a plant file's ``dt``; the jet is sampled at ``sample_time``) would
    stall the loop; and they size every message by ``outputs``, ``inputs`` and
    ``order``, so a plant of other sizes would have all its messages dropped.

    Raises
    ------
    ConfigError
        Naming the parameter, its value and the plant's.
    """
    sample_time = float(parameters['sample_time'])
    if not np.isclose(sample_time, plant.dt, rtol=1e-9, atol=0.0):
        raise ConfigError(f'sample_time is {sample_time:g} s but the plant {plant.name} has '
                          f'T = {plant.dt:g} s; every node stamps sample k at k T, so set '
                          f'sample_time: {plant.dt!r} in the parameter file')
    sizes = (('outputs', plant.p, 'p'), ('inputs', plant.m, 'm'), ('order', plant.order,
                                                                 'order l = n / p'))
    for key, value, meaning in sizes:
        given = _setting(parameters, key)
        if given != value:
            raise ConfigError(f'{key} is {given!r} but the plant {plant.name} has {meaning} = '
                              f'{value}; every node sizes its messages by it, so set {key}: '
                              f'{value} in the parameter file')


def build_controller(parameters: Mapping, plant: StateSpacePlant) -> SelfTuningController:
    """A controller for ``plant`` from the parameters; checks the order fits the plant."""
    order = int(parameters['order'])
    if order < 1 or plant.n != order * plant.p:
        raise ConfigError(f'order {order} does not fit the plant {plant.name}: it has n = '
                          f'{plant.n} states and p = {plant.p} outputs, so l = n / p = '
                          f'{plant.n // plant.p}')
    desired = desired_roots(parameters, plant.m, order)
    method = str(parameters['identifier_method'])
    if method not in ('rml', 'rels'):
        raise ConfigError(f"identifier_method must be 'rml' or 'rels', got {method!r}")
    change_threshold = float(_setting(parameters, 'change_threshold'))
    if not (np.isfinite(change_threshold) and change_threshold >= 0):
        raise ConfigError(f'change_threshold must be 0 (off) or positive, got {change_threshold}')
    try:
        return SelfTuningController(
            plant.p, plant.m, order, desired, method=method, forgetting=parameters['forgetting'],
            dither=parameters['dither'], excitation=parameters['excitation'],
            u_min=_numbers(parameters, 'u_min', plant.m),
            u_max=_numbers(parameters, 'u_max', plant.m),
            design_method=str(parameters['design_method']),
            close_loop_xi=parameters['close_loop_xi'], seed=int(parameters['seed']),
            max_gain_norm=_setting(parameters, 'max_gain_norm'),
            rechoose_change=_setting(parameters, 'rechoose_change'),
            rechoose_interval=_setting(parameters, 'rechoose_interval'),
            dt=plant.dt, solvent_objective=str(parameters['solvent_choice'])
            if parameters['solvent_choice'] != 'unit' else 'robust',
            anfis=bool(_setting(parameters, 'anfis')),
            estimate_delay=int(_setting(parameters, 'estimate_delay')),
            change_threshold=change_threshold or None,
            restart_covariance=float(_setting(parameters, 'restart_covariance')),
            refit_samples=_refit_samples(parameters),
            batch_checks=_setting(parameters, 'batch_checks'),
            batch_check_level=_setting(parameters, 'batch_check_level'),
            unstable_evidence=_setting(parameters, 'unstable_evidence'),
            saturation=str(_setting(parameters, 'saturation')),
            excitation_hold=_setting(parameters, 'excitation_hold'),
            adaptation=_setting(parameters, 'adaptation'))
    except ValueError as error:
        raise ConfigError(str(error)) from error


def build_reference(parameters: Mapping, steps: int, outputs: int) -> np.ndarray:
    """Square-wave references (Fig. 5): ``reference_amplitude`` per output."""
    amplitude = _numbers(parameters, 'reference_amplitude', outputs)
    period = int(parameters['reference_period'])
    if period < 2:
        raise ConfigError(f'reference_period must be at least 2 steps, got {period}')
    return square_wave(steps, amplitude, [period] * outputs,
                       start=int(parameters['reference_start']))


def _refit_samples(parameters: Mapping[str, Any]) -> Optional[int]:
    """``refit_samples`` of the identifier: ``None`` (automatic) for a negative value."""
    value = _setting(parameters, 'refit_samples')
    if not is_integer(value):
        raise ConfigError(f'refit_samples must be an integer (-1 automatic, 0 off), got '
                          f'{value!r}')
    return None if value < 0 else value


def _setting(parameters: Mapping[str, Any], key: str) -> Any:
    """``parameters[key]``, or its :data:`DEFAULTS` value for a mapping without it."""
    return parameters.get(key, DEFAULTS[key])
