"""JointStateWire against rclpy's own serialisation, in both directions."""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from blockroots_ros.core.exceptions import ConfigError  # noqa: E402
from blockroots_ros.nodes.common import vector_message  # noqa: E402
from blockroots_ros.nodes.joint_state_wire import FIELDS, JointStateWire  # noqa: E402

ALPHABET = list('abcxyz_[],1234')


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def random_names(rng, count):
    # lengths 0..9 cover every alignment of the strings' 4-byte lengths
    return [''.join(rng.choice(ALPHABET, rng.integers(0, 10))) for _ in range(count)]


def stamp_of(message):
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


@pytest.mark.parametrize('field', FIELDS)
@pytest.mark.parametrize('name_count', [0, 1, 2, 5, 30])
@pytest.mark.parametrize('value_count', [0, 1, 2, 7])
def test_encode_is_what_rclpy_reads(rng, field, name_count, value_count):
    for _ in range(20):
        names = random_names(rng, name_count)
        values = rng.normal(size=value_count)
        stamp = int(rng.integers(0, 2 ** 40))
        message = deserialize_message(JointStateWire(names, field).encode(stamp, values),
                                      JointState)
        assert list(message.name) == names
        assert stamp_of(message) == stamp
        assert message.header.frame_id == ''
        np.testing.assert_array_equal(getattr(message, field), values)
        for other in FIELDS:
            if other != field:
                assert len(getattr(message, other)) == 0


@pytest.mark.parametrize('field', FIELDS)
@pytest.mark.parametrize('name_count', [0, 2, 30])
def test_decode_reads_rclpy_bytes_and_learns_its_own(rng, field, name_count):
    names = random_names(rng, name_count)
    writer = JointStateWire(names, field)
    reader, own_reader = JointStateWire(field=field), JointStateWire(field=field)
    for k in range(5):
        values = rng.normal(size=4)
        message = vector_message(k, 0.05, names, values, field=field)
        from_rclpy = reader.decode(serialize_message(message))
        from_wire = own_reader.decode(writer.encode(k * 50_000_000, values))
        for sample in (from_rclpy, from_wire):
            assert sample.stamp_ns == k * 50_000_000
            assert sample.names == tuple(names)
            np.testing.assert_array_equal(sample.values, values)
            assert sample.values.dtype == np.float64 and sample.values.flags.writeable
    # our layout is learned from the first message, then read directly; rclpy's bytes
    # take that path only when its padding bytes happen to be zero
    assert (own_reader.fast_decodes, own_reader.rclpy_decodes) == (4, 1)
    assert reader.fast_decodes + reader.rclpy_decodes == 5


def test_a_layout_change_falls_back_and_is_relearned(rng):
    reader = JointStateWire(field='position')
    first, second = JointStateWire(['a', 'b']), JointStateWire(['c', 'dd', 'e'])
    assert reader.decode(first.encode(0, [1.0, 2.0])).names == ('a', 'b')
    assert reader.decode(first.encode(1, [1.0, 2.0])).names == ('a', 'b')
    sample = reader.decode(second.encode(2, [3.0, 4.0, 5.0]))
    assert sample.names == ('c', 'dd', 'e') and sample.stamp_ns == 2
    np.testing.assert_array_equal(sample.values, [3.0, 4.0, 5.0])
    assert reader.decode(second.encode(3, [3.0, 4.0, 5.0])).names == ('c', 'dd', 'e')
    assert (reader.fast_decodes, reader.rclpy_decodes) == (2, 2)


@pytest.mark.parametrize('change', ['frame_id', 'velocity', 'effort', 'no position'])
def test_other_layouts_are_read_by_rclpy(change):
    reader = JointStateWire(['a', 'b'])
    reader.decode(JointStateWire(['a', 'b']).encode(0, [0.0, 0.0]))  # learn our layout
    message = vector_message(3, 0.05, ['a', 'b'], [1.5, -2.5])
    if change == 'frame_id':
        message.header.frame_id = 'base'
    elif change == 'no position':
        message.position = []
    else:
        setattr(message, change, [9.0, 9.0])
    sample = reader.decode(serialize_message(message))
    assert sample.stamp_ns == 150_000_000
    np.testing.assert_array_equal(sample.values, [] if change == 'no position' else [1.5, -2.5])
    if change != 'no position':  # an empty position is our layout and may be read directly
        assert (reader.fast_decodes, reader.rclpy_decodes) == (1, 1)


def test_garbled_bytes_decode_to_none():
    wire = JointStateWire(['a', 'b'])
    data = wire.encode(0, [1.0, 2.0])
    wire.decode(data)
    for broken in (b'', data[:3], data[:20], data[:-4], b'\x07' * 64):
        assert wire.decode(broken) is None, broken


def test_bad_arguments_are_named():
    with pytest.raises(ConfigError, match='field must be one of position, velocity, effort'):
        JointStateWire(['a'], field='torque')
    with pytest.raises(ConfigError, match='needs names to encode'):
        JointStateWire(field='effort').encode(0, [1.0])
