"""MCAP files in the ros2 profile, without rosbag2.

* :class:`McapLog` writes schema encoding ``ros2msg`` (the concatenated .msg
  definitions from the installed share folders), message encoding ``cdr``
  (serialised by rclpy), channel metadata ``offered_qos_profiles``, in zstd
  chunks with message indexes, statistics and a summary, and flushes the
  open chunk every ``flush_interval`` seconds.
* :func:`read_messages` / :func:`summary` read such a file or one from another
  writer; a truncated or corrupt file raises :class:`McapFileError`.
* :func:`recover` copies everything up to the last complete chunk of a file
  whose writer was killed into a new, valid file.

Command line: ``python -m blockroots_ros.mcap_io info FILE`` and
``python -m blockroots_ros.mcap_io recover IN OUT [--overwrite]``.
"""

import argparse
import importlib
import os
import sys
import time
from typing import TYPE_CHECKING, Dict, Iterator, List, NamedTuple, Optional, Sequence

from .core.exceptions import McapFileError, ParameterError

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

__all__ = ['McapFileError', 'message_definition', 'McapLog', 'LoggedMessage',
           'read_messages', 'summary', 'Recovery', 'recover', 'message_class', 'qos_yaml', 'main']

SEPARATOR = '=' * 80


def _share_directory(package: str) -> str:
    from ament_index_python.packages import get_package_share_directory
    return get_package_share_directory(package)


def _msg_text(type_name: str) -> str:
    package, _, name = type_name.replace('/msg/', '/').partition('/')
    path = os.path.join(_share_directory(package), 'msg', f'{name}.msg')
    with open(path, encoding='utf-8') as stream:
        return stream.read()


_BUILTIN = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
            'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def _dependencies(type_name: str, text: str) -> List[str]:
    """The message types a .msg text uses (constants are always of builtin types)."""
    package = type_name.split('/')[0]
    found = []
    for line in text.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) < 2:
            continue
        base = tokens[0].split('[')[0].split('<=')[0]
        if base in _BUILTIN:
            continue
        found.append(base if '/' in base else f'{package}/{base}')
    return found


def message_definition(type_name: str) -> str:
    """The full ros2msg definition of ``pkg/msg/Type``.

    Its .msg text, then every dependency under ``MSG: pkg/Type`` after a line of
    ``=``, as rosbag2 writes it.
    """
    root = _msg_text(type_name)
    parts = [root.rstrip('\n')]
    seen = set()
    queue = _dependencies(type_name, root)
    while queue:
        dependency = queue.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        text = _msg_text(dependency)
        parts.append(f'{SEPARATOR}\nMSG: {dependency}\n{text.rstrip(chr(10))}')
        queue += _dependencies(dependency, text)
    return '\n'.join(parts) + '\n'


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type`` (or ``pkg/Type``)."""
    package, _, name = type_name.replace('/msg/', '/').partition('/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError) as error:
        raise McapFileError(f'message type {type_name} is not installed') from error


def qos_yaml(profile: 'QoSProfile') -> str:
    """``offered_qos_profiles`` metadata in rosbag2's YAML layout (durations: infinite)."""
    infinite = '    sec: 2147483647\n    nsec: 4294967295\n'
    return (f'- history: {int(profile.history)}\n  depth: {profile.depth}\n'
            f'  reliability: {int(profile.reliability)}\n'
            f'  durability: {int(profile.durability)}\n'
            f'  deadline:\n{infinite}  lifespan:\n{infinite}'
            f'  liveliness: {int(profile.liveliness)}\n'
            f'  liveliness_lease_duration:\n{infinite}'
            '  avoid_ros_namespace_conventions: false\n')


class McapLog:
    """An MCAP writer in the ros2 profile with a flush interval.

    Parameters
    ----------
    path : str
    flush_interval : float
        Seconds between forced chunk flushes (and fsyncs); what a SIGKILL loses
        is at most this much.
    chunk_size : int
        Bytes per chunk before one is closed anyway.
    overwrite : bool
        Write over a file already at ``path``; by default that is refused, so that
        a second run never erases the recording of the first.

    Raises
    ------
    McapFileError
        If ``path`` exists (without ``overwrite``) or cannot be written.
    """

    def __init__(self, path: str, flush_interval: float = 0.5, chunk_size: int = 1 << 20,
                 overwrite: bool = False):
        from mcap.writer import CompressionType, Writer

        if not 0 < flush_interval <= 60:
            raise ParameterError(f'flush_interval must lie in (0, 60] s, got {flush_interval}')
        _refuse_existing(path, overwrite, "the logger's overwrite parameter")
        try:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            self._stream = open(path, 'wb')
        except OSError as error:
            raise McapFileError(f'cannot write {path}: {error}') from error
        self.path = path
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='blockroots_ros')
        self._schemas: Dict[str, int] = {}
        self._channels: Dict[str, int] = {}
        self._sequence: Dict[str, int] = {}
        self.flush_interval = flush_interval
        self._last_flush = time.monotonic()
        self.counts: Dict[str, int] = {}
        self.closed = False

    def add_channel(self, topic: str, type_name: str, qos_metadata: str = '') -> int:
        """Register ``topic`` of ``type_name`` (once); return its channel id."""
        if topic in self._channels:
            return self._channels[topic]
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode())
        metadata = {'offered_qos_profiles': qos_metadata} if qos_metadata else {}
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata=metadata)
        self._sequence[topic] = 0
        self.counts[topic] = 0
        return self._channels[topic]

    def write(self, topic: str, data: bytes, log_time: int, publish_time: Optional[int] = None
              ) -> None:
        """Write one serialised message (CDR) on a registered ``topic``."""
        self._writer.add_message(channel_id=self._channels[topic], log_time=log_time,
                                 data=data, publish_time=log_time if publish_time is None
                                 else publish_time, sequence=self._sequence[topic])
        self._sequence[topic] += 1
        self.counts[topic] += 1
        self.maybe_flush()

    def maybe_flush(self) -> None:
        """Flush the open chunk if ``flush_interval`` has passed."""
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and write it to disk (fsync)."""
        if self.closed:
            return
        self._writer.flush()
        os.fsync(self._stream.fileno())
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finish the file: last chunk, indexes, statistics and summary."""
        if self.closed:
            return
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self.closed = True


class LoggedMessage(NamedTuple):
    """One message read back: topic, type, receive time (ns), stamp (ns), decoded message."""

    topic: str
    type_name: str
    log_time: int
    publish_time: int
    message: object


def _refuse_existing(path: str, overwrite: bool, how_to_overwrite: str) -> None:
    """Raise :class:`McapFileError` if ``path`` exists and ``overwrite`` is not set.

    A recording or a rescued copy is never written over by accident.
    """
    if not overwrite and os.path.lexists(path):
        raise McapFileError(f'{path} exists; give another path, or overwrite it on purpose '
                            f'({how_to_overwrite})')


def _reader(path: str):
    from mcap.reader import make_reader
    try:
        stream = open(path, 'rb')
    except OSError as error:
        raise McapFileError(f'cannot open {path}: {error}') from error
    try:
        return stream, make_reader(stream)
    except Exception as error:  # InvalidMagic, EndOfFile, ... from the mcap library
        stream.close()
        raise McapFileError(f'{path} is not an MCAP file ({type(error).__name__}: {error})') \
            from error


def summary(path: str) -> Dict[str, Dict]:
    """``{topic: {'type', 'count', 'encoding', 'qos'}}`` from the summary section.

    Raises :class:`McapFileError` for a file without a readable summary
    (truncated: try :func:`recover`) or one that is not MCAP.
    """
    stream, reader = _reader(path)
    try:
        info = reader.get_summary()
    except Exception as error:  # the mcap library raises several unrelated types
        raise McapFileError(f'{path} is not a complete MCAP file ({type(error).__name__}: '
                            f'{error}); if its writer was killed, use `recover`') from error
    finally:
        stream.close()
    if info is None or info.statistics is None:
        raise McapFileError(f'{path} has no summary section; if its writer was killed, use '
                            '`python -m blockroots_ros.mcap_io recover`')
    counts = info.statistics.channel_message_counts
    result = {}
    for channel_id, channel in info.channels.items():
        schema = info.schemas.get(channel.schema_id)
        result[channel.topic] = {'type': schema.name if schema else '',
                                 'count': int(counts.get(channel_id, 0)),
                                 'encoding': channel.message_encoding,
                                 'qos': channel.metadata.get('offered_qos_profiles', '')}
    return result


def read_messages(path: str, topics: Optional[Sequence[str]] = None,
                  decode: bool = True) -> Iterator[LoggedMessage]:
    """Messages of ``path`` in log-time order; ``topics`` filters.

    Only ``cdr`` messages with installed types are decoded; any other raises
    :class:`McapFileError` naming the topic and its schema.
    """
    from rclpy.serialization import deserialize_message
    stream, reader = _reader(path)
    classes: Dict[str, object] = {}
    try:
        for schema, channel, record in reader.iter_messages(topics=topics, log_time_order=True):
            type_name = schema.name if schema is not None else ''
            message = record.data
            if decode:
                if channel.message_encoding != 'cdr':
                    raise McapFileError(f'{channel.topic}: message encoding '
                                        f'{channel.message_encoding!r} is not cdr')
                if type_name not in classes:
                    classes[type_name] = message_class(type_name)
                message = deserialize_message(record.data, classes[type_name])
            yield LoggedMessage(channel.topic, type_name, record.log_time, record.publish_time,
                                message)
    except McapFileError:
        raise
    except Exception as error:
        raise McapFileError(f'{path} is truncated or corrupt ({type(error).__name__}: {error})'
                            '; `python -m blockroots_ros.mcap_io recover` keeps what is '
                            'readable') from error
    finally:
        stream.close()


class Recovery(NamedTuple):
    """What :func:`recover` kept and what it could not.

    Attributes
    ----------
    counts : dict of str to int
        Messages written to the rescued file, per topic.
    damaged_at : int or None
        Byte offset in the source of the first record that could not be read
        (the unfinished chunk of a killed writer); None if the whole file read.
    damage : str
        The reader's error at ``damaged_at`` ('' if none).
    orphan_messages : int
        Readable messages whose channel record was lost, and which therefore
        cannot be written (no topic, no type).
    """

    counts: Dict[str, int]
    damaged_at: Optional[int]
    damage: str
    orphan_messages: int


def recover(source: str, target: str, overwrite: bool = False) -> Recovery:
    """Copy every readable schema, channel and message of ``source`` into a valid ``target``.

    Reads ``source`` as a stream and stops at the first damaged record (the
    unfinished chunk of a killed writer); the result says where and why.
    ``target`` must be another file: ``source`` is the only copy of what was
    recorded, and a write that fails half-way would lose it. An existing
    ``target`` is written over only with ``overwrite``.

    Returns
    -------
    Recovery
        Message counts per topic, where the source was damaged, and how many
        messages had no channel to be written under.
    """
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk
    from mcap.writer import CompressionType, Writer

    try:
        stream = open(source, 'rb')
    except OSError as error:
        raise McapFileError(f'cannot open {source}: {error}') from error
    try:
        same = os.path.exists(target) and os.path.samefile(source, target)
    except OSError:
        same = False
    if same:
        stream.close()
        raise McapFileError(f'{target} is the file to recover; write the rescued copy to '
                            'another file and keep the original')
    try:
        _refuse_existing(target, overwrite, '--overwrite')
    except McapFileError:
        stream.close()
        raise
    schemas, channels, messages = {}, {}, []
    damaged_at, damage, read_until = None, '', 0
    try:
        for record in StreamReader(stream, skip_magic=False).records:
            read_until = stream.tell()  # the end of the last whole record
            inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
            for item in inner:
                if isinstance(item, Schema):
                    schemas[item.id] = item
                elif isinstance(item, Channel):
                    channels[item.id] = item
                elif isinstance(item, Message):
                    messages.append(item)
    except Exception as error:  # the damaged tail: keep what came before it
        damaged_at = read_until
        damage = f'{type(error).__name__}: {error}'.rstrip(': ')
    finally:
        stream.close()
    if not channels and not messages:
        raise McapFileError(f'{source}: nothing readable (not an MCAP file?)')
    try:
        output = open(target, 'wb')
    except OSError as error:
        raise McapFileError(f'cannot write {target}: {error}') from error
    counts: Dict[str, int] = {}
    orphan_messages = 0
    with output:
        writer = Writer(output, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='blockroots_ros recover')
        schema_ids = {key: writer.register_schema(s.name, s.encoding, s.data)
                      for key, s in schemas.items()}
        channel_ids = {key: writer.register_channel(c.topic, c.message_encoding,
                                                    schema_ids.get(c.schema_id, 0), c.metadata)
                       for key, c in channels.items()}
        for message in sorted(messages, key=lambda item: item.log_time):
            if message.channel_id not in channel_ids:
                orphan_messages += 1
                continue
            writer.add_message(channel_ids[message.channel_id], message.log_time, message.data,
                               message.publish_time, message.sequence)
            topic = channels[message.channel_id].topic
            counts[topic] = counts.get(topic, 0) + 1
        writer.finish()
    return Recovery(counts, damaged_at, damage, orphan_messages)


def main(args: Optional[List[str]] = None) -> int:
    """``info FILE`` or ``recover IN OUT [--overwrite]``."""
    parser = argparse.ArgumentParser(description='MCAP files of blockroots_ros')
    commands = parser.add_subparsers(dest='command', required=True)
    info_command = commands.add_parser('info', help='topics, types and counts')
    info_command.add_argument('file')
    recover_command = commands.add_parser('recover', help='rescue a file whose writer was killed')
    recover_command.add_argument('source')
    recover_command.add_argument('target')
    recover_command.add_argument('--overwrite', action='store_true',
                                 help='write over an existing TARGET')
    options = parser.parse_args(args)
    try:
        if options.command == 'info':
            for topic, facts in sorted(summary(options.file).items()):
                print(f'{topic:<40} {facts["type"]:<32} {facts["count"]:>9}')
        else:
            rescued = recover(options.source, options.target, options.overwrite)
            for topic, count in sorted(rescued.counts.items()):
                print(f'{topic:<40} {count:>9}')
            if rescued.damaged_at is not None:
                print(f'{options.source} is damaged from byte {rescued.damaged_at} on '
                      f'({rescued.damage}); kept what came before it')
            if rescued.orphan_messages:
                print(f'{rescued.orphan_messages} readable messages had no channel record and '
                      'were not written', file=sys.stderr)
            print(f'wrote {options.target}')
    except McapFileError as error:
        print(f'error: {error}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
