"""Read bags written by :mod:`ebf_identifier.bag.writer` or by rosbag2 (MCAP), without rclpy.

:class:`BagReader` opens a bag directory (its ``metadata.yaml`` if present, else the
``<name>_<N>.mcap`` files in it) or a bare ``.mcap`` file. A file with a valid summary is read
through its chunk index; a file without one (the writer was killed) is scanned record by record
and *recovered* up to its last complete chunk: :attr:`BagReader.recovered` is then True and
:attr:`BagReader.recovered_messages` tells how many messages it holds.

Every problem is a :class:`ebf_identifier.bag.errors.BagError` with a one-line message that
names the file: empty file, not an MCAP file, truncated with nothing to recover, corrupt chunk
(CRC mismatch or decompression failure, with its offset), a type not installed (only where it is
needed: :meth:`BagReader.require_types`). The mcap/zstd/struct exceptions never escape.
"""

from collections import namedtuple
from dataclasses import dataclass
from dataclasses import field
import heapq
from io import BytesIO
import os
from pathlib import Path
import re
import struct
from typing import Any
from typing import Iterable
from typing import Iterator
from typing import Optional
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import Message
from mcap.records import Metadata
from mcap.records import Schema
from mcap.records import Header
import yaml
import zstandard

from ebf_identifier.bag import qos_yaml
from ebf_identifier.bag import schema as schema_mod
from ebf_identifier.bag.errors import BagError
from ebf_identifier.bag.writer import CUSTOM_RECORD
from ebf_identifier.bag.writer import METADATA_FILE
from ebf_identifier.bag.writer import ROSBAG2_RECORD

MAGIC = b'\x89MCAP0\r\n'

#: One message of a bag: raw CDR bytes and its two times (ns since the epoch).
BagMessage = namedtuple('BagMessage', 'topic type_name data log_time publish_time')

#: One topic of a bag.
TopicInfo = namedtuple('TopicInfo', 'name type count offered_qos type_hash')

#: Errors a damaged file can raise while being parsed.
_PARSE_ERRORS = (McapError, struct.error, EOFError, UnicodeDecodeError, ValueError,
                 IndexError, KeyError, OverflowError, MemoryError, zstandard.ZstdError)

_SPLIT_FILE = re.compile(r'^.+_(\d+)\.mcap$')


@dataclass
class _ChunkRef:
    offset: int
    start: int
    end: int
    number: int
    messages: int = -1  # -1: not counted (indexed files)


@dataclass
class _McapFile:
    """What one MCAP file holds, from its summary or from a scan."""

    path: Path
    size: int
    profile: str = ''
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    chunks: list = field(default_factory=list)
    loose: list = field(default_factory=list)  # messages outside chunks
    channel_counts: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)  # name -> last record's dict
    compressions: set = field(default_factory=set)
    start: Optional[int] = None
    end: Optional[int] = None
    recovered: bool = False
    truncated_at: Optional[int] = None
    problem: str = ''

    @property
    def message_count(self) -> int:
        return sum(self.channel_counts.values())


def _chunk_records(chunk: Chunk, where: str) -> list:
    """Decompress, CRC-check and parse the records of a chunk; BagError naming ``where``."""
    try:
        if chunk.compression == 'zstd':
            data = zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == '':
            data = chunk.data
        elif chunk.compression == 'lz4':
            try:
                import lz4.frame
            except ImportError:
                raise BagError(f'{where}: lz4-compressed, and the lz4 module is not installed') \
                    from None
            data = lz4.frame.decompress(chunk.data)
        else:
            raise BagError(f'{where}: unknown compression {chunk.compression!r}')
    except BagError:
        raise
    except Exception as exc:  # zstd/lz4 raise their own types on damaged input
        raise BagError(f'{where}: decompression failed ({_reason(exc)})') from None
    if len(data) != chunk.uncompressed_size:
        raise BagError(f'{where}: decompressed to {len(data)} bytes, expected '
                       f'{chunk.uncompressed_size}')
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise BagError(f'{where}: CRC mismatch (stored {chunk.uncompressed_crc:#010x}, '
                       f'computed {zlib.crc32(data):#010x})')
    try:
        return _parse_records(data)
    except _PARSE_ERRORS as exc:
        raise BagError(f'{where}: malformed record inside ({_reason(exc)})') from None


def _parse_records(data: bytes) -> list:
    out = []
    pos = 0
    while pos < len(data):
        opcode, length = struct.unpack_from('<BQ', data, pos)
        pos += 9
        body = data[pos:pos + length]
        if len(body) != length:
            raise ValueError(f'record of {length} bytes runs past the end')
        pos += length
        record = _parse_record(opcode, body)
        if record is not None:
            out.append(record)
    return out


def _parse_record(opcode: int, body: bytes) -> Any:
    stream = ReadDataStream(BytesIO(body))
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    if opcode == Opcode.CHUNK:
        return Chunk.read(stream)
    if opcode == Opcode.METADATA:
        return Metadata.read(stream)
    if opcode == Opcode.HEADER:
        return Header.read(stream)
    return None


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f'{type(exc).__name__}: {text[0]}' if text else type(exc).__name__


def _open_file(path: Path) -> _McapFile:
    try:
        size = path.stat().st_size
        with open(path, 'rb') as stream:
            head = stream.read(8)
            stream.seek(max(size - 8, 0))
            tail = stream.read(8)
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None
    if size == 0:
        raise BagError(f'{path}: empty file (0 bytes), not an MCAP bag')
    if head != MAGIC:
        raise BagError(f'{path}: not an MCAP file (bad magic {head[:8]!r})')
    info = _McapFile(path=path, size=size)
    if size >= 8 + 9 + 20 + 8 and tail == MAGIC:
        try:
            if _read_summary(info):
                return info
        except _PARSE_ERRORS:
            info = _McapFile(path=path, size=size)
            info.problem = 'summary unreadable'
    _scan(info, has_footer=tail == MAGIC and size > 16)
    return info


def _read_summary(info: _McapFile) -> bool:
    """Fill ``info`` from the summary section; False if there is none to use."""
    with open(info.path, 'rb') as stream:
        reader = SeekingReader(stream)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            return False
        stats = summary.statistics
        if stats.message_count and not summary.chunk_indexes:
            return False  # unchunked file: scan it
        info.profile = reader.get_header().profile
        info.schemas = dict(summary.schemas)
        info.channels = dict(summary.channels)
        info.channel_counts = dict(stats.channel_message_counts)
        if stats.message_count:
            info.start, info.end = stats.message_start_time, stats.message_end_time
        for number, index in enumerate(
                sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)):
            info.chunks.append(_ChunkRef(index.chunk_start_offset, index.message_start_time,
                                         index.message_end_time, number))
            info.compressions.add(index.compression or 'none')
        for index in sorted(summary.metadata_indexes, key=lambda m: m.offset):
            stream.seek(index.offset)
            opcode, length = struct.unpack('<BQ', stream.read(9))
            record = _parse_record(opcode, stream.read(length))
            if isinstance(record, Metadata):
                info.metadata[record.name] = dict(record.metadata)
    return True


def _scan(info: _McapFile, has_footer: bool) -> None:
    """Read a file record by record, keeping everything before the first bad record."""
    counts: dict[int, int] = {}
    number = 0

    def add_message(message: Message, into: Optional[_ChunkRef]) -> None:
        counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
        info.start = message.log_time if info.start is None else min(info.start,
                                                                     message.log_time)
        info.end = message.log_time if info.end is None else max(info.end, message.log_time)
        if into is None:
            info.loose.append(message)
        else:
            into.messages += 1

    def take(record: Any, chunk: Optional[_ChunkRef] = None) -> None:
        if isinstance(record, Schema):
            info.schemas[record.id] = record
        elif isinstance(record, Channel):
            info.channels[record.id] = record
        elif isinstance(record, Message):
            add_message(record, chunk)
        elif isinstance(record, Metadata):
            info.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Header):
            info.profile = record.profile

    with open(info.path, 'rb') as stream:
        stream.seek(8)
        pos = 8
        while True:
            head = stream.read(9)
            if len(head) < 9:
                problem = f'truncated at byte {pos} (no footer)'
                break
            opcode, length = struct.unpack('<BQ', head)
            if opcode in (Opcode.DATA_END, Opcode.FOOTER):
                problem = ''
                break
            if length > info.size - pos - 9:
                problem = f'truncated at byte {info.size} inside a record starting at {pos}'
                break
            body = stream.read(length)
            where = f'{info.path}: corrupt chunk {number} at offset {pos}'
            try:
                record = _parse_record(opcode, body)
                if isinstance(record, Chunk):
                    ref = _ChunkRef(pos, record.message_start_time, record.message_end_time,
                                    number, 0)
                    records = _chunk_records(record, where)
                    for inner in records:
                        take(inner, ref)
                    info.chunks.append(ref)
                    info.compressions.add(record.compression or 'none')
                    number += 1
                else:
                    take(record)
            except BagError as exc:
                problem = str(exc).split(': ', 1)[1]
                break
            except _PARSE_ERRORS as exc:
                problem = f'malformed record at offset {pos} ({_reason(exc)})'
                break
            pos += 9 + length
    info.channel_counts = counts
    if problem and has_footer:
        raise BagError(f'{info.path}: {problem}')
    if not has_footer or info.problem:
        info.recovered = True
        info.truncated_at = pos
        info.problem = problem or info.problem or 'no summary or footer (not closed cleanly)'
        if not counts:
            raise BagError(f'{info.path}: {info.problem}; no complete chunk, nothing to recover')


def _read_chunk_at(info: _McapFile, stream: Any, ref: _ChunkRef) -> list:
    where = f'{info.path}: corrupt chunk {ref.number} at offset {ref.offset}'
    try:
        stream.seek(ref.offset)
        head = stream.read(9)
        opcode, length = struct.unpack('<BQ', head)
        if opcode != Opcode.CHUNK:
            raise BagError(f'{where}: no chunk record there (opcode {opcode:#04x})')
        body = stream.read(length)
        if len(body) != length:
            raise BagError(f'{where}: chunk runs past the end of the file')
        chunk = _parse_record(opcode, body)
    except BagError:
        raise
    except _PARSE_ERRORS as exc:
        raise BagError(f'{where}: malformed chunk record ({_reason(exc)})') from None
    return _chunk_records(chunk, where)


class BagReader:
    """Read a bag directory or a bare MCAP file.

    :param path: A bag directory (with ``metadata.yaml``, or with ``<name>_0.mcap``) or a
        ``.mcap`` file.
    :raises BagError: If it does not exist or is not a readable bag (see the module doc).
    """

    def __init__(self, path: 'os.PathLike[str] | str') -> None:
        self.path = Path(path)
        self.metadata_yaml: Optional[dict] = None
        self.files = [_open_file(p) for p in self._find_files()]
        #: True if a file had no summary (the writer was killed) and was recovered by a scan.
        self.recovered = any(f.recovered for f in self.files)
        #: Messages in the recovered files (0 if nothing was recovered).
        self.recovered_messages = sum(f.message_count for f in self.files if f.recovered)
        #: One-line warnings, e.g. how a truncated file was recovered.
        self.warnings = [
            f'{f.path}: {f.problem}; recovered {f.message_count} messages in '
            f'{len(f.chunks)} complete chunks' for f in self.files if f.recovered]

    # ------------------------------------------------------------------ opening
    def _find_files(self) -> list[Path]:
        path = self.path
        if not path.exists():
            raise BagError(f'{path}: no such file or directory')
        if not path.is_dir():
            return [path]
        meta = path / METADATA_FILE
        if meta.is_file():
            self.metadata_yaml = self._load_metadata_yaml(meta)
            names = self.metadata_yaml.get('relative_file_paths') or []
            if not isinstance(names, list) or not names:
                raise BagError(f'{meta}: relative_file_paths is empty or not a list')
            files = []
            for name in names:
                file = path / str(name)
                if not file.is_file():
                    file = Path(str(name))  # v<4 bags list paths relative to the cwd
                if not file.is_file():
                    raise BagError(f'{meta}: lists {name}, which is not in {path}')
                files.append(file)
            return files
        split = sorted((int(m.group(1)), p) for p in path.glob('*.mcap')
                       if (m := _SPLIT_FILE.match(p.name)))
        if split:
            return [p for _, p in split]
        plain = sorted(path.glob('*.mcap'))
        if len(plain) == 1:
            return plain
        if not plain:
            raise BagError(f'{path}: no {METADATA_FILE} and no .mcap file in the directory')
        raise BagError(f'{path}: no {METADATA_FILE} and several .mcap files; open one of them')

    @staticmethod
    def _load_metadata_yaml(meta: Path) -> dict:
        try:
            data = yaml.safe_load(meta.read_text(encoding='utf-8'))
        except OSError as exc:
            raise BagError(f'{meta}: cannot read: {exc.strerror or exc}') from None
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise BagError(f'{meta}: not valid YAML ({_reason(exc)})') from None
        if not isinstance(data, dict) or not isinstance(
                data.get('rosbag2_bagfile_information'), dict):
            raise BagError(f'{meta}: no rosbag2_bagfile_information map')
        return data['rosbag2_bagfile_information']

    # ------------------------------------------------------------------ summary
    def topics(self) -> list[TopicInfo]:
        """Topics with their type, message count, offered QoS (v9 dicts) and type hash.

        From ``metadata.yaml`` when the bag has one and was closed cleanly, else from the MCAP
        channels (counts from the statistics, or from the scan of a recovered file).
        """
        if self.metadata_yaml is not None and not self.recovered:
            out = []
            for entry in self.metadata_yaml.get('topics_with_message_count') or []:
                meta = entry.get('topic_metadata') or {}
                out.append(TopicInfo(
                    str(meta.get('name', '')), str(meta.get('type', '')),
                    int(entry.get('message_count') or 0),
                    self._qos(meta.get('offered_qos_profiles'), meta.get('name')),
                    str(meta.get('type_description_hash') or '')))
            return out
        merged: dict[str, TopicInfo] = {}
        for info in self.files:
            for channel_id, channel in info.channels.items():
                count = info.channel_counts.get(channel_id, 0)
                known = merged.get(channel.topic)
                if known is not None:
                    merged[channel.topic] = known._replace(count=known.count + count)
                    continue
                merged[channel.topic] = TopicInfo(
                    channel.topic, self._schema_name(info, channel), count,
                    self._qos(channel.metadata.get('offered_qos_profiles'), channel.topic),
                    channel.metadata.get('topic_type_hash', ''))
        return list(merged.values())

    def _qos(self, value: Any, topic: Any) -> list:
        try:
            return qos_yaml.parse_profiles(value)
        except BagError as exc:
            raise BagError(f'{self.path}: topic {topic}: {exc}') from None

    @staticmethod
    def _schema_name(info: _McapFile, channel: Channel) -> str:
        schema = info.schemas.get(channel.schema_id)
        return schema.name if schema is not None else ''

    @property
    def message_count(self) -> int:
        """Messages in the bag (as readable: a recovered file counts what was recovered)."""
        return sum(f.message_count for f in self.files)

    @property
    def start_time(self) -> Optional[int]:
        """First log time (ns since the epoch), or None for an empty bag."""
        times = [f.start for f in self.files if f.start is not None]
        return min(times) if times else None

    @property
    def end_time(self) -> Optional[int]:
        """Last log time (ns since the epoch), or None for an empty bag."""
        times = [f.end for f in self.files if f.end is not None]
        return max(times) if times else None

    @property
    def size(self) -> int:
        """Bytes of all storage files."""
        return sum(f.size for f in self.files)

    @property
    def compression(self) -> str:
        """Chunk compression: ``'zstd'``, ``'none'``, several joined by ``','``, or ``''``."""
        found = set().union(*(f.compressions for f in self.files))
        return ','.join(sorted(found))

    def rosbag2_metadata(self) -> Optional[dict]:
        """The last ``rosbag2`` record (the bag's ``BagMetadata``), parsed, or None."""
        for info in reversed(self.files):
            record = info.metadata.get(ROSBAG2_RECORD)
            if record and 'serialized_metadata' in record:
                try:
                    data = yaml.safe_load(record['serialized_metadata'])
                except yaml.YAMLError:
                    return None
                return data if isinstance(data, dict) else None
        return None

    def custom_data(self) -> dict:
        """The run's custom data: the last ``ebf_identifier`` record (e.g. the scenario)."""
        for info in reversed(self.files):
            if CUSTOM_RECORD in info.metadata:
                return dict(info.metadata[CUSTOM_RECORD])
        if self.metadata_yaml is not None:
            return dict(self.metadata_yaml.get('custom_data') or {})
        return {}

    def definitions(self) -> dict[str, tuple[str, str]]:
        """The embedded schemas: type name -> ``(encoding, text)``."""
        out = {}
        for info in self.files:
            for schema in info.schemas.values():
                out.setdefault(schema.name, (schema.encoding, schema.data.decode('utf-8',
                                                                                   'replace')))
        return out

    def require_types(self, topics: Optional[Iterable[str]] = None) -> None:
        """Check that the types of some topics (default all) are installed here.

        What needs the types (decoding, replay) calls this; :mod:`ebf_identifier.bag.info` and
        :meth:`messages` do not.

        :param topics: Topic names; None for all.
        :raises BagError: Naming the first topic whose type is not installed.
        """
        wanted = None if topics is None else set(topics)
        for topic in self.topics():
            if wanted is not None and topic.name not in wanted:
                continue
            if not schema_mod.is_installed(topic.type):
                raise BagError(
                    f'{self.path}: topic {topic.name} has type {topic.type}, which is not '
                    f'installed here (searched {schema_mod._search_path_text()})')

    # ------------------------------------------------------------------ messages
    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
        """Messages in log-time order (file order among equal times), raw bytes.

        :param topics: Topic names to read; None for all.
        :raises BagError: On a corrupt chunk, naming the file, the chunk and its offset.
        """
        wanted = None if topics is None else set(topics)
        streams = [self._file_messages(info, wanted) for info in self.files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda m: m.log_time)

    def _file_messages(self, info: _McapFile, wanted: Optional[set]) -> Iterator[BagMessage]:
        channels = {}
        for channel_id, channel in info.channels.items():
            if wanted is None or channel.topic in wanted:
                channels[channel_id] = (channel.topic, self._schema_name(info, channel))
        pending: list = []
        seq = 0

        def push(message: Message) -> None:
            nonlocal seq
            topic = channels.get(message.channel_id)
            if topic is not None:
                heapq.heappush(pending, (message.log_time, seq, BagMessage(
                    topic[0], topic[1], message.data, message.log_time, message.publish_time)))
                seq += 1

        for message in info.loose:
            push(message)
        if not info.chunks:
            while pending:
                yield heapq.heappop(pending)[2]
            return
        try:
            stream = open(info.path, 'rb')
        except OSError as exc:
            raise BagError(f'{info.path}: cannot read: {exc.strerror or exc}') from None
        with stream:
            for ref in sorted(info.chunks, key=lambda c: (c.start, c.offset)):
                while pending and pending[0][0] < ref.start:
                    yield heapq.heappop(pending)[2]
                for record in _read_chunk_at(info, stream, ref):
                    if isinstance(record, Message):
                        push(record)
        while pending:
            yield heapq.heappop(pending)[2]

    def verify(self) -> int:
        """Read every chunk (decompression and CRC); return the number of messages.

        :raises BagError: On the first corrupt chunk.
        """
        return sum(1 for _ in self.messages())
