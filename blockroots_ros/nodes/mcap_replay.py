"""``mcap_replay``: publish a recorded MCAP file's topics with their original timing.

Parameters: ``path``, ``rate`` (1.0 = recorded speed; 0 = as fast as possible),
``loop``, ``start_offset`` (seconds into the file), ``topics`` (a filter; [''] =
all), ``publish_clock`` (publish ``/clock`` from the recorded log times). Topics
keep their recorded names (absolute names; remap them to feed another namespace).
"""

import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ..mcap_io import McapFileError, read_messages
from .common import LATCHED_QOS, LOOP_QOS, declare

__all__ = ['McapReplayNode', 'main']


class McapReplayNode(Node):
    """Plays a file back on a timer, in log-time order."""

    def __init__(self, **kwargs):
        super().__init__('mcap_replay', **kwargs)
        declare(self, 'path', 'runs/latest/run.mcap', 'MCAP file to play', read_only=True)
        declare(self, 'rate', 1.0, 'playback speed; 0 plays as fast as possible', True, 0.0,
                1000.0)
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
        self.rate = self.get_parameter('rate').value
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
        self._start_wall = None
        self.create_timer(0.001, self._tick)
        self.get_logger().info(f'replaying {len(self.messages)} messages on '
                               f'{len(self.publishers_)} topics from {path}')

    def _tick(self) -> None:
        if self._start_wall is None:
            if any(p.get_subscription_count() == 0 for p in self.publishers_.values()):
                return  # wait until every topic has a reader
            self._start_wall = time.monotonic()
        origin = self.messages[0].log_time
        budget = 10000
        while self._index < len(self.messages) and budget:
            item = self.messages[self._index]
            due = (item.log_time - origin) / 1e9 / self.rate if self.rate > 0 else 0.0
            if time.monotonic() - self._start_wall < due:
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
                self._start_wall = time.monotonic()
            elif not self.finished:
                self.finished = True
                self.get_logger().info(f'replayed all {self.published} messages; the node '
                                       'stays up (latched topics keep their last value)')


def _time(nanoseconds: int):
    from builtin_interfaces.msg import Time
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def main(args=None) -> int:
    """Run the replay node; ``FILE --rate R --loop --start-offset S --topics T ..`` also work."""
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
    parser.add_argument('--start-offset', type=float)
    parser.add_argument('--topics', nargs='+')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    overrides = []
    for name, value in (('path', options.path), ('rate', options.rate), ('loop', options.loop),
                        ('start_offset', options.start_offset), ('topics', options.topics)):
        if value is not None:
            overrides.append(Parameter(name, value=value))
    return run([lambda: McapReplayNode(parameter_overrides=overrides)], argv)


if __name__ == '__main__':
    raise SystemExit(main())
