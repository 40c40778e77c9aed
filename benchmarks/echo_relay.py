"""One hop of the bare rclpy echo chain of bench_loop.py: republish ``in`` on ``out``.

Usage: ``echo_relay.py IN OUT NODE_NAME [single|events]``.
"""

import sys

import rclpy
import rclpy.signals
from sensor_msgs.msg import JointState

from blockroots_ros.nodes.common import LOOP_QOS, run_nodes


def main():
    source, target, name = sys.argv[1:4]
    executor_kind = sys.argv[4] if len(sys.argv) > 4 else 'single'
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(name)
    publisher = node.create_publisher(JointState, target, LOOP_QOS)
    node.create_subscription(JointState, source, publisher.publish, LOOP_QOS)
    run_nodes([node], executor_kind)


if __name__ == '__main__':
    main()
