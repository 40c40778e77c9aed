"""Shared pieces of the nodes: QoS, time stamps, named vectors, parameters, main().

Messages: every vector travels as a ``sensor_msgs/JointState`` -- stamped, with
one name per value -- so that ``u``, ``y``, ``r``, the state, the parameters and
the gains of one sample carry the same stamp. The stamp of sample ``k`` is
exactly ``k * T`` (integer nanoseconds), so the step is recovered exactly.
"""

import concurrent.futures
import contextlib
import gc
import math
import os
import signal
import sys
import threading
import warnings
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence

import numpy as np
import rclpy
import rclpy.executors
import rclpy.logging
import rclpy.signals
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState

from ..config import finite_numbers  # noqa: F401  (re-exported for the nodes)
from ..config import unknown_parameters
from ..core.exceptions import ConfigError, DivergedError
from .joint_state_wire import JointStateWire, WireSample

__all__ = [
    'LOOP_QOS', 'LATCHED_QOS', 'step_stamp', 'stamp_step', 'vector_message', 'named_values',
    'theta_names', 'matrix_names', 'declare', 'ParameterGuard', 'DropCounter', 'run',
    'run_nodes', 'make_executor', 'EXECUTORS', 'LoopPublisher', 'loop_subscription',
    'sample_step', 'take_vector', 'valid_message', 'DaemonExecutor',
    'declare_realtime_priority', 'set_realtime_priority', 'process_threads',
    'warn_unknown_parameters', 'warnings_to_log',
]

#: The loop topics: reliable, deep enough that lockstep never drops a sample, and
#: transient-local so that a subscriber matched late still gets the samples it missed.
LOOP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Slow-changing facts (the true plant parameters): late joiners get the last one.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def nanoseconds(sample_time: float) -> int:
    """The sample time in integer nanoseconds."""
    return int(round(sample_time * 1e9))


def step_stamp(step: int, sample_time: float) -> Time:
    """The stamp of sample ``step``: exactly ``step * T``."""
    total = step * nanoseconds(sample_time)
    return Time(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def stamp_step(stamp: Time, sample_time: float) -> Optional[int]:
    """The sample index of a stamp, or ``None`` if the stamp is not a multiple of ``T``."""
    return _step_of(stamp.sec * 1_000_000_000 + stamp.nanosec, sample_time)


def _step_of(stamp_ns: int, sample_time: float) -> Optional[int]:
    step, remainder = divmod(stamp_ns, nanoseconds(sample_time))
    return int(step) if remainder == 0 else None


def vector_message(step: int, sample_time: float, names: Sequence[str],
                   values: Iterable[float], field: str = 'position') -> JointState:
    """A JointState holding ``values`` under ``names`` in ``field``."""
    message = JointState()
    message.header.stamp = step_stamp(step, sample_time)
    message.name = list(names)
    setattr(message, field, [float(value) for value in values])
    return message


def named_values(message: JointState, field: str = 'position') -> Dict[str, float]:
    """``{name: value}`` of a JointState field; empty if the lengths disagree."""
    values = list(getattr(message, field))
    if len(values) != len(message.name):
        return {}
    return dict(zip(message.name, values))


def matrix_names(symbol: str, rows: int, columns: int) -> List[str]:
    """``symbol[i,j]`` with 1-based indices, row-major."""
    return [f'{symbol}[{i + 1},{j + 1}]' for i in range(rows) for j in range(columns)]


def theta_names(outputs: int, inputs: int, order: int) -> List[str]:
    """Names of theta in eq. 42's order: ``A1[1,1] .. Al[p,p], B1[1,1] .., D1[1,1] ..``."""
    names: List[str] = []
    for symbol, width in (('A', outputs), ('B', inputs), ('D', outputs)):
        for lag in range(1, order + 1):
            names += matrix_names(f'{symbol}{lag}', outputs, width)
    return names


def declare(node: Node, name: str, default: Any, description: str, read_only: bool = False,
            low: Optional[float] = None, high: Optional[float] = None, step: float = 0.0,
            dynamic_typing: bool = False) -> Parameter:
    """Declare a parameter with a descriptor (description, range, read-only).

    ``dynamic_typing`` lets the parameter take another type than its default's (one
    number or a list of numbers, say); its node must then check the value itself.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only,
                                     dynamic_typing=dynamic_typing)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                                     step=int(step))]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low), to_value=float(high), step=float(step))]
    return node.declare_parameter(name, default, descriptor)


def warn_unknown_parameters(node: Node) -> Dict[str, Optional[str]]:
    """Log a warning for each parameter given to ``node`` that no node of the package reads.

    ROS 2 ignores a ``--params-file`` or ``-p`` value for a parameter the node does not
    declare, so a misspelt ``forgeting`` would leave ``forgetting`` at its default
    without a word. One parameter file serves all the nodes, so a name counts as
    known if any of them reads it (:func:`blockroots_ros.config.unknown_parameters`).

    Returns
    -------
    unknown : dict
        Each unknown name with the closest known one (or ``None``).
    """
    # rclpy keeps the overrides that apply to this node (file and command line) here;
    # it has no public getter for those it did not declare
    given = getattr(node, '_parameter_overrides', {}) or {}
    unknown = unknown_parameters(given)
    for name, close in unknown.items():
        hint = f'; did you mean {close!r}?' if close else ''
        node.get_logger().warning(f'parameter {name!r} is read by no node of blockroots_ros '
                                  f'and is ignored{hint}')
    return unknown


@contextlib.contextmanager
def warnings_to_log(node: Node, category: type = UserWarning) -> Iterator[None]:
    """Log the warnings of ``category`` raised in the block on ``node``'s logger.

    The core warns through :mod:`warnings` (a threshold a fitting model would
    pass, say), which a node would print to stderr once per line of code; a ROS
    user reads ``/rosout``. Each warning is logged every time; other warnings
    pass on unchanged.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', category)
        yield
    for warning in caught:
        if issubclass(warning.category, category):
            node.get_logger().warning(str(warning.message))
        else:
            warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                   warning.lineno)


class ParameterGuard:
    """Validates a proposed parameter set as a whole; nothing changes if it is refused.

    ``checks`` maps a parameter name to a function that takes the complete
    proposed values (current ones updated by the request) and raises
    ``ValueError`` naming the problem; ``apply`` then applies an accepted set.
    """

    def __init__(self, node: Node, checks: Dict[str, Callable[[Dict], None]],
                 apply: Callable[[Dict], None]):
        self.node = node
        self.checks = checks
        self.apply = apply
        node.add_on_set_parameters_callback(self._callback)

    def _callback(self, parameters) -> SetParametersResult:
        proposed = {name: self.node.get_parameter(name).value
                    for name in self.checks if self.node.has_parameter(name)}
        changed = {}
        for parameter in parameters:
            proposed[parameter.name] = parameter.value
            changed[parameter.name] = parameter.value
        try:
            for name in changed:
                if name in self.checks:
                    self.checks[name](proposed)
            self.apply(changed, proposed)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)


class DropCounter:
    """Counts dropped messages per kind and warns at most every ``interval`` s per kind."""

    def __init__(self, node: Node, interval: float = 5.0):
        self.node = node
        self.interval = interval
        self.counts: Dict[str, int] = {}
        self._last: Dict[str, float] = {}

    def __call__(self, kind: str, why: str = '') -> None:
        """Count one dropped ``kind`` message and maybe warn."""
        import time
        self.counts[kind] = self.counts.get(kind, 0) + 1
        now = time.monotonic()
        if now - self._last.get(kind, -np.inf) >= self.interval:
            self._last[kind] = now
            detail = f': {why}' if why else ''
            self.node.get_logger().warning(
                f'dropped a malformed {kind} ({self.counts[kind]} so far){detail}')

    @property
    def total(self) -> int:
        """All dropped messages."""
        return sum(self.counts.values())


class LoopPublisher:
    """A loop topic's publisher: :meth:`publish` sends sample ``step``'s values.

    The JointState goes out as CDR bytes written by a :class:`JointStateWire`,
    with ``names`` in every message and the values in ``field``.
    """

    def __init__(self, node: Node, topic: str, names: Sequence[str], sample_time: float,
                 field: str = 'position', qos: QoSProfile = LOOP_QOS):
        self.wire = JointStateWire(names, field)
        self.period_ns = nanoseconds(sample_time)
        self.publisher = node.create_publisher(JointState, topic, qos)

    def publish(self, step: int, values: Iterable[float]) -> None:
        """Publish ``values`` stamped ``step * T``."""
        self.publisher.publish(self.wire.encode(step * self.period_ns, values))

    def get_subscription_count(self) -> int:
        """The matched subscriptions, as ``Publisher.get_subscription_count``."""
        return self.publisher.get_subscription_count()


def loop_subscription(node: Node, topic: str, callback: Callable[[Optional[WireSample]], None],
                      field: str = 'position', qos: QoSProfile = LOOP_QOS) -> Subscription:
    """Subscribe to a loop topic's raw bytes; ``callback`` gets them decoded.

    ``callback`` receives a :class:`WireSample` of ``field``, or ``None`` if the
    bytes are not a JointState.
    """
    wire = JointStateWire(field=field)
    return node.create_subscription(JointState, topic, lambda data: callback(wire.decode(data)),
                                    qos, raw=True)


def sample_step(sample: Optional[WireSample], sample_time: float) -> Optional[int]:
    """The sample index of a decoded message, or ``None`` (no message, or off the grid)."""
    return None if sample is None else _step_of(sample.stamp_ns, sample_time)


def take_vector(sample: Optional[WireSample], count: int, sample_time: float,
                drop: 'DropCounter', kind: str, into: Dict[int, np.ndarray]) -> bool:
    """Store a decoded message's values under its sample index in ``into``.

    A message that is garbled, whose stamp is not a multiple of ``T``, or whose
    values have the wrong length or a non-finite entry, is counted by ``drop``
    as a malformed ``kind``. Returns whether it was stored.
    """
    step = sample_step(sample, sample_time)
    if step is None or not valid_message(sample.values, count):
        drop(kind)
        return False
    into[step] = sample.values
    return True


def valid_message(values: Sequence[float], count: int) -> bool:
    """Whether a received vector has the right length and only finite values."""
    if isinstance(values, np.ndarray):
        return values.shape == (count,) and bool(np.isfinite(values).all())
    return len(values) == count and all(math.isfinite(value) for value in values)


#: Executors a process can spin its nodes on; the environment variable
#: ``BLOCKROOTS_EXECUTOR`` picks one (default ``'events'``).
EXECUTORS = ('events', 'single')


def make_executor(kind: Optional[str] = None) -> rclpy.executors.Executor:
    """The executor the nodes spin on.

    ``'events'`` (the default) is rclpy's ``EventsExecutor``
    (``rclpy.experimental``, Jazzy): it dispatches in C++ instead of rebuilding
    a wait set in Python for every callback, which roughly halves the CPU a
    message costs a node (``benchmarks/bench_loop.py`` measures both).
    ``'single'`` is the classic ``SingleThreadedExecutor``.

    Parameters
    ----------
    kind : {'events', 'single'}, optional
        Defaults to ``$BLOCKROOTS_EXECUTOR``, else ``'events'``.
    """
    kind = kind or os.environ.get('BLOCKROOTS_EXECUTOR', 'events')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single':
        return rclpy.executors.SingleThreadedExecutor()
    raise ConfigError(f"BLOCKROOTS_EXECUTOR must be one of {', '.join(EXECUTORS)}, got {kind!r}")


def run_nodes(nodes: Sequence[Node], executor_kind: Optional[str] = None) -> int:
    """Spin nodes on one executor until SIGINT/SIGTERM; shut down in the safe order.

    ``executor_kind`` is passed to :func:`make_executor`.

    The order is executor shutdown, node destruction, then ``rclpy.shutdown()``:
    letting a signal shut the context down first can crash rclpy at exit. So the
    signal only sets a flag, which the spin loop checks every 100 ms.

    Returns
    -------
    status : int
        0, or 1 if a node's loop diverged until its numbers overflowed
        (:class:`~blockroots_ros.core.exceptions.DivergedError` from a callback):
        nothing it would compute next means anything, so the process stops, and
        logs why, with no traceback.
    """
    stop = threading.Event()
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop.set())
    executor = make_executor(executor_kind)
    for node in nodes:
        executor.add_node(node)
    status = 0
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except DivergedError as error:
        logger = nodes[0].get_logger() if len(nodes) == 1 else \
            rclpy.logging.get_logger('blockroots_ros')
        logger.error(f'{error}; stopping')
        status = 1
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


def run(factories: Sequence[Callable[[], Node]], args: Optional[List[str]] = None) -> int:
    """``main()`` of the ros2/examples skeleton for one or several nodes in one process."""
    try:
        rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    except RuntimeError as error:  # rcl's RCLError: e.g. a malformed --ros-args rule
        print(f'error: {error}', file=sys.stderr)
        return 2
    nodes = []
    try:
        for factory in factories:
            nodes.append(factory())
            warn_unknown_parameters(nodes[-1])
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (ValueError, ParameterException, NameValidationException) as error:
        # our checks, and rclpy's: a -p value outside its descriptor's range or of
        # another type, a namespace that is not a valid name
        print(f'error: {error}', file=sys.stderr)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        return 2
    # everything built so far lives as long as the process: keep it out of the young
    # generations, so that the collector's pauses in the loop stay short
    gc.freeze()
    return run_nodes(nodes)


def process_threads() -> List[int]:
    """The thread ids of this process (``[0]``, this thread, if ``/proc`` cannot say)."""
    try:
        return [int(name) for name in os.listdir('/proc/self/task')]
    except OSError:
        return [0]


def declare_realtime_priority(node: Node) -> int:
    """Declare the read-only ``realtime_priority`` parameter and apply it (see below)."""
    declare(node, 'realtime_priority', 0, 'SCHED_FIFO priority of the threads of this '
            'process (1 .. 99, needs CAP_SYS_NICE; for real-time runs); 0 keeps the normal '
            'scheduler', True, 0, 99)
    priority = node.get_parameter('realtime_priority').value
    set_realtime_priority(node, priority)
    return priority


def set_realtime_priority(node: Node, priority: int) -> None:
    """Put every thread of this process in the ``SCHED_FIFO`` class at ``priority``.

    A ``SCHED_FIFO`` thread runs ahead of every normal thread of the machine as
    soon as it is ready, which is what a real-time sampler wants (the plant
    mostly sleeps, so it cannot starve the rest). ``0`` leaves the scheduler
    alone. Without ``CAP_SYS_NICE`` (or an ``RLIMIT_RTPRIO`` that allows it) the
    node warns and keeps the normal scheduler.
    """
    if priority == 0:
        return
    try:
        for thread in process_threads():
            os.sched_setscheduler(thread, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as error:  # no privilege, or a thread gone meanwhile
        node.get_logger().warning(f'could not set SCHED_FIFO priority {priority}: {error}')


#: The interpreter's thread switch interval (s) in a process with a worker thread.
WORKER_SWITCH_INTERVAL = 0.0005


class DaemonExecutor(concurrent.futures.Executor):
    """Runs each call on its own daemon thread.

    For the work a real-time node must not wait for: the controller's solvent
    choices and the identifier's warm-start fits. A ``ThreadPoolExecutor``'s
    threads are joined when the interpreter exits, so a node interrupted during
    such a call would wait seconds for it to finish; a daemon thread does not
    hold up the exit. The threads run in the normal scheduling class even when
    the caller is in ``SCHED_FIFO``.

    Parameters
    ----------
    name : str
        The threads' name (shown by ``top -H`` and in ``/proc/<pid>/task``).
    """

    def __init__(self, name: str = 'worker'):
        self.name = name
        # the worker's Python code holds the GIL for up to the switch interval (5 ms by
        # default) at a time, which the loop's callbacks would wait for
        sys.setswitchinterval(min(sys.getswitchinterval(), WORKER_SWITCH_INTERVAL))

    def submit(self, fn, /, *args, **kwargs) -> concurrent.futures.Future:
        """Start ``fn(*args, **kwargs)``; its future."""
        future: concurrent.futures.Future = concurrent.futures.Future()

        def call():
            if not future.set_running_or_notify_cancel():
                return
            if os.sched_getscheduler(0) != os.SCHED_OTHER:
                # a long computation must not run ahead of the whole machine
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            try:
                future.set_result(fn(*args, **kwargs))
            except BaseException as error:  # handed to whoever reads the future
                future.set_exception(error)

        threading.Thread(target=call, name=self.name, daemon=True).start()
        return future
