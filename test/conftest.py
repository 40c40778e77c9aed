"""Shared fixtures. Also pins ROS 2 discovery to this machine for every test process."""

import os

# Before numpy loads OpenBLAS: the tests that compare the node processes (one BLAS thread,
# ensure_local_ros_env) with the engine run in this process bit for bit need the same
# thread count here, also when pytest is run without make.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from blockroots_ros.ros_env import ensure_local_ros_env  # noqa: E402

# Any test that starts ROS 2 must never multicast beyond localhost, and parallel runs
# must not cross-talk: force localhost discovery and keep a per-run domain id.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# a per-run domain id and the Fast DDS profile that several processes at once need
ensure_local_ros_env()


@pytest.fixture
def rng():
    """A seeded generator, so that every failure reproduces."""
    return np.random.default_rng(20261213)


def match_error(got, wanted):
    """Largest relative distance between two spectra, paired optimally.

    The relative distance of a pair is ``|got - wanted| / max(1, |wanted|)``.
    """
    from scipy.optimize import linear_sum_assignment

    got = np.asarray(got, dtype=complex).ravel()
    wanted = np.asarray(wanted, dtype=complex).ravel()
    assert got.size == wanted.size, f'{got.size} eigenvalues against {wanted.size}'
    cost = np.abs(got[:, None] - wanted[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float((cost[rows, cols] / np.maximum(1.0, np.abs(wanted[cols]))).max())


def random_roots(rng, count, complex_pairs=0, radius=0.9):
    """Stable, well-separated roots: ``complex_pairs`` conjugate pairs, the rest real."""
    separation = min(0.1, 0.6 * radius / count)
    for _ in range(1000):
        roots = []
        for _ in range(complex_pairs):
            modulus = rng.uniform(0.2, radius)
            angle = rng.uniform(0.3, 2.8)
            value = modulus * np.exp(1j * angle)
            roots += [value, np.conj(value)]
        roots += list(rng.uniform(-radius, radius, size=count - 2 * complex_pairs))
        roots = np.array(roots, dtype=complex)
        gaps = np.abs(roots[:, None] - roots[None, :]) + np.eye(count) * 10
        if gaps.min() > separation:
            return roots
    raise RuntimeError('could not draw separated roots')


def write_counting_log(path, samples, flush_every=None, spacing_ns=1):
    """A file of ``samples`` JointState messages on ``y``, position ``k`` at sample ``k``,
    logged ``spacing_ns`` apart."""
    from rclpy.serialization import serialize_message

    from blockroots_ros.mcap_io import McapLog
    from blockroots_ros.nodes.common import vector_message
    log = McapLog(str(path), flush_interval=0.01, chunk_size=2000)
    log.add_channel('y', 'sensor_msgs/msg/JointState')
    for k in range(samples):
        log_time = k * spacing_ns
        log.write('y', serialize_message(vector_message(k, 0.05, ['a'], [float(k)])), log_time,
                  log_time)
        if flush_every and k % flush_every == 0:
            log.flush()
    log.close()
