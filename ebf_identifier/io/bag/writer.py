"""Write MCAP bags in rosbag2's exact layout (``rosbag2_storage_mcap``, Jazzy), without rclpy.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap`` and, once closed, ``metadata.yaml``
(``rosbag2_bagfile_information``, version 9). The MCAP file has profile ``ros2``, one schema per
type (``ros2msg`` full text, :mod:`ebf_identifier.io.bag.schema`), channels with ``cdr`` and the
metadata ``offered_qos_profiles`` / ``topic_type_hash``, messages with ``log_time`` = receive
time and ``publish_time`` = source time, and the ``rosbag2`` metadata record written at open and
again at close. The run's scenario goes into a second metadata record, ``ebf_identifier``.

Crash safety: a chunk is written and flushed to the operating system when it holds
``chunk_size`` bytes *or* when its oldest message is ``flush_period`` seconds of wall time old
(checked on every :meth:`BagWriter.write` and :meth:`BagWriter.flush_if_due`), so after a
SIGKILL everything up to the last complete chunk is on disk, and
:class:`ebf_identifier.io.bag.reader.BagReader` recovers it.

A full or read-only disk: the failing call raises one :class:`OSError` naming the ``.mcap``
file and the reason, and :meth:`BagWriter.close` then finishes what it can without raising
again (the module is over 400 lines for these error paths, which belong with the writer).
"""

import contextlib
import errno
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any
from typing import Iterable
from typing import Mapping
from typing import Optional

from mcap.writer import CompressionType
from mcap.writer import IndexType
from mcap.writer import LIBRARY_IDENTIFIER
from mcap.writer import Writer
import yaml

from ebf_identifier import __version__
from ebf_identifier.io.bag import qos_yaml
from ebf_identifier.io.bag import schema
from ebf_identifier.io.bag.errors import BagError

#: Uncompressed bytes after which a chunk is closed. 256 KiB: zstd is then within 1 % of its
#: best ratio on these messages (IdentifierEstimate, n=4: 365 B/msg at 64 KiB, 362 at 256 KiB,
#: 362 at 1 MiB), a reader holds little in memory, and a crash at a high rate loses little.
#: The project's 100 Hz streams (~100 KB/s) reach the 1 s flush period first.
DEFAULT_CHUNK_SIZE = 256 * 1024

#: Seconds of wall time after which a pending chunk is flushed even if not full.
DEFAULT_FLUSH_PERIOD = 1.0

#: rosbag2's ``BagMetadata::version`` in Jazzy.
METADATA_VERSION = 9

ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
ROSBAG2_RECORD = 'rosbag2'
CUSTOM_RECORD = 'ebf_identifier'
METADATA_FILE = 'metadata.yaml'

_COMPRESSION = {'zstd': CompressionType.ZSTD, 'none': CompressionType.NONE}

#: Per message record: opcode 1 + length 8 + channel 2 + sequence 4 + two times 16.
_MESSAGE_OVERHEAD = 31


class _Dumper(yaml.SafeDumper):
    """Safe YAML with multi-line strings (the scenario) as readable ``|`` blocks."""


def _str_representer(dumper: yaml.SafeDumper, data: str) -> yaml.ScalarNode:
    style = '|' if '\n' in data else None
    return dumper.represent_scalar('tag:yaml.org,2002:str', data, style=style)


_Dumper.add_representer(str, _str_representer)


def dump_yaml(data: Any) -> str:
    """Dump YAML the way the bag files use it (block style, key order kept)."""
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True, width=1000)


def _check_custom_data(custom_data: Optional[Mapping[str, str]]) -> dict:
    out = {}
    for key, value in (custom_data or {}).items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError(
                f'custom_data must map str to str (MCAP metadata is text); '
                f'got {key!r}: {type(value).__name__}')
        out[key] = value
    return out


class _Topic:
    __slots__ = ('name', 'type_name', 'offered_qos', 'type_hash', 'channel_id', 'count')

    def __init__(self, name: str, type_name: str, offered_qos: list, type_hash: str,
                 channel_id: int):
        self.name = name
        self.type_name = type_name
        self.offered_qos = offered_qos
        self.type_hash = type_hash
        self.channel_id = channel_id
        self.count = 0


class _BlockSignals:
    """Defer SIGINT/SIGTERM while the file is finished, so a second Ctrl-C cannot cut it."""

    _SIGNALS = {signal.SIGINT, signal.SIGTERM}

    def __enter__(self) -> None:
        self._old = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.pthread_sigmask(signal.SIG_BLOCK, self._SIGNALS)

    def __exit__(self, *exc: Any) -> None:
        if self._old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self._old)


class BagWriter:
    """Write one bag directory; use as a context manager or call :meth:`close` in ``finally``.

    :param path: The bag directory ``<name>/`` to create; it must not exist yet.
    :param compression: ``'zstd'`` or ``'none'``. ``'zstd'`` is MCAP chunk compression, the
        kind ``ros2 bag record -s mcap --storage-preset-profile zstd_fast`` selects (not
        ``--compression-format zstd``, rosbag2's file/message compression, which the mcap
        plugin rejects). It is not that preset exactly: ``zstd_fast`` is ``compression: Zstd,
        compressionLevel: Fastest`` (zstd level -5), ``noChunkCRC: true`` and 768 KiB chunks;
        here it is zstd level 3 (python-zstandard's default), chunk CRCs on, ``chunk_size``
        chunks, closer to ``--storage-config-file`` with ``compression: Zstd``,
        ``chunkSize: 262144``.
    :param chunk_size: Uncompressed bytes after which a chunk is written.
    :param flush_period: Wall-time age (s) of the oldest pending message after which the chunk
        is written anyway.
    :param custom_data: Strings to keep with the bag (the run's scenario): stored in the
        ``ebf_identifier`` MCAP metadata record and in ``metadata.yaml`` ``custom_data``.
    :raises BagError: If ``path`` exists or cannot be created, or an option is invalid.
    """

    def __init__(self, path: 'os.PathLike[str] | str', *, compression: str = 'zstd',
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_period: float = DEFAULT_FLUSH_PERIOD,
                 custom_data: Optional[Mapping[str, str]] = None) -> None:
        self.path = Path(path)
        if compression not in _COMPRESSION:
            raise BagError(
                f'{self.path}: compression must be one of {", ".join(_COMPRESSION)}, '
                f'not {compression!r}')
        if chunk_size <= 0 or flush_period <= 0:
            raise BagError(f'{self.path}: chunk_size and flush_period must be positive')
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.flush_period = float(flush_period)
        self._custom_data = _check_custom_data(custom_data)
        self._lock = threading.RLock()
        self._closed = False
        self._error: Optional[str] = None
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._pending_bytes = 0
        self._pending_since = 0.0
        self.message_count = 0
        self.start_time: Optional[int] = None
        self.end_time: Optional[int] = None

        if self.path.name in ('', '.', '..'):
            raise BagError(f'{path}: give the bag a directory name, e.g. runs/run1')
        if self.path.exists() or self.path.is_symlink():
            raise BagError(f'{self.path}: already exists; refusing to overwrite a bag '
                           '(choose a new output directory)')
        self.file_name = f'{self.path.name}_0.mcap'
        self.file_path = self.path / self.file_name
        try:
            self.path.mkdir(parents=True)
            self._stream = open(self.file_path, 'xb')
        except FileExistsError:
            raise BagError(f'{self.path}: already exists; refusing to overwrite a bag') from None
        except OSError as exc:
            raise BagError(f'{self.path}: cannot create the bag: {exc.strerror or exc}') from None
        self._writer = Writer(
            self._stream,
            chunk_size=2**62,  # chunks are closed here, by size and by time (see _maybe_flush)
            compression=_COMPRESSION[compression],
            index_types=IndexType.ALL,
            enable_crcs=True)
        self._writer.start(profile='ros2',
                           library=f'ebf_identifier {__version__}; {LIBRARY_IDENTIFIER}')
        self._writer.add_metadata(ROSBAG2_RECORD, {'serialized_metadata': self._rosbag2_yaml()})
        if self._custom_data:
            self._writer.add_metadata(CUSTOM_RECORD, dict(self._custom_data))
        self._writer.flush()

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    # ------------------------------------------------------------------ topics and messages
    def add_topic(self, name: str, type_name: str, offered_qos: Iterable[Any] = (),
                  type_hash: Optional[str] = None,
                  definition: Optional[tuple[str, str]] = None) -> None:
        """Add a topic (an MCAP channel), and its type's schema if it is the first of that type.

        A topic's offered QoS is fixed when it is added, in the MCAP channel and in
        ``metadata.yaml`` alike: adding it again with the same type changes nothing, as
        rosbag2's ``SequentialWriter::create_topic`` does. The two must agree: rosbags'
        ``Reader`` pairs each channel with the ``metadata.yaml`` topic of equal QoS and returns
        no message of a channel that has none.

        :param name: Topic name, e.g. ``'/ebf/plant/sample'``.
        :param type_name: Type, e.g. ``'ebf_identifier_msgs/msg/PlantSample'``.
        :param offered_qos: The publishers' QoS profiles (dicts or QoSProfile-like).
        :param type_hash: ``'RIHS01_...'``; None looks it up in the installed ``.json``.
        :param definition: ``(encoding, text)`` of the schema; None builds it from the installed
            ``.msg`` files (:func:`ebf_identifier.io.bag.schema.message_definition`).
        :raises BagError: If the type is not installed (and no definition is given), or the
            topic was added before with another type.
        """
        with self._lock:
            self._check_open()
            offers = [qos_yaml.normalize_profile(p) for p in offered_qos]
            known = self._topics.get(name)
            if known is not None:
                if known.type_name != type_name:
                    raise BagError(f'{self.path}: topic {name} is already recorded as '
                                   f'{known.type_name}, not {type_name}')
                return
            if type_hash is None:
                type_hash = schema.type_hash(type_name)
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                encoding, text = (definition if definition is not None
                                  else schema.message_definition(type_name))
                schema_id = self._writer.register_schema(
                    name=type_name, encoding=encoding, data=text.encode('utf-8'))
                self._schemas[type_name] = schema_id
            channel_id = self._writer.register_channel(
                topic=name, message_encoding='cdr', schema_id=schema_id,
                metadata={'offered_qos_profiles': qos_yaml.dump_profiles(offers),
                          'topic_type_hash': type_hash})
            self._topics[name] = _Topic(name, type_name, offers, type_hash, channel_id)

    def has_topic(self, name: str) -> bool:
        """Tell whether :meth:`add_topic` was called for ``name``."""
        return name in self._topics

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Write one serialized message (CDR bytes, encapsulation header included).

        :param topic: A topic added with :meth:`add_topic`.
        :param data: The raw bytes as received (``raw=True`` subscription) or serialised.
        :param log_time_ns: Receive time, ns since the epoch (MCAP ``log_time``).
        :param publish_time_ns: Source time, ns since the epoch (MCAP ``publish_time``).
        :raises BagError: If the topic was not added or the writer is closed.
        """
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise BagError(f'{self.path}: topic {topic} was not added (call add_topic first)')
            log_time_ns = int(log_time_ns)
            publish_time_ns = int(publish_time_ns)
            if log_time_ns < 0 or publish_time_ns < 0:
                raise BagError(f'{self.path}: negative timestamp on {topic}')
            with self._disk_errors():
                self._writer.add_message(channel_id=entry.channel_id, log_time=log_time_ns,
                                         data=bytes(data), publish_time=publish_time_ns,
                                         sequence=0)
            entry.count += 1
            self.message_count += 1
            if self.start_time is None or log_time_ns < self.start_time:
                self.start_time = log_time_ns
            if self.end_time is None or log_time_ns > self.end_time:
                self.end_time = log_time_ns
            if not self._pending_bytes:
                self._pending_since = time.monotonic()
            self._pending_bytes += len(data) + _MESSAGE_OVERHEAD
            with self._disk_errors():
                self._maybe_flush()

    def flush_if_due(self) -> None:
        """Write the pending chunk if the flush period has passed (call it from a timer)."""
        with self._lock:
            if not self._closed:
                with self._disk_errors():
                    self._maybe_flush()

    def flush(self) -> None:
        """Write the pending chunk now and flush the file to the operating system."""
        with self._lock:
            self._check_open()
            with self._disk_errors():
                self._flush()

    def set_custom_data(self, custom_data: Mapping[str, str]) -> None:
        """Merge strings into the custom data and write an ``ebf_identifier`` record now.

        Written at once (and again at close), so that a bag cut short by a crash still has it;
        readers use the last record.

        :param custom_data: e.g. ``{'scenario_name': ..., 'scenario_yaml': ...}``.
        """
        with self._lock:
            self._check_open()
            self._custom_data.update(_check_custom_data(custom_data))
            with self._disk_errors():
                self._writer.add_metadata(CUSTOM_RECORD, dict(self._custom_data))
                self._flush()

    @property
    def custom_data(self) -> dict:
        """A copy of the custom data so far."""
        return dict(self._custom_data)

    def topic_counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: t.count for name, t in self._topics.items()}

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``; idempotent.

        SIGINT and SIGTERM are deferred while it runs (in the main thread), so a signal that
        arrives during shutdown cannot leave a half-written footer.

        After a write failed (:attr:`error`: a full disk) closing does what it still can
        and raises nothing more, the failure having been raised already: it tries the
        footer, closes the file, and tries to write ``metadata.yaml`` with the reason in
        its custom data (``write_error``), which on a disk that is still full fails too
        and leaves no ``metadata.yaml.tmp``. The MCAP file then holds every chunk written
        before the failure, which :class:`~ebf_identifier.io.bag.reader.BagReader` recovers.

        :raises OSError: If finishing fails now (not after an earlier failure); the path of
            the file is its ``filename``.
        """
        with self._lock, _BlockSignals():
            if self._closed:
                return
            self._closed = True
            failed_before = self.error is not None
            try:
                with self._disk_errors():
                    try:
                        self._writer.add_metadata(
                            ROSBAG2_RECORD, {'serialized_metadata': self._rosbag2_yaml()})
                        if self._custom_data:
                            self._writer.add_metadata(CUSTOM_RECORD, dict(self._custom_data))
                        self._writer.finish()
                        self._stream.flush()
                        os.fsync(self._stream.fileno())
                    finally:
                        self._close_stream()
            except OSError:
                if not failed_before:
                    self._write_metadata_best_effort()
                    raise
            if self.error is not None:
                self._write_metadata_best_effort()
                return
            self._write_metadata()

    @property
    def error(self) -> Optional[str]:
        """Why writing failed (``'No space left on device (ENOSPC)'``), or None."""
        return self._error

    def _close_stream(self) -> None:
        try:
            self._stream.close()
        except OSError:
            # the buffer could not be written out; drop it so the file is closed all the same
            with contextlib.suppress(OSError, ValueError):
                os.close(self._stream.fileno())

    def _write_metadata(self) -> None:
        tmp = self.path / (METADATA_FILE + '.tmp')
        try:
            tmp.write_text(dump_yaml({'rosbag2_bagfile_information': self.bag_metadata()}),
                           encoding='utf-8')
            os.replace(tmp, self.path / METADATA_FILE)
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink()

    def _write_metadata_best_effort(self) -> None:
        self._custom_data['write_error'] = self.error or 'unknown'
        with contextlib.suppress(OSError):
            self._write_metadata()

    @contextlib.contextmanager
    def _disk_errors(self):
        """Turn an OSError of the file into one naming it; remember it (:attr:`error`)."""
        try:
            yield
        except OSError as exc:
            reason = exc.strerror or str(exc)
            if exc.errno in errno.errorcode:
                reason = f'{reason} ({errno.errorcode[exc.errno]})'
            self._error = self._error or reason
            raise OSError(exc.errno, reason, str(self.file_path)) from None

    # ------------------------------------------------------------------ metadata
    def bag_metadata(self) -> dict:
        """The rosbag2 ``BagMetadata`` (v9) of what was written so far, as plain data."""
        start = self.start_time or 0
        duration = (self.end_time - self.start_time) if self.start_time is not None else 0
        topics = [{
            'topic_metadata': {
                'name': t.name,
                'type': t.type_name,
                'serialization_format': 'cdr',
                'offered_qos_profiles': [dict(p) for p in t.offered_qos],
                'type_description_hash': t.type_hash,
            },
            'message_count': t.count,
        } for t in self._topics.values()]
        return {
            'version': METADATA_VERSION,
            'storage_identifier': STORAGE_ID,
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self.message_count,
            'topics_with_message_count': topics,
            # rosbag2's mcap plugin compresses chunks itself and reports no bag compression.
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.file_name],
            'files': [{
                'path': self.file_name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': self.message_count,
            }],
            'custom_data': dict(self._custom_data) or None,
            'ros_distro': ROS_DISTRO,
        }

    def _rosbag2_yaml(self) -> str:
        return dump_yaml(self.bag_metadata())

    # ------------------------------------------------------------------ internals
    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'{self.path}: the bag is closed')

    def _maybe_flush(self) -> None:
        if self._pending_bytes and (
                self._pending_bytes >= self.chunk_size
                or time.monotonic() - self._pending_since >= self.flush_period):
            self._flush()

    def _flush(self) -> None:
        self._writer.flush()  # finishes the chunk (if it has messages) and flushes the stream
        self._pending_bytes = 0
