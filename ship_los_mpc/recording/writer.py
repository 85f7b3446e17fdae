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
Write MCAP recordings the way rosbag2's MCAP storage plugin does.

The file has the ``ros2`` profile; each message type is a schema ``pkg/msg/Type`` with
encoding ``ros2msg`` holding the complete definition (:mod:`.msgdefs`); each topic is a
channel with message encoding ``cdr`` and the metadata ``offered_qos_profiles`` (the
publishers' QoS as YAML, rosbag2 metadata version 9) and ``topic_type_hash`` (RIHS01).
On close a metadata record ``rosbag2`` carries ``serialized_metadata``, the bag's
``metadata.yaml`` content, and the summary section indexes the chunks, so the bare
``.mcap`` file is what ``ros2 bag play``, ``ros2 bag info``, Foxglove and rosbags read.

Durability: the :class:`mcap.writer.Writer` keeps the open chunk in memory. Here the
chunk is closed and handed to the operating system at least every ``flush_interval``
seconds (on the next write, and from the owner's timer through :meth:`flush`), so a
process killed with SIGKILL leaves a file whose complete chunks a non-seeking reader
recovers (:mod:`.reader`). Write errors are never swallowed: they raise
:class:`RecordingWriteError` naming the file, the reason and what was lost.

No rclpy import: the node converts its QoS objects into :class:`QosProfile`.
"""

from __future__ import annotations

from dataclasses import dataclass
import errno as errno_module
import os
from pathlib import Path
import re
import threading
import time
from typing import Any, Iterable, Mapping, Sequence

from mcap.exceptions import McapError
from mcap.writer import CompressionType, LIBRARY_IDENTIFIER, Writer

from ship_los_mpc.contract import nanoseconds_to_sec_nanosec
from ship_los_mpc.recording.msgdefs import (get_message_definition, MessageDefinition,
                                            normalise_type_name)

#: Compression names accepted by :class:`McapBagWriter` (MCAP chunk compression).
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}
#: rosbag2 metadata version written (Jazzy: QoS policies as strings).
METADATA_VERSION = 9
#: Largest duration of ROS (RMW_DURATION_INFINITE), ns.
DURATION_INFINITE_NS = 2**63 - 1
#: Chunk size limit, bytes (the MCAP C++ writer's default, which rosbag2 uses).
DEFAULT_CHUNK_SIZE = 768 * 1024

# rmw policy enum values -> rmw_qos_*_policy_to_str names (values are those of rmw/types.h,
# which rclpy's policy enums share); rosbag2 writes 'unknown' for anything else.
HISTORY_NAMES = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
RELIABILITY_NAMES = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                     4: 'best_available'}
DURABILITY_NAMES = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
                    4: 'best_available'}
LIVELINESS_NAMES = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown',
                    5: 'best_available'}


class RecordingError(Exception):
    """Raise when a recording cannot be created or written."""


class OutputExistsError(RecordingError):
    """Raise when the output file exists and overwriting was not allowed."""


class RecordingWriteError(RecordingError):
    """
    Raise when the operating system refuses to create or write the recording.

    Attributes
    ----------
    path : str
        The recording file.
    errno : int or None
        The OS error number (``errno.ENOSPC``, ``errno.EACCES``, ...).

    """

    def __init__(self, message: str, path: str, errno: int | None) -> None:
        super().__init__(message)
        self.path = path
        self.errno = errno


@dataclass(frozen=True)
class QosProfile:
    """
    One offered QoS profile as rosbag2 records it (rmw_qos_profile_t fields).

    Policies are rmw's lower-case names (``keep_last``, ``reliable``, ``transient_local``,
    ``automatic``, ...); durations are in ns, :data:`DURATION_INFINITE_NS` for infinite.
    The defaults are what a DDS endpoint reports for a default publisher (history and
    depth are not part of discovery data, so they read ``unknown`` and 0).
    """

    history: str = 'unknown'
    depth: int = 0
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def from_rmw(cls, history: int, depth: int, reliability: int, durability: int,
                 deadline_ns: int, lifespan_ns: int, liveliness: int,
                 liveliness_lease_duration_ns: int,
                 avoid_ros_namespace_conventions: bool) -> 'QosProfile':
        """Build from rmw enum values (as rclpy's QoSProfile holds them) and ns durations."""
        return cls(HISTORY_NAMES.get(int(history), 'unknown'), int(depth),
                   RELIABILITY_NAMES.get(int(reliability), 'unknown'),
                   DURABILITY_NAMES.get(int(durability), 'unknown'), int(deadline_ns),
                   int(lifespan_ns), LIVELINESS_NAMES.get(int(liveliness), 'unknown'),
                   int(liveliness_lease_duration_ns), bool(avoid_ros_namespace_conventions))

    def to_yaml_node(self) -> dict[str, Any]:
        """Return the mapping rosbag2 encodes (key order of rosbag2_storage/qos.cpp)."""
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _rmw_time(self.deadline_ns),
            'lifespan': _rmw_time(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _rmw_time(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


def _rmw_time(ns: int) -> dict[str, int]:
    ns = max(0, min(int(ns), DURATION_INFINITE_NS))
    sec, nsec = nanoseconds_to_sec_nanosec(ns)
    return {'sec': sec, 'nsec': nsec}


# --- YAML in yaml-cpp's block style (what rosbag2's YAML::Dump produces) -------------------

_PLAIN_SAFE = re.compile(r'^[A-Za-z0-9_/.][A-Za-z0-9_/.\-+ ]*$')
_YAML_SPECIAL = re.compile(r'^(?:~|null|Null|NULL|true|True|TRUE|false|False|FALSE|y|Y|yes|Yes|'
                           r'YES|n|N|no|No|NO|on|On|ON|off|Off|OFF|[-+]?[0-9.][0-9._eE+\-]*|'
                           r'\.inf|\.nan)$')


def _scalar(value: Any) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if _PLAIN_SAFE.match(text) and not _YAML_SPECIAL.match(text) and not text.endswith(' '):
        return text
    escaped = text.replace('\\', '\\\\').replace('"', '\\"').replace('\n', '\\n')
    return f'"{escaped}"'


def _is_block(value: Any) -> bool:
    return isinstance(value, (dict, list, tuple)) and len(value) > 0


def _block_lines(value: Any, indent: int) -> list[str]:
    """Return the fully indented lines of a non-empty mapping or sequence."""
    pad = ' ' * indent
    lines: list[str] = []
    if isinstance(value, dict):
        for key, item in value.items():
            if _is_block(item):
                # yaml-cpp puts a nested mapping or sequence on the next lines, 2 deeper.
                lines.append(f'{pad}{_scalar(key)}:')
                lines.extend(_block_lines(item, indent + 2))
            else:
                lines.append(f'{pad}{_scalar(key)}: {_flow_empty(item)}')
    else:
        for item in value:
            if _is_block(item):
                sub = _block_lines(item, indent + 2)
                lines.append(f'{pad}- {sub[0][indent + 2:]}')
                lines.extend(sub[1:])
            else:
                lines.append(f'{pad}- {_flow_empty(item)}')
    return lines


def _flow_empty(value: Any) -> str:
    if isinstance(value, dict):
        return '{}'
    if isinstance(value, (list, tuple)):
        return '[]'
    return _scalar(value)


def dump_yaml(value: Any) -> str:
    """
    Return ``value`` (dicts, lists, str, int, bool, None) as yaml-cpp's ``YAML::Dump``.

    Block style, nested collections indented by two, no trailing newline; empty
    collections as ``[]``/``{}``, None as ``~``, strings quoted only when needed.
    """
    if not _is_block(value):
        return _flow_empty(value)
    return '\n'.join(_block_lines(value, 0))


def qos_profiles_yaml(profiles: Iterable[QosProfile]) -> str:
    """Return the ``offered_qos_profiles`` channel metadata value (rosbag2 metadata v9)."""
    return dump_yaml([p.to_yaml_node() for p in profiles])


# --- writer -------------------------------------------------------------------------------

@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos: tuple[QosProfile, ...]
    type_hash: str
    message_count: int = 0


def _describe_os_error(exc: OSError) -> str:
    code = exc.errno
    name = errno_module.errorcode.get(code, '') if code is not None else ''
    reason = exc.strerror or str(exc)
    return f'{reason} ({name})' if name else reason


class McapBagWriter:
    """
    Write one MCAP recording, topic by topic, as rosbag2 would.

    Parameters
    ----------
    path : str or os.PathLike
        Output file. Parent directories are created.
    overwrite : bool
        Replace an existing file; otherwise an existing file raises
        :class:`OutputExistsError` and is left untouched.
    compression : str
        Chunk compression: ``'zstd'`` (default), ``'lz4'`` or ``'none'``.
    flush_interval : float or None
        Longest time, s (monotonic wall clock), a written message may stay in the open
        chunk before :meth:`write` closes the chunk; ``None``: only size and
        :meth:`flush` close chunks.
    chunk_size : int
        Uncompressed chunk size, bytes, beyond which a chunk is closed.
    ros_distro : str
        Value of ``ros_distro`` in the ``rosbag2`` metadata record.
    library : str
        Writer name stored in the MCAP header.

    Raises
    ------
    OutputExistsError
        If ``path`` exists and ``overwrite`` is false.
    RecordingWriteError
        If the file cannot be created or its header written.
    RecordingError
        For an unknown or unavailable compression.

    """

    def __init__(self, path: str | os.PathLike, *, overwrite: bool = False,
                 compression: str = 'zstd', flush_interval: float | None = 1.0,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, ros_distro: str = 'jazzy',
                 library: str = '') -> None:
        if compression not in COMPRESSIONS:
            raise RecordingError(f'unknown compression {compression!r}; expected one of '
                                 f'{", ".join(COMPRESSIONS)}')
        if flush_interval is not None and not flush_interval > 0.0:
            raise RecordingError(f'flush_interval must be positive, got {flush_interval!r}')
        self.path = str(path)
        self.compression = compression
        self.flush_interval = flush_interval
        self.ros_distro = ros_distro
        self._lock = threading.RLock()
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._message_count = 0
        self._unflushed = 0
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._failed: RecordingWriteError | None = None
        self._lost = 0
        self._closed = False
        self._last_flush = time.monotonic()
        self._stream = self._open(overwrite)
        try:
            self._writer = Writer(self._stream, chunk_size=chunk_size,
                                  compression=COMPRESSIONS[compression])
        except McapError as exc:
            self._stream.close()
            raise RecordingError(f'cannot write {compression} chunks: {exc}') from None
        version = _package_version()
        header_library = library or f'ship_los_mpc {version} mcap_recorder; {LIBRARY_IDENTIFIER}'
        try:
            self._guard('write the MCAP header',
                        lambda: self._writer.start('ros2', header_library))
            self._guard('write the MCAP header', self._stream.flush)
        except RecordingWriteError:
            self.abort()
            raise

    def _open(self, overwrite: bool):
        path = Path(self.path)
        if not overwrite and (path.exists() or path.is_symlink()):
            raise OutputExistsError(f'refusing to overwrite existing recording {self.path!r} '
                                    '(set overwrite to replace it)')
        try:
            if path.parent and not path.parent.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
            # O_EXCL: a file created between the check and the open is not clobbered either.
            return open(path, 'wb' if overwrite else 'xb')
        except FileExistsError:
            raise OutputExistsError(f'refusing to overwrite existing recording {self.path!r} '
                                    '(set overwrite to replace it)') from None
        except OSError as exc:
            raise RecordingWriteError(f'cannot create recording {self.path!r}: '
                                      f'{_describe_os_error(exc)}', self.path,
                                      exc.errno) from None

    def _guard(self, action: str, operation):
        """Run a writer operation; turn an OS error into RecordingWriteError, once and for all."""
        if self._failed is not None:
            raise self._failed
        try:
            return operation()
        except OSError as exc:
            lost = self._lost = self._unflushed
            detail = f'; {lost} message(s) not yet on disk are lost' if lost else ''
            self._failed = RecordingWriteError(
                f'cannot {action} to recording {self.path!r}: {_describe_os_error(exc)}'
                f'{detail}', self.path, exc.errno)
            raise self._failed from None

    # -- topics and messages ------------------------------------------------------------

    def add_topic(self, topic: str, type_name: str,
                  offered_qos: Sequence[QosProfile] = (),
                  definition: MessageDefinition | None = None) -> int:
        """
        Register a topic (MCAP channel, and its schema on first use of the type).

        Parameters
        ----------
        topic : str
            Fully qualified topic name, for example ``/odom``.
        type_name : str
            ``pkg/msg/Type``.
        offered_qos : sequence of QosProfile
            QoS offered by the topic's publishers, recorded in the channel metadata.
        definition : MessageDefinition or None
            Complete definition; read from the installed interface files when None.

        Returns
        -------
        int
            The MCAP channel id.

        Raises
        ------
        RecordingError
            If the topic was added before with another type, or the definition is missing.

        """
        type_name = normalise_type_name(type_name)
        with self._lock:
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.type_name != type_name:
                    raise RecordingError(f'topic {topic} already recorded as '
                                         f'{known.type_name}, not {type_name}')
                return known.channel_id
            if definition is None:
                try:
                    definition = get_message_definition(type_name)
                except LookupError as exc:
                    raise RecordingError(f'cannot record {topic}: {exc}') from None
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                schema_id = self._guard('write a schema', lambda: self._writer.register_schema(
                    type_name, definition.encoding, definition.text.encode('utf-8')))
                self._schemas[type_name] = schema_id
            offered = tuple(offered_qos)
            metadata = {'offered_qos_profiles': qos_profiles_yaml(offered),
                        'topic_type_hash': definition.type_hash}
            channel_id = self._guard('write a channel', lambda: self._writer.register_channel(
                topic, 'cdr', schema_id, metadata))
            self._topics[topic] = _Topic(topic, type_name, channel_id, offered,
                                         definition.type_hash)
            return channel_id

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """
        Append one serialized (CDR) message.

        Parameters
        ----------
        topic : str
            A topic registered with :meth:`add_topic`.
        data : bytes
            The message exactly as received (CDR with its encapsulation header).
        log_time_ns : int
            Receive time, ns (the recorder's clock; sim time in a sim-time graph).
        publish_time_ns : int or None
            Publish time, ns; rosbag2 records the receive time here too (the default).

        Raises
        ------
        RecordingWriteError
            If the operating system refuses the data (disk full, permission, ...).

        """
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise RecordingError(f'negative log time {log_time_ns} ns on {topic}')
        publish = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise RecordingError(f'topic {topic} was not added to the recording')
            payload = bytes(data)
            self._check_open()
            # Counted first: if the chunk this message closes cannot be written, the loss
            # reported includes it.
            entry.message_count += 1
            self._message_count += 1
            self._unflushed += 1
            self._guard('write a message', lambda: self._writer.add_message(
                entry.channel_id, log_time_ns, payload, publish))
            if self._start_ns is None or log_time_ns < self._start_ns:
                self._start_ns = log_time_ns
            if self._end_ns is None or log_time_ns > self._end_ns:
                self._end_ns = log_time_ns
            if (self.flush_interval is not None
                    and time.monotonic() - self._last_flush >= self.flush_interval):
                self._flush_locked()

    def flush(self) -> None:
        """
        Close the open chunk and hand everything written so far to the operating system.

        After this returns, a SIGKILL of the process loses nothing written before.
        """
        with self._lock:
            self._check_open()
            self._flush_locked()

    def _flush_locked(self) -> None:
        self._guard('write a chunk', self._writer.flush)
        self._unflushed = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """
        Finish the file: rosbag2 metadata record, summary, index and footer.

        Raises
        ------
        RecordingWriteError
            If the summary cannot be written; the complete chunks stay readable.

        """
        with self._lock:
            if self._closed:
                return
            if self._failed is not None:
                self.abort()
                raise self._failed
            try:
                metadata = {'serialized_metadata': self.serialized_metadata()}
                self._guard('write the rosbag2 metadata',
                            lambda: self._writer.add_metadata('rosbag2', metadata))
                self._guard('write the summary', self._writer.finish)
                self._guard('write the summary', self._stream.flush)
                self._guard('write the summary', lambda: os.fsync(self._stream.fileno()))
                self._unflushed = 0
            finally:
                self.abort()

    def abort(self) -> None:
        """Close the file without a summary (after a failure); complete chunks stay readable."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._stream.close()
            except OSError:
                # The failure that led here was already reported; buffered bytes that the
                # OS refuses again are the same loss.
                pass

    def _check_open(self) -> None:
        if self._closed:
            raise RecordingError(f'recording {self.path!r} is closed')
        if self._failed is not None:
            raise self._failed

    def __enter__(self) -> 'McapBagWriter':
        """Return self."""
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """Close the file (abort it when leaving with an exception)."""
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # -- information ----------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        """Return whether the file is closed."""
        return self._closed

    @property
    def failed(self) -> RecordingWriteError | None:
        """Return the write error that stopped this recording, None while it is healthy."""
        return self._failed

    @property
    def message_count(self) -> int:
        """Return the number of messages written."""
        return self._message_count

    @property
    def lost_count(self) -> int:
        """Return the number of written messages a write error kept off the disk."""
        return self._lost

    @property
    def unflushed_count(self) -> int:
        """Return the number of messages still in the open chunk (lost on SIGKILL)."""
        return self._unflushed

    @property
    def bytes_written(self) -> int:
        """Return the file size handed to the operating system so far, bytes."""
        try:
            return self._stream.tell()
        except (OSError, ValueError):
            return 0

    def topic_counts(self) -> dict[str, int]:
        """Return the number of messages written per topic."""
        with self._lock:
            return {name: entry.message_count for name, entry in self._topics.items()}

    def topics(self) -> dict[str, str]:
        """Return the registered topics and their types."""
        with self._lock:
            return {name: entry.type_name for name, entry in self._topics.items()}

    def serialized_metadata(self) -> str:
        """Return the ``rosbag2`` metadata record's YAML (rosbag2 BagMetadata, version 9)."""
        with self._lock:
            start = self._start_ns or 0
            duration = (self._end_ns - start) if self._end_ns is not None else 0
            name = os.path.basename(self.path)
            node: Mapping[str, Any] = {
                'version': METADATA_VERSION,
                'storage_identifier': 'mcap',
                'duration': {'nanoseconds': duration},
                'starting_time': {'nanoseconds_since_epoch': start},
                'message_count': self._message_count,
                'topics_with_message_count': [
                    {'topic_metadata': {
                        'name': entry.name,
                        'type': entry.type_name,
                        'serialization_format': 'cdr',
                        'offered_qos_profiles': [q.to_yaml_node() for q in entry.offered_qos],
                        'type_description_hash': entry.type_hash,
                    }, 'message_count': entry.message_count}
                    for entry in self._topics.values()],
                # rosbag2's own (file/message) compression; MCAP chunk compression is not it.
                'compression_format': '',
                'compression_mode': '',
                'relative_file_paths': [name],
                'files': [{'path': name,
                           'starting_time': {'nanoseconds_since_epoch': start},
                           'duration': {'nanoseconds': duration},
                           'message_count': self._message_count}],
                'custom_data': None,
                'ros_distro': self.ros_distro,
            }
            return dump_yaml(dict(node))


def _package_version() -> str:
    try:
        from importlib.metadata import version
        return version('ship_los_mpc')
    except Exception:  # noqa: B902 - metadata is optional, any failure means "unknown"
        return 'unknown'


__all__ = ['COMPRESSIONS', 'DEFAULT_CHUNK_SIZE', 'DURATION_INFINITE_NS', 'McapBagWriter',
           'METADATA_VERSION', 'OutputExistsError', 'QosProfile', 'RecordingError',
           'RecordingWriteError', 'dump_yaml', 'qos_profiles_yaml']
