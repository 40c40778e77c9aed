"""Plants given as files: state-space or ARMAX, with a schedule of switches, validated.

:func:`load_plant_file` reads the YAML and :func:`plant_from_config` checks it and
builds a :class:`~blockroots_ros.core.state_space_plant.StateSpacePlant`; a malformed entry is
refused with its key and the problem named. A continuous-time plant is sampled by
zero-order hold, its schedule's matrices with it; an ARMAX plant's schedule switches
its coefficients.
"""

import os
import warnings
from typing import Any, List, Mapping, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .armax import ArmaxModel, check_model_dimensions
from .exceptions import NotRealError, ParameterError, ShapeError
from .plant_variants import SWITCH_KEYS, checked_switch_step, schedule_switch
from .plants import armax_plant
from .state_space_plant import PlantSwitch, StateSpacePlant, noise_for_snr, zero_order_hold
from .validation import (as_real_array, as_square_matrix, check_bool, check_instance,
                         check_sample_time, check_snr, real_numbers)

__all__ = ['plant_from_config', 'load_plant_file']

_ARMAX_SWITCH_KEYS = SWITCH_KEYS | {'D'}


def _check_minimum_phase(model: ArmaxModel, where: str) -> None:
    """An innovations model needs ``D`` minimum phase."""
    if not model.is_minimum_phase():
        raise ParameterError(f'{where}: D must be minimum phase (roots inside the unit '
                             'circle) for an innovations model')


def _matrix(config: Mapping, key: str, where: str) -> NDArray:
    if key not in config:
        raise ParameterError(f'{where}: missing {key!r}')
    matrix = real_numbers(config[key])  # not YAML's yes or '1.5', nor ragged rows
    if matrix is None:
        raise ParameterError(f'{where}: {key} must be a numeric matrix, got {config[key]!r}')
    return matrix


def plant_from_config(config: Mapping, seed: int = 0, snr_db: Optional[float] = None,
                      where: str = 'plant') -> StateSpacePlant:
    """A plant from a dictionary (the parsed YAML of :func:`load_plant_file`).

    Two forms are accepted::

        type: state_space          # discrete time unless continuous: true
        dt: 0.05
        A: [[...], ...]
        B: [[...], ...]
        C: [[...], ...]
        D: [[0, 0], [0, 0]]        # optional; must be zero
        continuous: false          # true: sampled by zero-order hold at dt
        snr_db: 30                 # per output, against unit white inputs
        process_fraction: 0.5

        type: armax
        dt: 1.0
        A: [[[...]]]               # (l, p, p), index 0 = q^-1
        B: [[[...]]]               # (l, p, m)
        D: [[[...]]]               # (l, p, p)
        noise_cov: [[...]]         # (p, p)

    Both may have ``schedule: [{step: K, A: ..., B: ..., C: ..., label: ...}]``: at
    sample ``K`` the plant's matrices become those given (the others stay). They are
    the state-space matrices of the plant, continuous-time for a ``continuous`` plant
    and then sampled with it; for ``type: armax`` they are ``A``, ``B`` and ``D``
    coefficient stacks like the file's, and the plant's innovations keep
    ``noise_cov``. The noise sizing of a state-space plant stays that of its first
    regime.

    Parameters
    ----------
    config : mapping
        The plant description above.
    seed : int
        Seeds the noise.
    snr_db : float, optional
        Overrides ``snr_db`` of a state-space plant.
    where : str
        Names the source (the file) in the messages.

    Returns
    -------
    StateSpacePlant

    Raises
    ------
    ParameterError
        Naming the key and the problem, for any malformed entry.
    """
    if not isinstance(config, Mapping):
        raise ParameterError(f'{where}: expected a mapping, got {type(config).__name__}')
    kind = config.get('type', 'state_space')
    known = {'type', 'dt', 'A', 'B', 'C', 'D', 'continuous', 'snr_db', 'process_fraction',
             'noise_cov', 'schedule', 'name'}
    unknown = set(config) - known
    if unknown:
        raise ParameterError(f'{where}: unknown key(s) {", ".join(sorted(unknown))}')
    try:
        dt = check_sample_time(config.get('dt', 1.0))
        schedule = config.get('schedule', []) or []
        if not isinstance(schedule, list):
            raise ParameterError(f'{where}: schedule must be a list of switches')
        name = config.get('name', 'user_plant')
        if not isinstance(name, str) or not name:
            raise ParameterError(f'{where}: name must be a non-empty string, got {name!r}')
        if kind == 'state_space':
            A, B, C = (_matrix(config, key, where) for key in 'ABC')
            if 'D' in config and np.any(_matrix(config, 'D', where) != 0):
                raise ParameterError(f'{where}: a direct feedthrough D != 0 is not supported (the '
                                     'observer and the block forms need a strictly proper plant)')
            as_square_matrix(f'{where}: A', A)
            as_real_array(f'{where}: B', B, (A.shape[0], None))
            if check_bool('continuous', config.get('continuous', False)):
                schedule = _sampled_schedule(schedule, A, B, dt)
                A, B = zero_order_hold(A, B, dt)
            as_real_array(f'{where}: C', C, (None, A.shape[0]))
            file_snr = check_snr(config['snr_db']) if 'snr_db' in config else None
            snr = check_snr(snr_db) if snr_db is not None else file_snr
            if snr is None:
                snr = 30.0
            if file_snr is not None and file_snr != snr:
                warnings.warn(f"{where}: the noise is sized for snr_db {snr:g} as asked, not "
                              f"the file's {file_snr:g}", stacklevel=2)
            G, H = noise_for_snr(A, B, C, snr, config.get('process_fraction', 0.5))
            switches = [schedule_switch(item, A, B, C) for item in schedule]
            plant = StateSpacePlant(A, B, C, G, H, dt=dt, seed=seed, schedule=switches,
                                    name=name)
            _check_regimes(plant, where)
            return plant
        if kind == 'armax':
            model = ArmaxModel(*(_matrix(config, key, where) for key in 'ABD'), dt=dt)
            covariance = _matrix(config, 'noise_cov', where)
            if covariance.shape != (model.outputs,) * 2 or np.linalg.eigvalsh(
                    0.5 * (covariance + covariance.T)).min() <= 0:
                raise ParameterError(f'{where}: noise_cov must be a positive definite '
                                     f'{model.outputs}x{model.outputs} matrix')
            _check_minimum_phase(model, where)
            plant = armax_plant(model, covariance, seed, name,
                                _armax_schedule(schedule, model, covariance))
            _check_regimes(plant, where)
            return plant
    except (ShapeError, NotRealError, np.linalg.LinAlgError) as error:
        raise ParameterError(f'{where}: {error}') from error
    except ValueError as error:
        if str(error).startswith(where):
            raise
        raise ParameterError(f'{where}: {error}') from error
    raise ParameterError(f"{where}: type must be 'state_space' or 'armax', got {kind!r}")


def _check_regimes(plant: StateSpacePlant, where: str) -> None:
    """Each regime's innovations ARMAX (xi's reference) exists, the switches' too.

    Made now, not when a run reaches the switch: a switch to matrices that are not
    block observable would otherwise end a run in mid-course.
    """
    for step in [0] + plant.switch_steps():
        try:
            plant.innovations_model(step)
        except ValueError as error:
            regime = 'the nominal matrices' if step == 0 else f'the switch at step {step}'
            raise ParameterError(f'{where}: {regime}: {error}') from error


def load_plant_file(path: str, seed: int = 0, snr_db: Optional[float] = None) -> StateSpacePlant:
    """Read and validate a plant YAML file (see :func:`plant_from_config`).

    Parameters
    ----------
    path : str
    seed : int
        Seeds the plant's noise.
    snr_db : float, optional
        Overrides the file's ``snr_db`` (state-space plants).

    Returns
    -------
    StateSpacePlant

    Raises
    ------
    ParameterError
        If the file cannot be read, is not YAML, or holds a malformed plant (the
        message names the file and the key).
    """
    check_instance('path', path, (str, os.PathLike))
    import yaml

    try:
        with open(path, encoding='utf-8') as stream:
            config = yaml.safe_load(stream)
    except OSError as error:
        raise ParameterError(f'cannot read plant file {path}: {error}') from error
    except yaml.YAMLError as error:
        raise ParameterError(f'plant file {path} is not valid YAML: {error}') from error
    if isinstance(config, Mapping) and 'plant' in config and len(config) == 1:
        config = config['plant']
    return plant_from_config(config, seed=seed, snr_db=snr_db, where=f'plant file {path}')


def _sampled_schedule(schedule: Sequence[Any], A: NDArray, B: NDArray, dt: float) -> List[Any]:
    """A continuous plant's schedule with each entry's ``A`` and ``B`` sampled as the plant's.

    An entry gives the continuous-time matrices of the new regime; one it leaves out is
    the regime's before. Both are then sampled together by zero-order hold at ``dt``, as
    the plant's own are (an ``A`` alone changes the sampled ``B`` too).
    """
    sampled = [item for item in schedule if not isinstance(item, Mapping)]
    entries = [item for item in schedule if isinstance(item, Mapping)]
    continuous_A, continuous_B = A, B
    for item in sorted(entries, key=checked_switch_step):
        if 'variant' in item or ('A' not in item and 'B' not in item):
            sampled.append(item)
            continue
        if 'A' in item:
            continuous_A = as_square_matrix('schedule A', _matrix(item, 'A', 'schedule entry'),
                                            A.shape[0])
        if 'B' in item:
            continuous_B = as_real_array('schedule B', _matrix(item, 'B', 'schedule entry'),
                                         B.shape)
        sampled_A, sampled_B = zero_order_hold(continuous_A, continuous_B, dt)
        sampled.append({**item, 'A': sampled_A, 'B': sampled_B})
    return sampled


def _armax_schedule(schedule: Sequence[Any], model: ArmaxModel,
                    noise_cov: NDArray) -> List[Any]:
    """An ARMAX plant file's schedule, its entries' ``A, B, D`` coefficients made switches.

    An entry gives coefficient stacks like the file's (``(l, p, p)``, ``(l, p, m)``,
    ``(l, p, p)``); one it leaves out is the regime's before. The new model's
    innovations form gives the switch's ``A_o, B_o`` and the noise input ``L_o
    noise_cov^(1/2)``: its innovations keep ``noise_cov``.
    """
    root = np.linalg.cholesky(noise_cov)
    switches = [item for item in schedule if not isinstance(item, Mapping)]
    coefficients = {'A': model.A, 'B': model.B, 'D': model.D}
    for item in sorted((entry for entry in schedule if isinstance(entry, Mapping)),
                       key=lambda entry: checked_switch_step(entry, _ARMAX_SWITCH_KEYS)):
        if 'C' in item:
            raise ParameterError(f'schedule entry at step {item["step"]}: an ARMAX plant switches '
                                 'its A, B and D coefficients; its C is fixed')
        if 'variant' in item or not {'A', 'B', 'D'} & set(item):
            switches.append(item)
            continue
        where = f'schedule entry at step {item["step"]}'
        for key in 'ABD':
            if key in item:
                coefficients[key] = _matrix(item, key, where)
        try:
            switched = check_model_dimensions(where, ArmaxModel(
                coefficients['A'], coefficients['B'], coefficients['D'], dt=model.dt),
                model.outputs, model.inputs, model.order)
        except ShapeError as error:
            raise ParameterError(f'{where}: {error}') from error
        _check_minimum_phase(switched, where)
        form = switched.innovations_form()
        switches.append(PlantSwitch(item['step'], form.A_o, form.B_o,
                                    label=str(item.get('label', '')), G=form.L_o @ root))
    return switches
