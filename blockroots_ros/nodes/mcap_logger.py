"""``mcap_logger``: record the loop's topics to an MCAP file (ros2 profile), no rosbag2.

Subscribes to ``topics`` (relative names resolve in the node's namespace; by
default ``['*']``: every topic in the graph but ``/rosout`` and
``/parameter_events``, also ones that appear later) with raw, serialised delivery, so messages are
written as received (CDR) without decoding. The open chunk is flushed every
``flush_interval`` seconds; on SIGINT or SIGTERM the file is finished with its
summary. After a SIGKILL, ``python -m blockroots_ros.mcap_io recover`` keeps
everything up to the last flush.
"""

import time
from typing import List, Optional, Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..core.exceptions import ConfigError
from ..mcap_io import McapLog, message_class, qos_yaml
from .common import LOOP_QOS, declare

__all__ = ['McapLoggerNode', 'LOOP_TOPICS', 'recording_qos', 'main']

LOOP_TOPICS = ['y', 'u', 'u_applied', 'r', 'state', 'innovation', 'parameters', 'gains',
               'observer_gain', 'true_parameters', '/clock']


def recording_qos(offered: Sequence[QoSProfile]) -> QoSProfile:
    """A subscription QoS that matches every offered profile and loses the least.

    Reliable and transient-local where every writer offers it (a reliable or
    transient-local reader cannot match a best-effort or volatile writer), with
    the loop topics' depth.
    """
    reliable = all(profile.reliability == ReliabilityPolicy.RELIABLE for profile in offered)
    latched = all(profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for profile in offered)
    return QoSProfile(
        history=LOOP_QOS.history, depth=LOOP_QOS.depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class McapLoggerNode(Node):
    """Writes every message of the chosen topics to one MCAP file."""

    def __init__(self, **kwargs):
        super().__init__('mcap_logger', **kwargs)
        declare(self, 'path', 'runs/latest/run.mcap', 'output MCAP file', read_only=True)
        declare(self, 'overwrite', False, 'write over a file already at path (refused '
                'otherwise, so that no recording is lost)', read_only=True)
        declare(self, 'topics', ['*'], "topics to record ('*' for all); relative names "
                "resolve in the node's namespace", read_only=True)
        declare(self, 'flush_interval', 0.5, 'seconds between chunk flushes (at most what a '
                'SIGKILL loses)', True, 0.01, 1.0)
        declare(self, 'discovery_period', 0.5, "seconds between looks for the topics' types",
                True, 0.05, 10.0)
        requested = [topic for topic in self.get_parameter('topics').value if topic]
        if not requested:  # checked before the file is created
            raise ConfigError("topics names no topic; give topic names, or '*' for all")
        self.log = McapLog(self.get_parameter('path').value,
                           self.get_parameter('flush_interval').value,
                           overwrite=self.get_parameter('overwrite').value)
        self.record_all = '*' in requested
        self.wanted = [self.resolve_topic_name(topic) for topic in requested if topic != '*']
        self._recorded = {}
        self.create_timer(self.get_parameter('discovery_period').value, self._discover)
        self.create_timer(self.get_parameter('flush_interval').value, self.log.maybe_flush)
        self._discover()
        self.get_logger().info(f'recording {"all topics" if self.record_all else self.wanted} '
                               f'to {self.log.path}')

    def _discover(self) -> None:
        types = dict(self.get_topic_names_and_types())
        if self.record_all:
            self.wanted += [topic for topic in types if topic not in self.wanted
                            and topic not in ('/rosout', '/parameter_events')]
        for topic in self.wanted:
            if topic in self._recorded or topic not in types:
                continue
            type_name = types[topic][0]
            try:
                cls = message_class(type_name)
            except ValueError as error:
                self.get_logger().warning(f'cannot record {topic}: {error}')
                self._recorded[topic] = None
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # known only from subscribers so far: their writers' QoS decides
            qos = recording_qos([info.qos_profile for info in publishers])
            self.log.add_channel(topic, type_name, qos_yaml(qos))
            self._recorded[topic] = self.create_subscription(
                cls, topic, lambda data, topic=topic: self._on_message(topic, data), qos,
                raw=True)

    def not_recording(self, topics: Sequence[str]) -> List[str]:
        """Of ``topics`` (resolved in the node's namespace), those not subscribed to yet."""
        resolved = [self.resolve_topic_name(topic) for topic in topics]
        return [topic for topic in resolved if self._recorded.get(topic) is None]

    def _on_message(self, topic: str, data: bytes) -> None:
        now = time.time_ns()
        self.log.write(topic, data, now, now)

    def destroy_node(self) -> None:
        """Finish the MCAP file (summary included), then destroy the node."""
        self.log.close()
        self.get_logger().info(f'finished {self.log.path}: {sum(self.log.counts.values())} '
                               'messages')
        super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    """Run the logger node."""
    from .common import run
    return run([McapLoggerNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
