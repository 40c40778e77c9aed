"""One hop of the bare rclpy echo chain of bench_loop.py: republish ``in`` on ``out``."""

import sys

import rclpy
import rclpy.signals
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState

from blockroots_ros.nodes.common import LOOP_QOS


def main():
    source, target, name = sys.argv[1:4]
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(name)
    publisher = node.create_publisher(JointState, target, LOOP_QOS)
    node.create_subscription(JointState, source, publisher.publish, LOOP_QOS)
    from blockroots_ros.nodes.common import run_nodes
    try:
        run_nodes([node])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == '__main__':
    main()
