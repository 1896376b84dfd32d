"""One MCAP file of a bag: its summary (checked) or a record-by-record scan (recovery).

:func:`open_mcap` reads the footer and the summary section itself, and trusts none of their
numbers: the summary must lie between the header and the footer and match its CRC, every chunk
index and metadata index must point inside the data section. A summary that fails a check is
set aside and the file is scanned instead (as a file without one, from a killed writer, is),
keeping everything before the first bad record. No offset or length from the file reaches
``seek`` or ``read`` before it is compared with the file's size, so a flipped bit gives a
:class:`ebf_identifier.io.bag.errors.BagError`, never an ``OSError`` (a seek past the file
system's limit is ``EINVAL``) or an allocation of the length it claims.
"""

from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
import struct
from typing import Any
from typing import Optional
import zlib

from mcap.opcode import Opcode
from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import ChunkIndex
from mcap.records import Header
from mcap.records import Message
from mcap.records import Metadata
from mcap.records import MetadataIndex
from mcap.records import Schema
from mcap.records import Statistics

from ebf_identifier.io.bag.chunks import DEFAULT_MAX_CHUNK_SIZE
from ebf_identifier.io.bag.chunks import PARSE_ERRORS
from ebf_identifier.io.bag.chunks import RECORD_HEAD
from ebf_identifier.io.bag.chunks import chunk_records
from ebf_identifier.io.bag.chunks import parse_record
from ebf_identifier.io.bag.chunks import parse_records
from ebf_identifier.io.bag.chunks import read_chunk
from ebf_identifier.io.bag.chunks import reason
from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.io.bag.files import open_regular

MAGIC = b'\x89MCAP0\r\n'

#: Footer record: opcode, length 20, summary_start, summary_offset_start, summary_crc.
_FOOTER = struct.Struct('<BQQQI')

#: Smallest file with a footer: magic, header record, footer record, magic.
_MIN_CLOSED = 2 * len(MAGIC) + RECORD_HEAD.size + _FOOTER.size


class SummaryUnusable(Exception):
    """The summary section fails a check: scan the file instead."""


@dataclass
class ChunkRef:
    """Where one chunk is: offset and full record length, its time range and sizes."""

    offset: int
    length: int
    start: int
    end: int
    number: int
    messages: int = -1  # -1: not counted (indexed files)
    uncompressed_size: int = -1  # from the chunk index; -1: not known (scanned files)


@dataclass
class McapFile:
    """What one MCAP file holds, from its summary or from a scan."""

    path: Path
    size: int
    max_chunk_size: int = DEFAULT_MAX_CHUNK_SIZE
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

    def read_chunk(self, stream: Any, ref: ChunkRef) -> list:
        """The records of one chunk of this file (``stream`` open on it)."""
        return read_chunk(stream, ref.offset, ref.length,
                          f'{self.path}: corrupt chunk {ref.number} at offset {ref.offset}',
                          uncompressed_size=ref.uncompressed_size, max_size=self.max_chunk_size)


def open_mcap(path: Path, max_chunk_size: int = DEFAULT_MAX_CHUNK_SIZE) -> McapFile:
    """Open one MCAP file: its summary if it has a usable one, else a recovering scan.

    :param path: The file (must be a regular file).
    :param max_chunk_size: Largest uncompressed chunk accepted (bytes).
    :raises BagError: Empty, not MCAP, damaged with a footer, or nothing to recover.
    """
    stream, size = open_regular(path)
    with stream:
        if size == 0:
            raise BagError(f'{path}: empty file (0 bytes), not an MCAP bag')
        try:
            head = stream.read(len(MAGIC))
            stream.seek(max(size - len(MAGIC), 0))
            tail = stream.read(len(MAGIC))
        except OSError as exc:
            raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None
        if head != MAGIC:
            raise BagError(f'{path}: not an MCAP file (bad magic: it does not start with the '
                           'MCAP magic bytes)')
        info = McapFile(path=path, size=size, max_chunk_size=max_chunk_size)
        closed = size >= _MIN_CLOSED and tail == MAGIC
        if closed:
            try:
                if _read_summary(info, stream):
                    return info
            except (SummaryUnusable, OSError, *PARSE_ERRORS) as exc:
                info = McapFile(path=path, size=size, max_chunk_size=max_chunk_size)
                why = str(exc) if isinstance(exc, SummaryUnusable) else reason(exc)
                info.problem = f'summary unreadable ({why})'
        _scan(info, stream, has_footer=tail == MAGIC and size > 2 * len(MAGIC))
    return info


def _read_exact(stream: Any, offset: int, length: int) -> bytes:
    stream.seek(offset)
    data = stream.read(length)
    if len(data) != length:
        raise SummaryUnusable(f'{length} bytes at {offset} run past the end')
    return data


def _read_summary(info: McapFile, stream: Any) -> bool:
    """Fill ``info`` from the summary section; False if there is none to use.

    :raises SummaryUnusable: If a number in the footer or the summary does not fit the file.
    """
    footer_at = info.size - len(MAGIC) - _FOOTER.size
    opcode, length, start, offset_start, crc = _FOOTER.unpack(
        _read_exact(stream, footer_at, _FOOTER.size))
    if opcode != Opcode.FOOTER or length != _FOOTER.size - RECORD_HEAD.size:
        raise SummaryUnusable('no footer record before the closing magic')
    if start == 0:
        return False
    if not len(MAGIC) < start <= footer_at or not (offset_start == 0
                                                   or start <= offset_start <= footer_at):
        raise SummaryUnusable(f'summary offsets {start}, {offset_start} outside the file')
    if footer_at - start > info.max_chunk_size:
        raise SummaryUnusable(f'summary of {footer_at - start} bytes is over the limit')
    # The CRC covers the summary (and summary offset) sections and the footer up to its CRC.
    covered = _read_exact(stream, start, footer_at - start + _FOOTER.size - 4)
    if crc and zlib.crc32(covered) != crc:
        raise SummaryUnusable('summary CRC mismatch')
    records = parse_records(covered[:(offset_start or footer_at) - start])
    stats = next((r for r in records if isinstance(r, Statistics)), None)
    indexes = sorted((r for r in records if isinstance(r, ChunkIndex)),
                     key=lambda c: c.chunk_start_offset)
    if stats is None or (stats.message_count and not indexes):
        return False  # no statistics, or an unchunked file: scan it
    for index in indexes:
        _check_span(index.chunk_start_offset, index.chunk_length, start, 'chunk index')
    info.profile = _header_profile(stream, start)
    info.schemas = {r.id: r for r in records if isinstance(r, Schema)}
    info.channels = {r.id: r for r in records if isinstance(r, Channel)}
    info.channel_counts = dict(stats.channel_message_counts)
    if stats.message_count:
        info.start, info.end = stats.message_start_time, stats.message_end_time
    for number, index in enumerate(indexes):
        info.chunks.append(ChunkRef(index.chunk_start_offset, index.chunk_length,
                                    index.message_start_time, index.message_end_time, number,
                                    uncompressed_size=index.uncompressed_size))
        info.compressions.add(index.compression or 'none')
    for index in sorted((r for r in records if isinstance(r, MetadataIndex)),
                        key=lambda m: m.offset):
        _check_span(index.offset, index.length, start, 'metadata index')
        data = _read_exact(stream, index.offset, index.length)
        opcode, length = RECORD_HEAD.unpack_from(data)
        if opcode != Opcode.METADATA or length != index.length - RECORD_HEAD.size:
            raise SummaryUnusable(f'no metadata record at offset {index.offset}')
        record = parse_record(opcode, data[RECORD_HEAD.size:])
        info.metadata[record.name] = dict(record.metadata)
    return True


def _check_span(offset: int, length: int, data_end: int, what: str) -> None:
    if not (len(MAGIC) <= offset and RECORD_HEAD.size <= length <= data_end - offset):
        raise SummaryUnusable(f'{what} points outside the data section ({offset}, {length})')


def _header_profile(stream: Any, data_end: int) -> str:
    head = _read_exact(stream, len(MAGIC), RECORD_HEAD.size)
    opcode, length = RECORD_HEAD.unpack(head)
    if opcode != Opcode.HEADER or length > data_end - len(MAGIC) - RECORD_HEAD.size:
        raise SummaryUnusable('no header record after the magic')
    return parse_record(opcode, _read_exact(stream, len(MAGIC) + RECORD_HEAD.size,
                                            length)).profile


def _scan(info: McapFile, stream: Any, has_footer: bool) -> None:
    """Read a file record by record, keeping everything before the first bad record."""
    counts: dict[int, int] = {}
    number = 0

    def take(record: Any, chunk: Optional[ChunkRef] = None) -> None:
        if isinstance(record, Schema):
            info.schemas[record.id] = record
        elif isinstance(record, Channel):
            info.channels[record.id] = record
        elif isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            info.start = record.log_time if info.start is None else min(info.start,
                                                                        record.log_time)
            info.end = record.log_time if info.end is None else max(info.end, record.log_time)
            if chunk is None:
                info.loose.append(record)
            else:
                chunk.messages += 1
        elif isinstance(record, Metadata):
            info.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Header):
            info.profile = record.profile

    pos = len(MAGIC)
    problem = ''
    while True:
        try:
            stream.seek(pos)
            head = stream.read(RECORD_HEAD.size)
        except OSError as exc:
            problem = f'cannot read at byte {pos}: {exc.strerror or exc}'
            break
        if len(head) < RECORD_HEAD.size:
            problem = f'truncated at byte {pos} (no footer)'
            break
        opcode, length = RECORD_HEAD.unpack(head)
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            break
        if length > info.size - pos - RECORD_HEAD.size:
            problem = f'truncated at byte {info.size} inside a record starting at {pos}'
            break
        if length > info.max_chunk_size:
            problem = (f'record of {length} bytes at offset {pos} is over the limit of '
                       f'{info.max_chunk_size} (max_chunk_size)')
            break
        body = stream.read(length)
        where = f'{info.path}: corrupt chunk {number} at offset {pos}'
        try:
            record = parse_record(opcode, body)
            if isinstance(record, Chunk):
                ref = ChunkRef(pos, RECORD_HEAD.size + length, record.message_start_time,
                               record.message_end_time, number, 0)
                for inner in chunk_records(record, where, info.max_chunk_size):
                    take(inner, ref)
                info.chunks.append(ref)
                info.compressions.add(record.compression or 'none')
                number += 1
            else:
                take(record)
        except BagError as exc:
            problem = str(exc).split(': ', 1)[1]
            break
        except PARSE_ERRORS as exc:
            problem = f'malformed record at offset {pos} ({reason(exc)})'
            break
        pos += RECORD_HEAD.size + length
    info.channel_counts = counts
    if problem and has_footer:
        raise BagError(f'{info.path}: {problem}')
    if not has_footer or info.problem:
        info.recovered = True
        info.truncated_at = pos
        info.problem = problem or info.problem or 'no summary or footer (not closed cleanly)'
        if not counts:
            raise BagError(f'{info.path}: {info.problem}; no complete chunk, nothing to recover')
