# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Read an MCAP recording into decoded messages, including one cut short by a crash.

The file is walked sequentially by :mod:`ship_los_mpc.recording.scan` (bounded memory
whatever a header claims), so a recording without its summary and footer -- the
recorder was killed, the disk filled -- still yields every complete chunk, and a damaged
one every chunk that is intact: a bad chunk is skipped and reading goes on at the next
(:attr:`Recording.damage` lists what was skipped, :attr:`Recording.skipped_chunks`
counts it). Messages are returned per topic as ``(log_time_ns, message)``
in log-time order.

Decoding: ``'rclpy'`` deserializes into the generated message classes (fast, numpy
arrays where the classes use them); ``'mcap_ros2'`` builds decoders from the schema
stored in the file (no ROS installation needed); ``'auto'`` uses rclpy where the type's
Python package imports and mcap_ros2 otherwise; ``'raw'`` returns the CDR bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import importlib
import os
from typing import Any, Callable, Iterable

from mcap.records import Channel, Footer, Header, Message, Metadata, Schema, Statistics
from ship_los_mpc.recording import scan
import yaml

DECODERS = ('auto', 'rclpy', 'mcap_ros2', 'raw')


class RecordingReadError(RuntimeError):
    """Raise when a file is not a readable MCAP recording at all."""


@dataclass
class Recording:
    """
    What a recording holds.

    Attributes
    ----------
    path : str
        The file read.
    profile : str
        MCAP profile (``ros2`` for rosbag2-style recordings).
    library : str
        Writer library named in the MCAP header.
    topics : dict[str, str]
        Topic name -> message type (``pkg/msg/Type``), for every channel seen.
    channel_metadata : dict[str, dict[str, str]]
        Topic name -> channel metadata (``offered_qos_profiles``, ``topic_type_hash``).
    schemas : dict[str, tuple[str, str]]
        Message type -> (schema encoding, schema text).
    messages : dict[str, list[tuple[int, Any]]]
        Topic name -> ``(log_time_ns, message)`` in log-time order.
    metadata : dict[str, dict[str, str]]
        MCAP metadata records by name (``rosbag2``).
    complete : bool
        True if the file ends with its footer and magic (the writer finished it).
    error : str or None
        Why reading stopped before the footer, or the first damage; None for a complete,
        undamaged file.
    damage : list of str
        Every part that could not be read: skipped chunks and bytes, messages on
        undefined channels, messages that do not decode with their schema, channels
        defined twice.
    skipped_chunks : int
        Chunks skipped whole (torn, CRC mismatch, absurd claimed size, bad compression).
    skipped_bytes : int
        Bytes of the file that were not read (skipped chunks and unreadable stretches).
    undecodable : dict[str, int]
        Topic -> messages that did not decode with the topic's schema.
    expected_messages : int or None
        Message count of the file's statistics record, if it was read.
    namespace : str
        The graph's namespace found with ``namespace_of`` (``''``: the root).

    """

    path: str
    profile: str = ''
    library: str = ''
    topics: dict[str, str] = field(default_factory=dict)
    channel_metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    schemas: dict[str, tuple[str, str]] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    error: str | None = None
    damage: list[str] = field(default_factory=list)
    skipped_chunks: int = 0
    skipped_bytes: int = 0
    undecodable: dict[str, int] = field(default_factory=dict)
    expected_messages: int | None = None
    namespace: str = ''

    @property
    def message_count(self) -> int:
        """Return the number of messages read."""
        return sum(len(v) for v in self.messages.values())

    def offered_qos(self, topic: str) -> list[dict]:
        """Return the offered QoS profiles recorded for ``topic`` (parsed YAML)."""
        text = self.channel_metadata.get(_qualified(topic), {}).get('offered_qos_profiles', '')
        profiles = yaml.safe_load(text) if text else []
        return list(profiles or [])

    def rosbag2_metadata(self) -> dict | None:
        """Return the parsed ``serialized_metadata`` of the ``rosbag2`` record, if present."""
        record = self.metadata.get('rosbag2')
        if not record or 'serialized_metadata' not in record:
            return None
        return yaml.safe_load(record['serialized_metadata'])


def _qualified(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


class _Decoders:
    """Pick and cache one decode function per schema."""

    def __init__(self, mode: str) -> None:
        if mode not in DECODERS:
            raise ValueError(f'decoder must be one of {", ".join(DECODERS)}, got {mode!r}')
        self.mode = mode
        self._by_schema: dict[int, Callable[[bytes], Any]] = {}
        self._mcap_factory = None

    def get(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        key = schema.id if schema is not None else -channel.id
        decoder = self._by_schema.get(key)
        if decoder is None:
            decoder = self._make(schema, channel)
            self._by_schema[key] = decoder
        return decoder

    def _make(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        if self.mode == 'raw':
            return bytes
        if schema is None or channel.message_encoding != 'cdr':
            raise RecordingReadError(f'{channel.topic}: no ROS 2 schema to decode with')
        if self.mode in ('auto', 'rclpy'):
            decoder = _rclpy_decoder(schema.name)
            if decoder is not None:
                return decoder
            if self.mode == 'rclpy':
                raise RecordingReadError(f'{channel.topic}: rclpy cannot import {schema.name}')
        if self._mcap_factory is None:
            from mcap_ros2.decoder import DecoderFactory
            self._mcap_factory = DecoderFactory()
        decoder = self._mcap_factory.decoder_for(channel.message_encoding, schema)
        if decoder is None:
            raise RecordingReadError(f'{channel.topic}: cannot decode schema encoding '
                                     f'{schema.encoding!r}')
        return decoder


def _rclpy_decoder(type_name: str) -> Callable[[bytes], Any] | None:
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3:
        return None
    try:
        from rclpy.serialization import deserialize_message
        cls = getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        return None
    return lambda data: deserialize_message(data, cls)


def read_recording(path: str | os.PathLike, topics: Iterable[str] | None = None, *,
                   decoder: str = 'auto', validate_crcs: bool = True,
                   namespace_of: str | None = None) -> Recording:
    """
    Read a recording, complete, truncated or damaged, in bounded memory.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file.
    topics : iterable of str or None
        Topics to return messages of (``odom`` and ``/odom`` are the same); None: all.
    decoder : str
        ``'auto'``, ``'rclpy'``, ``'mcap_ros2'`` or ``'raw'`` (CDR bytes).
    validate_crcs : bool
        Check chunk CRCs, so a torn chunk is skipped instead of decoded.
    namespace_of : str or None
        A topic (``odom``) whose one channel tells the namespace the graph was recorded in
        (``/v1/odom``: ``/v1``); ``topics`` are then taken relative to it and
        :attr:`Recording.namespace` is set. None: ``topics`` are taken as they are.

    Returns
    -------
    Recording
        Every readable message; what could not be read is in :attr:`Recording.damage`
        (and the first of it in :attr:`Recording.error`).

    Raises
    ------
    RecordingReadError
        If the file cannot be opened or does not start like an MCAP file.

    """
    path = os.fspath(path)
    wanted = None if topics is None else {_qualified(t) for t in topics}
    recording = Recording(path=path)
    decoders = _Decoders(decoder)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    raw: dict[int, list[tuple[int, bytes]]] = {}
    unknown_channel = 0
    try:
        for record in scan.walk(path, validate_crcs=validate_crcs):
            if isinstance(record, Message):
                raw.setdefault(record.channel_id, []).append((record.log_time, record.data))
            elif isinstance(record, scan.Damage):
                recording.damage.append(record.reason)
                recording.skipped_chunks += record.chunk
                recording.skipped_bytes += record.length
            elif isinstance(record, Channel):
                _add_channel(recording, channels, record)
            elif isinstance(record, Schema):
                _add_schema(recording, schemas, record)
            elif isinstance(record, Metadata):
                recording.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Statistics):
                recording.expected_messages = record.message_count
            elif isinstance(record, Header):
                recording.profile = record.profile
                recording.library = record.library
            elif isinstance(record, Footer):
                recording.complete = True
    except OSError as exc:
        raise RecordingReadError(f'cannot open {path!r}: {exc.strerror or exc}') from None
    except scan.NotMcapError as exc:
        raise RecordingReadError(f'{path!r} is not an MCAP file: {exc}') from None
    if recording.damage and not recording.complete:
        recording.error = recording.damage[-1]
    elif recording.damage:
        recording.error = recording.damage[0]
    elif not recording.complete:
        recording.error = 'the file ends before its footer'
    first_schema: dict[str, int] = {}
    for channel in channels.values():
        first_schema.setdefault(channel.topic, channel.schema_id)
    if namespace_of is not None:
        recording.namespace = _namespace(recording, channels.values(), namespace_of)
        if wanted is not None:
            wanted = {recording.namespace + t for t in wanted}
    for channel_id, series in raw.items():
        channel = channels.get(channel_id)
        if channel is None:
            unknown_channel += len(series)
            continue
        if wanted is not None and channel.topic not in wanted:
            continue
        if channel.schema_id != first_schema[channel.topic]:
            recording.damage.append(f'{channel.topic}: {len(series)} messages of channel '
                                    f'{channel.id} (another schema) left out')
            continue
        _decode(recording, decoders, schemas.get(channel.schema_id), channel, series)
    seen = sum(len(series) for series in raw.values())
    if recording.expected_messages is not None and recording.expected_messages > seen:
        recording.damage.append(f'{recording.expected_messages - seen} of the '
                                f'{recording.expected_messages} messages the statistics '
                                f'count are missing')
    if unknown_channel:
        recording.damage.append(f'{unknown_channel} messages on channels the file does not '
                                f'define')
    for topic, count in recording.undecodable.items():
        recording.damage.append(f'{topic}: {count} messages do not decode with the schema '
                                f'{recording.topics.get(topic) or "(none)"}')
    for series in recording.messages.values():
        series.sort(key=lambda item: item[0])
    return recording


def _namespace(recording: Recording, channels, anchor: str) -> str:
    suffix = _qualified(anchor)
    found = sorted({ch.topic[:-len(suffix)] for ch in channels if ch.topic.endswith(suffix)})
    if len(found) > 1:
        recording.damage.append(f'{suffix} recorded in several namespaces '
                                f'({", ".join(ns or "/" for ns in found)}): the first is used')
    return found[0] if found else ''


def _add_channel(recording: Recording, channels: dict, record: Channel) -> None:
    known = channels.get(record.id)
    if known is not None:
        if (known.topic, known.schema_id, known.message_encoding) != \
                (record.topic, record.schema_id, record.message_encoding):
            recording.damage.append(f'channel {record.id} defined twice ({known.topic} and '
                                    f'{record.topic}): the first definition is used')
        return
    channels[record.id] = record
    recording.topics.setdefault(record.topic, '')
    recording.channel_metadata.setdefault(record.topic, dict(record.metadata))
    others = [c for c in channels.values() if c.topic == record.topic and c.id != record.id]
    if any(c.schema_id != record.schema_id for c in others):
        recording.damage.append(f'{record.topic}: channels {others[0].id} and {record.id} '
                                f'with different schemas')


def _add_schema(recording: Recording, schemas: dict, record: Schema) -> None:
    known = schemas.get(record.id)
    if known is not None:
        if (known.name, known.encoding, known.data) != (record.name, record.encoding,
                                                        record.data):
            recording.damage.append(f'schema {record.id} defined twice ({known.name} and '
                                    f'{record.name}): the first definition is used')
        return
    schemas[record.id] = record
    recording.schemas[record.name] = (record.encoding, record.data.decode('utf-8', 'replace'))


def _decode(recording: Recording, decoders: _Decoders, schema: Schema | None,
            channel: Channel, series: list) -> None:
    if schema is not None:
        recording.topics[channel.topic] = recording.topics[channel.topic] or schema.name
    try:
        decode = decoders.get(schema, channel)
    except Exception as error:  # noqa: B902 - a damaged schema fails in any decoder factory
        recording.damage.append(f'{channel.topic}: no decoder ({error}): {len(series)} '
                                f'messages not decoded')
        return
    messages = recording.messages.setdefault(channel.topic, [])
    failed = 0
    for log_time, data in series:
        try:
            messages.append((log_time, decode(data)))
        except Exception:  # noqa: B902 - data that does not fit its schema, any decoder
            failed += 1
    if failed:
        recording.undecodable[channel.topic] = recording.undecodable.get(channel.topic, 0) + \
            failed


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None, *,
                  decoder: str = 'auto') -> dict[str, list[tuple[int, Any]]]:
    """Return ``{topic: [(log_time_ns, message), ...]}`` of a recording (see read_recording)."""
    return read_recording(path, topics, decoder=decoder).messages


__all__ = ['DECODERS', 'Recording', 'RecordingReadError', 'read_messages', 'read_recording']
