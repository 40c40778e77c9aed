"""Environment defaults for the ROS 2 processes the package starts.

Local discovery and one BLAS thread; whatever the user has set is kept.
"""

import os
import random

__all__ = ['ensure_local_ros_env']


def ensure_local_ros_env() -> None:
    """Default the ROS 2 discovery variables for this process and the ones it starts.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, a random ``ROS_DOMAIN_ID`` (10-99)
    and the shipped Fast DDS profile. Variables already set are kept, so
    multi-machine setups can override them.

    It also defaults ``OPENBLAS_NUM_THREADS`` to 1 for the processes started
    after the call (this one's numpy has read it already, if loaded): the
    nodes' matrices are small, and BLAS threads would only compete with the
    executors' for the cores (see the README's *Two commands*).
    """
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(10, 99)))
    profile = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                           'config', 'fastdds_localhost.xml')
    if not os.path.isfile(profile):
        try:
            from ament_index_python.packages import get_package_share_directory
            profile = os.path.join(get_package_share_directory('blockroots_ros'), 'config',
                                   'fastdds_localhost.xml')
        except (ImportError, LookupError, ValueError, OSError):
            return
    if os.path.isfile(profile):
        os.environ.setdefault('FASTDDS_DEFAULT_PROFILES_FILE', profile)
