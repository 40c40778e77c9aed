"""Publisher of bench_mcap.py: the loop's eight topics at RATE Hz each for SECONDS."""

import sys
import time

import rclpy
import rclpy.signals
from sensor_msgs.msg import JointState

from blockroots_ros.nodes.block_root_controller import gain_names
from blockroots_ros.nodes.common import LOOP_QOS, vector_message
from blockroots_ros.nodes.ml_identifier import parameter_names

TOPICS = ('y', 'u', 'r', 'state', 'innovation', 'parameters', 'gains', 'observer_gain')
#: Values per message, as in the robot's loop (p = m = 2, l = 2).
SIZES = {'y': 2, 'u': 2, 'r': 2, 'state': 4, 'innovation': 2,
         'parameters': len(parameter_names(2, 2, 2)), 'gains': len(gain_names(2, 2, 2)),
         'observer_gain': 8}


def main():
    namespace, rate, seconds, subscribers = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), \
        int(sys.argv[4])
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node('load_publisher', namespace=namespace)
    publishers = {topic: node.create_publisher(JointState, topic, LOOP_QOS) for topic in TOPICS}
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < subscribers for p in publishers.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > deadline:
            print('no logger', file=sys.stderr)
            return 1
    time.sleep(1.0)
    names = {topic: [f'v{i}' for i in range(SIZES[topic])] for topic in TOPICS}
    period = 1.0 / rate
    start = time.monotonic()
    count = 0
    total = int(rate * seconds)
    while count < total:
        target = start + count * period
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        for topic, publisher in publishers.items():
            publisher.publish(vector_message(count, 0.001, names[topic],
                                             [float(count)] * SIZES[topic]))
        count += 1
    elapsed = time.monotonic() - start
    print(f'{count} {elapsed:.3f}')
    time.sleep(2.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
