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

The file is read sequentially (the non-seeking way), so a recording without its summary
and footer -- the recorder was killed, the disk filled -- still yields every complete
chunk; reading stops at the first incomplete or corrupt record and says why
(:attr:`Recording.error`). Messages are returned per topic as ``(log_time_ns, message)``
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

from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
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
        Why reading stopped before the footer, None for a complete file.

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
                   decoder: str = 'auto', validate_crcs: bool = True) -> Recording:
    """
    Read a recording, complete or truncated.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file.
    topics : iterable of str or None
        Topics to return messages of (``odom`` and ``/odom`` are the same); None: all.
    decoder : str
        ``'auto'``, ``'rclpy'``, ``'mcap_ros2'`` or ``'raw'`` (CDR bytes).
    validate_crcs : bool
        Check chunk CRCs, so a torn chunk is reported instead of decoded.

    Returns
    -------
    Recording
        Everything up to the footer, or up to the first unreadable record.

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
    try:
        stream = open(path, 'rb')
    except OSError as exc:
        raise RecordingReadError(f'cannot open {path!r}: {exc.strerror or exc}') from None
    with stream:
        records = StreamReader(stream, validate_crcs=validate_crcs).records
        first = True
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as exc:  # noqa: B902 - any parse failure ends the readable part
                if first:
                    raise RecordingReadError(f'{path!r} is not an MCAP file: {exc}') from None
                recording.error = (f'{type(exc).__name__}: '
                                   f'{str(exc) or "the file ends before its footer"}')
                # A footer without the closing magic is still a cut file.
                recording.complete = False
                break
            first = False
            if isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    recording.error = f'message on unknown channel {record.channel_id}'
                    break
                if wanted is not None and channel.topic not in wanted:
                    continue
                decode = decoders.get(schemas.get(channel.schema_id), channel)
                recording.messages.setdefault(channel.topic, []).append(
                    (record.log_time, decode(record.data)))
            elif isinstance(record, Channel):
                channels[record.id] = record
                schema = schemas.get(record.schema_id)
                recording.topics[record.topic] = schema.name if schema else ''
                recording.channel_metadata[record.topic] = dict(record.metadata)
            elif isinstance(record, Schema):
                schemas[record.id] = record
                recording.schemas[record.name] = (record.encoding,
                                                  record.data.decode('utf-8', 'replace'))
            elif isinstance(record, Metadata):
                recording.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Header):
                recording.profile = record.profile
                recording.library = record.library
            elif isinstance(record, Footer):
                recording.complete = True
    for series in recording.messages.values():
        series.sort(key=lambda item: item[0])
    return recording


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None, *,
                  decoder: str = 'auto') -> dict[str, list[tuple[int, Any]]]:
    """Return ``{topic: [(log_time_ns, message), ...]}`` of a recording (see read_recording)."""
    return read_recording(path, topics, decoder=decoder).messages


__all__ = ['DECODERS', 'Recording', 'RecordingReadError', 'read_messages', 'read_recording']
