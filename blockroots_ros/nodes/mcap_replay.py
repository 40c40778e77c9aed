"""``mcap_replay``: publish a recorded MCAP file's topics with their original timing.

Parameters: ``path``, ``rate`` (1.0 = recorded speed; 0 = as fast as possible),
``paused``, ``loop``, ``start_offset`` (seconds into the file), ``topics`` (a filter;
[''] = all), ``publish_clock`` (publish ``/clock`` from the recorded log times).
``rate`` and ``paused`` may change while it plays (``ros2 param set``), as with
``ros2 bag play``'s rate and pause services; playback goes on from where it is.
Topics keep their recorded names (absolute names; remap them to feed another
namespace).
"""

import math
import time
from typing import Dict, List, Optional

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ..mcap_io import McapFileError, read_messages
from .common import LATCHED_QOS, LOOP_QOS, ParameterGuard, declare

__all__ = ['McapReplayNode', 'PlaybackClock', 'main']


class PlaybackClock:
    """How far into the recording playback is, under changes of rate and pauses.

    The position is in seconds of log time after the first message played. It
    moves at ``rate`` times the wall clock (every message is due at once for
    ``rate`` 0) and stands still while paused. A change of either goes on from
    the position reached, so nothing is played twice or skipped.

    Parameters
    ----------
    rate : float
        Log seconds per wall second, >= 0; 0 plays as fast as possible.
    paused : bool
        Start paused.
    """

    def __init__(self, rate: float, paused: bool = False):
        self.rate = rate
        self.paused = paused
        self.restart(0.0)

    def restart(self, now: float) -> None:
        """Position 0 at wall time ``now`` (the start, and each new loop)."""
        self._anchor_position = 0.0
        self._anchor_wall = now

    def position(self, now: float) -> float:
        """Log seconds reached at wall time ``now``; ``inf`` while playing at rate 0."""
        if self.paused:
            return self._anchor_position
        if self.rate == 0.0:
            return math.inf
        return self._anchor_position + (now - self._anchor_wall) * self.rate

    def change(self, now: float, reached: float, rate: float, paused: bool) -> None:
        """Take a new ``rate`` and ``paused`` at wall time ``now``.

        ``reached`` is the log offset of the last message played: where a run
        at rate 0, whose position is ``inf``, stands when it is slowed or paused.
        """
        position = self.position(now)
        self._anchor_position = reached if math.isinf(position) else position
        self._anchor_wall = now
        self.rate = rate
        self.paused = paused


class McapReplayNode(Node):
    """Plays a file back on a timer, in log-time order."""

    def __init__(self, **kwargs):
        super().__init__('mcap_replay', **kwargs)
        declare(self, 'path', 'runs/latest/run.mcap', 'MCAP file to play', read_only=True)
        declare(self, 'rate', 1.0, 'playback speed; 0 plays as fast as possible', False, 0.0,
                1000.0)
        declare(self, 'paused', False, 'hold playback where it is (true: start paused)')
        declare(self, 'loop', False, 'start again at the end', read_only=True)
        declare(self, 'start_offset', 0.0, 'seconds into the recording to start at', True, 0.0,
                1e9)
        declare(self, 'topics', [''], "topics to play; [''] plays all", read_only=True)
        declare(self, 'publish_clock', True, 'publish /clock from the recorded log times',
                read_only=True)
        path = self.get_parameter('path').value
        wanted = [topic for topic in self.get_parameter('topics').value if topic] or None
        # a McapFileError (a ValueError) stops main() with its message
        self.messages = [item for item in read_messages(path, wanted) if item.topic != '/clock']
        if not self.messages:
            raise McapFileError(f'{path} holds no messages on {wanted or "any topic"}')
        start_offset = self.get_parameter('start_offset').value
        first, last = self.messages[0].log_time, self.messages[-1].log_time
        self.messages = [item for item in self.messages
                         if item.log_time - first >= int(start_offset * 1e9)]
        if not self.messages:
            raise McapFileError(f'start_offset {start_offset:g} s is past the last message of '
                                f'{path}, {(last - first) / 1e9:g} s after its first')
        self.playback = PlaybackClock(self.get_parameter('rate').value,
                                      self.get_parameter('paused').value)
        self.loop = self.get_parameter('loop').value
        self.publishers_ = {}
        for item in self.messages:
            if item.topic not in self.publishers_:
                qos = LATCHED_QOS if item.topic.endswith('true_parameters') else LOOP_QOS
                self.publishers_[item.topic] = self.create_publisher(type(item.message),
                                                                     item.topic, qos)
        self.clock = self.create_publisher(Clock, '/clock', 10) if \
            self.get_parameter('publish_clock').value else None
        self.published = 0
        self.finished = False  # every message published once (without loop)
        self._index = 0
        self._started = False  # every topic has had a reader
        self.create_timer(0.001, self._tick)
        # the guard hands _apply the values of the names it knows (both, whichever changed);
        # rate's range is its descriptor's
        ParameterGuard(self, {'rate': lambda values: None, 'paused': lambda values: None},
                       self._apply)
        self.get_logger().info(f'replaying {len(self.messages)} messages on '
                               f'{len(self.publishers_)} topics from {path}')

    def _apply(self, changed: Dict, values: Dict) -> None:
        """Take a new ``rate`` or ``paused`` from the position reached."""
        self.playback.change(time.monotonic(), self._reached(), values['rate'],
                             values['paused'])

    def _reached(self) -> float:
        """Log offset of the last message played, in seconds (0 before the first)."""
        if self._index == 0:
            return 0.0
        return (self.messages[self._index - 1].log_time - self.messages[0].log_time) / 1e9

    def _tick(self) -> None:
        if not self._started:
            if any(p.get_subscription_count() == 0 for p in self.publishers_.values()):
                return  # wait until every topic has a reader
            self._started = True
            self.playback.restart(time.monotonic())
        if self.playback.paused:
            return
        origin = self.messages[0].log_time
        position = self.playback.position(time.monotonic())
        budget = 10000
        while self._index < len(self.messages) and budget:
            item = self.messages[self._index]
            if (item.log_time - origin) / 1e9 > position:
                return
            if self.clock is not None:
                self.clock.publish(Clock(clock=_time(item.log_time)))
            self.publishers_[item.topic].publish(item.message)
            self.published += 1
            self._index += 1
            budget -= 1
        if self._index >= len(self.messages):
            if self.loop:
                self._index = 0
                self.playback.restart(time.monotonic())
            elif not self.finished:
                self.finished = True
                self.get_logger().info(f'replayed all {self.published} messages; the node '
                                       'stays up (latched topics keep their last value)')


def _time(nanoseconds: int):
    from builtin_interfaces.msg import Time
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def main(args: Optional[List[str]] = None) -> int:
    """Run the replay node; ``FILE --rate R --loop --paused --start-offset S --topics T``."""
    import argparse
    import sys

    from rclpy.parameter import Parameter
    from rclpy.utilities import remove_ros_args

    from .common import run
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(prog='mcap_replay', description=__doc__.splitlines()[0])
    parser.add_argument('path', nargs='?')
    parser.add_argument('--rate', type=float)
    parser.add_argument('--loop', action='store_true', default=None)
    parser.add_argument('--paused', action='store_true', default=None)
    parser.add_argument('--start-offset', type=float)
    parser.add_argument('--topics', nargs='+')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    overrides = []
    for name, value in (('path', options.path), ('rate', options.rate), ('loop', options.loop),
                        ('paused', options.paused), ('start_offset', options.start_offset),
                        ('topics', options.topics)):
        if value is not None:
            overrides.append(Parameter(name, value=value))
    return run([lambda: McapReplayNode(parameter_overrides=overrides)], argv)


if __name__ == '__main__':
    raise SystemExit(main())
