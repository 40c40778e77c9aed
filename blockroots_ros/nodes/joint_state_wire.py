"""The loop's ``sensor_msgs/JointState`` messages as CDR bytes, without Python message objects.

rclpy turns each received message into Python objects (a ``str`` per name, a
``float`` per value) and each published one back again. For the loop's
messages, whose names never change, that is a large part of what a message
costs a node. A :class:`JointStateWire` writes the serialised message itself
(``Publisher.publish(bytes)``) and reads what a subscription created with
``raw=True`` hands over.

The bytes are XCDR1 (the encoding rmw_fastrtps uses for ROS 2 messages): a
4-byte encapsulation header (``00 01 00 00`` for little endian), then the
fields in order, each aligned to its size from the end of that header, and an
empty sequence without padding. ``test/test_joint_state_wire.py`` checks both
directions against ``rclpy.serialization``.

Only the layout this class writes takes the fast path: little endian, an empty
``frame_id``, only ``field`` filled and zero padding bytes, with the names of the
previous message. Anything else (a ``frame_id``, another field filled, or the
arbitrary padding bytes rclpy's own serialisation leaves) is decoded by rclpy's
``deserialize_message``, so any JointState publisher still works.
"""

import struct
from typing import NamedTuple, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from ..core.exceptions import ConfigError

__all__ = ['FIELDS', 'WireSample', 'JointStateWire']

#: The JointState value fields, in their order on the wire.
FIELDS = ('position', 'velocity', 'effort')

_LITTLE_ENDIAN = b'\x00\x01\x00\x00'
_STAMP = struct.Struct('<iI')
_COUNT = struct.Struct('<I')
_BILLION = 1_000_000_000


class WireSample(NamedTuple):
    """One decoded message: its stamp, names and the values of the wire's field."""

    stamp_ns: int
    names: Tuple[str, ...]
    values: NDArray[np.float64]


def _padding(offset: int, alignment: int) -> bytes:
    return b'\x00' * (-offset % alignment)


class _Layout:
    """Where a JointState with these ``names`` and only ``field`` filled keeps its parts."""

    def __init__(self, names: Tuple[str, ...], field: str):
        self.names = names
        # everything after the stamp up to the field's count: an empty frame_id, the names
        # and an empty count for each field before ``field``
        offset = 4 + _STAMP.size  # the encapsulation header, then the stamp
        parts = [_COUNT.pack(1) + b'\x00']  # frame_id '' (its length counts the NUL)
        offset += len(parts[0])

        def put(chunk: bytes, alignment: int) -> None:
            nonlocal offset
            pad = _padding(offset - 4, alignment)
            parts.append(pad + chunk)
            offset += len(pad) + len(chunk)

        put(_COUNT.pack(len(names)), 4)
        for name in names:
            encoded = name.encode('utf-8') + b'\x00'
            put(_COUNT.pack(len(encoded)) + encoded, 4)
        position = FIELDS.index(field)
        for _ in range(position):
            put(_COUNT.pack(0), 4)
        put(b'', 4)  # the field's count is 4-aligned
        self.head = b''.join(parts)
        self.head_end = offset
        # the values (8-aligned, when there are any) start after the count
        self.value_padding = _padding(offset + _COUNT.size - 4, 8)
        # the fields after ``field``: empty counts, which need no padding, since the
        # field ends 4-aligned (a 4-aligned count, then 8-aligned doubles)
        self.tail = _COUNT.pack(0) * (len(FIELDS) - 1 - position)

    def matches(self, data: bytes) -> bool:
        """Whether ``data`` starts like this layout (the stamp aside)."""
        return data[:4] == _LITTLE_ENDIAN and data[4 + _STAMP.size:self.head_end] == self.head


class JointStateWire:
    """Encode and decode JointState messages that fill only ``field``.

    Parameters
    ----------
    names : sequence of str, optional
        The names the messages carry; needed to encode. A decoder learns the
        layout of the messages it reads, so it needs no names.
    field : {'position', 'velocity', 'effort'}
        The field that holds the values; the other two stay empty.
    """

    def __init__(self, names: Optional[Sequence[str]] = None, field: str = 'position'):
        if field not in FIELDS:
            raise ConfigError(f'field must be one of {", ".join(FIELDS)}, got {field!r}')
        self.field = field
        self.names = None if names is None else tuple(str(name) for name in names)
        self._layout = None if names is None else _Layout(self.names, field)
        self._read_layout = self._layout
        self.fast_decodes = 0
        self.rclpy_decodes = 0

    def encode(self, stamp_ns: int, values: ArrayLike) -> bytes:
        """The serialised JointState stamped ``stamp_ns`` holding ``values`` in ``field``.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` in nanoseconds, at least 0.
        values : (k,) array_like of float
        """
        layout = self._layout
        if layout is None:
            raise ConfigError('a JointStateWire needs names to encode')
        data = np.ascontiguousarray(values, dtype='<f8').reshape(-1)
        seconds, nanoseconds = divmod(int(stamp_ns), _BILLION)
        parts = [_LITTLE_ENDIAN, _STAMP.pack(seconds, nanoseconds), layout.head,
                 _COUNT.pack(data.size)]
        if data.size:
            parts += [layout.value_padding, data.tobytes()]
        parts.append(layout.tail)
        return b''.join(parts)

    def decode(self, data: bytes) -> Optional[WireSample]:
        """The stamp, names and ``field`` values of a serialised JointState.

        Returns ``None`` if the bytes are not a JointState at all (truncated or
        garbled). A message in another layout than the last one read is decoded
        with rclpy (and its layout learned if it is one this class writes); it
        may carry other names, and the caller decides what it accepts.
        """
        layout = self._read_layout
        if layout is not None and layout.matches(data):
            sample = self._fast_decode(layout, data)
            if sample is not None:
                self.fast_decodes += 1
                return sample
        try:
            message = deserialize_message(data, JointState)
        except Exception:  # noqa: BLE001 - rclpy raises several types for garbled bytes
            return None
        self.rclpy_decodes += 1
        names = tuple(message.name)
        if not message.header.frame_id and all(
                len(getattr(message, other)) == 0 for other in FIELDS if other != self.field):
            candidate = layout if layout is not None and layout.names == names else \
                _Layout(names, self.field)
            if candidate.matches(data):
                self._read_layout = candidate  # the next ones take the fast path
        stamp = message.header.stamp
        return WireSample(stamp.sec * _BILLION + stamp.nanosec, names,
                          np.array(getattr(message, self.field), dtype=np.float64))

    @staticmethod
    def _fast_decode(layout: _Layout, data: bytes) -> Optional[WireSample]:
        count_end = layout.head_end + _COUNT.size
        if len(data) < count_end:
            return None
        count = _COUNT.unpack_from(data, layout.head_end)[0]
        start = count_end + (len(layout.value_padding) if count else 0)
        end = start + 8 * count
        tail_end = end + len(layout.tail)
        if len(data) < tail_end or data[end:tail_end] != layout.tail:
            return None  # truncated, or a later field is not empty
        seconds, nanoseconds = _STAMP.unpack_from(data, 4)
        values = np.frombuffer(data, dtype='<f8', count=count, offset=start)
        return WireSample(seconds * _BILLION + nanoseconds, layout.names,
                          values.astype(np.float64))
