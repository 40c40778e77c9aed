"""MCAP logger under load: the loop's eight topics at 1 kHz each for 60 s.

Run with ``python benchmarks/bench_mcap.py`` (``make bench`` runs it too). A separate
process publishes ``y, u, r, state, innovation, parameters, gains, observer_gain`` at
``--rate`` Hz each; the ``mcap_logger`` process records them. It prints the
messages published and logged per topic, and the logger's CPU share (user +
system time from /proc over the wall time, in % of one core).
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid

from bench_loop import cpu_seconds  # this folder is on sys.path when run as a script
from load_publisher import TOPICS

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    from blockroots_ros.demo import executable
    from blockroots_ros.mcap_io import summary
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--seconds', type=float, default=60.0)
    options = parser.parse_args()
    from blockroots_ros.ros_env import ensure_local_ros_env
    ensure_local_ros_env()
    namespace = '/load' + uuid.uuid4().hex[:6]
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, 'load.mcap')
        logger = subprocess.Popen([executable('mcap_logger'), '--ros-args', '-r',
                                   f'__ns:={namespace}', '-p', f'path:={path}', '-p',
                                   'topics:=[' + ', '.join(f'"{topic}"' for topic in TOPICS)
                                   + ']'])
        publisher = subprocess.Popen([sys.executable, os.path.join(HERE, 'load_publisher.py'),
                                      namespace, str(options.rate), str(options.seconds), '1'],
                                     stdout=subprocess.PIPE, text=True)
        time.sleep(0.5)
        cpu_start, wall_start = cpu_seconds(logger.pid), time.monotonic()
        output, _ = publisher.communicate(timeout=options.seconds + 120)
        cpu = cpu_seconds(logger.pid) - cpu_start
        wall = time.monotonic() - wall_start
        logger.send_signal(signal.SIGINT)
        logger.wait(timeout=30)
        published, elapsed = output.split()
        facts = summary(path)
        print(f'published {published} messages per topic in {float(elapsed):.1f} s '
              f'({int(published) / float(elapsed):.0f} Hz per topic, {len(TOPICS)} topics)')
        lost = 0
        for topic, fact in sorted(facts.items()):
            lost += int(published) - fact['count']
            print(f'  {topic:<32} logged {fact["count"]:>8}')
        print(f'lost {lost} messages; logger CPU {100 * cpu / wall:.0f} % of one core '
              f'({cpu:.1f} s CPU over {wall:.1f} s); file {os.path.getsize(path) / 1e6:.1f} MB')


if __name__ == '__main__':
    main()
