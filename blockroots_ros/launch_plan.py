"""Which nodes the self-tuning loop runs as, and the parameters each one is given.

One plan serves ``launch/self_tuning_launch.py``, which turns each entry into a
``launch_ros`` ``Node``, and :func:`blockroots_ros.demo.start_nodes`, which turns
it into the command line ``ros2 run`` would take (:func:`ros_arguments`). So the
tests, which cannot run ``ros2 launch`` here, start the nodes with the
parameters the launch file gives them. Nothing here imports rclpy.

The plant waits for its first sample until ``y`` has as many readers as the plan
starts (the identifier and the observer, and the MCAP logger when recording), so
a recording begins with sample 0.
"""

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence

from .config import load_parameters
from .core.exceptions import ConfigError
from .core.validation import is_integer

__all__ = ['LOOP_EXECUTABLES', 'Y_READERS', 'MODES', 'NodeLaunch', 'loop_plan',
           'ros_arguments']

#: The loop's four nodes, upstream first (the order they are stopped in).
LOOP_EXECUTABLES = ('plant_simulator', 'ml_identifier', 'block_observer',
                    'block_root_controller')
#: The nodes of a plan that subscribe to ``y``.
Y_READERS = frozenset({'ml_identifier', 'block_observer', 'mcap_logger'})
#: The plant's modes: simulated time (the plant publishes ``/clock``) or the wall clock.
MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class NodeLaunch:
    """One node of a plan: its executable (also its node name) and its parameters.

    Attributes
    ----------
    executable : str
        The executable in ``lib/blockroots_ros``; the node has the same name.
    params_file : str
        The parameter file it reads first.
    overrides : dict
        Parameters that win over the file.
    """

    executable: str
    params_file: str
    overrides: Dict[str, Any] = field(default_factory=dict)


def loop_plan(params_file: str, mode: str = 'lockstep', steps: int = 0,
              record: str = '', y_readers: Optional[int] = None,
              executables: Sequence[str] = LOOP_EXECUTABLES) -> List[NodeLaunch]:
    """The nodes that run the loop of ``params_file``, with their parameters.

    Parameters
    ----------
    params_file : str
        The ROS 2 parameter file every node reads (``config/<plant>.yaml``).
    mode : {'lockstep', 'realtime'}
        The plant's mode. In lockstep the plant publishes ``/clock`` and the other
        nodes run on it (``use_sim_time``).
    steps : int
        Samples the plant runs; 0 runs forever.
    record : str
        An MCAP file to record every topic to, with ``mcap_logger`` (the last
        node of the plan, so stopped last); ``''`` records nothing.
    y_readers : int, optional
        How many readers of ``y`` the plant waits for before its first sample. By
        default the plan's readers of ``y`` (:data:`Y_READERS`, the logger among
        them), or the file's ``wait_for_subscribers`` if it sets one, plus one
        when recording.
    executables : sequence of str
        The loop's nodes to start (a subset of :data:`LOOP_EXECUTABLES`).

    Returns
    -------
    plan : list of NodeLaunch
        The plant first, the logger (if any) last.

    Raises
    ------
    ConfigError
        For a mode other than :data:`MODES`, a negative or fractional ``steps`` or
        ``y_readers``, an executable that is not one of the loop's, a parameter
        file that :func:`~blockroots_ros.config.load_parameters` refuses, or a
        ``record`` file that exists already (the logger would refuse to write over
        it, and the plant would wait for it for ever).
    """
    if mode not in MODES:
        raise ConfigError(f'mode must be one of {", ".join(MODES)}; got {mode!r}')
    for name, value in (('steps', steps), ('y_readers', y_readers)):
        if value is not None and not (is_integer(value) and value >= 0):
            raise ConfigError(f'{name} must be a whole number of at least 0; got {value!r}')
    unknown = [name for name in executables if name not in LOOP_EXECUTABLES]
    if unknown:
        raise ConfigError(f'not a node of the loop: {", ".join(unknown)} (the loop has '
                          f'{", ".join(LOOP_EXECUTABLES)})')
    if record and os.path.lexists(record):
        raise ConfigError(f'the recording {record} exists already; name another file, or '
                          'move that one away')
    names = list(executables) + (['mcap_logger'] if record else [])
    given = load_parameters(params_file).get('wait_for_subscribers')  # refuses a bad file
    if y_readers is None:
        y_readers = sum(name in Y_READERS for name in names) if given is None else \
            int(given) + bool(record)
    lockstep = mode == 'lockstep'
    overrides = {'plant_simulator': {'mode': mode, 'steps': int(steps),
                                     'wait_for_subscribers': int(y_readers)},
                 'mcap_logger': {'path': os.path.abspath(record)}}
    return [NodeLaunch(name, params_file, overrides.get(name, {'use_sim_time': lockstep}))
            for name in names]


def ros_arguments(node: NodeLaunch, namespace: str) -> List[str]:
    """The ``--ros-args`` part of the command line that starts ``node`` in ``namespace``.

    Parameters
    ----------
    node : NodeLaunch
        One entry of :func:`loop_plan`.
    namespace : str
        The namespace to start it in (``-r __ns:=``).

    Returns
    -------
    arguments : list of str
        ``--ros-args --params-file FILE -r __ns:=NAMESPACE`` and, for each
        override, ``-p name:=value`` with the value written as YAML (a string is
        quoted, so that a path such as ``1.mcap`` or ``true`` stays a string).
    """
    arguments = ['--ros-args', '--params-file', node.params_file, '-r', f'__ns:={namespace}']
    for name, value in node.overrides.items():
        arguments += ['-p', f'{name}:={json.dumps(value)}']
    return arguments
