"""MCAP records and chunks, parsed with every length and size checked before it is trusted.

A chunk is decompressed only if its ``uncompressed_size`` is within a limit
(:data:`DEFAULT_MAX_CHUNK_SIZE`, the readers' ``max_chunk_size``), and into a bounded output: a
small chunk that claims, or turns out, to expand beyond its header's size is refused before the
memory is spent (a 49 KB zstd chunk of 1.5 GiB is read as at most ``size + 1`` bytes). Then the
CRC is checked and the records inside are parsed. Errors are
:class:`ebf_identifier.io.bag.errors.BagError` naming the chunk (``where``).
"""

from io import BytesIO
import struct
from typing import Any
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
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
import zstandard

from ebf_identifier.io.bag.errors import BagError

try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover - optional: rosbag2 writes zstd or nothing
    lz4_frame = None

#: Largest uncompressed chunk (bytes) a reader accepts by default. rosbag2's presets write
#: chunks of 768 KiB to 4 MiB; 256 MiB leaves room for big messages and bounds the memory a
#: crafted chunk can cost.
DEFAULT_MAX_CHUNK_SIZE = 256 * 1024 * 1024

#: Opcode and length that start every record.
RECORD_HEAD = struct.Struct('<BQ')

#: Errors a damaged record can raise while being parsed.
PARSE_ERRORS = (McapError, struct.error, EOFError, UnicodeDecodeError, ValueError,
                IndexError, KeyError, OverflowError, MemoryError, zstandard.ZstdError)

_READERS = {
    Opcode.SCHEMA: Schema.read, Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read,
    Opcode.METADATA: Metadata.read, Opcode.HEADER: Header.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read, Opcode.STATISTICS: Statistics.read,
    Opcode.METADATA_INDEX: MetadataIndex.read,
}

_READ_BLOCK = 1024 * 1024


def reason(exc: BaseException) -> str:
    """One line for an exception: ``'Type: first line of its message'``."""
    text = str(exc).strip().splitlines()
    return f'{type(exc).__name__}: {text[0]}' if text else type(exc).__name__


def parse_record(opcode: int, body: bytes) -> Any:
    """Parse one record body; None for a record type the readers do not use."""
    if opcode == Opcode.MESSAGE:
        return Message.read(ReadDataStream(BytesIO(body)), len(body))
    read = _READERS.get(opcode)
    return None if read is None else read(ReadDataStream(BytesIO(body)))


def parse_records(data: bytes) -> list:
    """Parse a run of records (a chunk's content, a summary section).

    :raises ValueError: If a record's length runs past the end of ``data``.
    """
    out = []
    pos = 0
    while pos < len(data):
        opcode, length = RECORD_HEAD.unpack_from(data, pos)
        pos += RECORD_HEAD.size
        if length > len(data) - pos:
            raise ValueError(f'record of {length} bytes runs past the end')
        record = parse_record(opcode, data[pos:pos + length])
        pos += length
        if record is not None:
            out.append(record)
    return out


def _read_bounded(stream: Any, size: int) -> bytes:
    """Read at most ``size + 1`` bytes: enough to tell "exactly size" from "more"."""
    parts = []
    got = 0
    while got <= size:
        block = stream.read(min(size + 1 - got, _READ_BLOCK))
        if not block:
            break
        parts.append(block)
        got += len(block)
    return b''.join(parts)


def decompress(chunk: Chunk, where: str, max_size: int = DEFAULT_MAX_CHUNK_SIZE) -> bytes:
    """The uncompressed records of a chunk, never more than ``min(uncompressed_size, max_size)``.

    :param chunk: The chunk record.
    :param where: What to name in errors (file, chunk number and offset).
    :param max_size: Largest ``uncompressed_size`` accepted (bytes).
    :raises BagError: If the size is over the limit, the compression unknown or not installed,
        the data damaged, or it does not decompress to exactly ``uncompressed_size`` bytes.
    """
    size = chunk.uncompressed_size
    if size > max_size:
        raise BagError(f'{where}: uncompressed size {size} bytes is over the limit of '
                       f'{max_size} (max_chunk_size); refusing to decompress it')
    try:
        if chunk.compression == '':
            data = bytes(chunk.data)
        elif chunk.compression == 'zstd':
            with zstandard.ZstdDecompressor().stream_reader(chunk.data) as stream:
                data = _read_bounded(stream, size)
        elif chunk.compression == 'lz4':
            if lz4_frame is None:
                raise BagError(f'{where}: lz4-compressed, and the lz4 module is not installed')
            data = lz4_frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=size + 1)
        else:
            raise BagError(f'{where}: unknown compression {chunk.compression[:40]!r}')
    except BagError:
        raise
    except Exception as exc:  # zstd/lz4 raise their own types on damaged input
        raise BagError(f'{where}: decompression failed ({reason(exc)})') from None
    if len(data) != size:
        got = f'more than {size}' if len(data) > size else str(len(data))
        raise BagError(f'{where}: decompresses to {got} bytes, its header says {size}')
    return data


def chunk_records(chunk: Chunk, where: str, max_size: int = DEFAULT_MAX_CHUNK_SIZE) -> list:
    """Decompress (bounded), CRC-check and parse the records of a chunk.

    :raises BagError: As :func:`decompress`, on a CRC mismatch, or on a malformed record.
    """
    data = decompress(chunk, where, max_size)
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise BagError(f'{where}: CRC mismatch (stored {chunk.uncompressed_crc:#010x}, '
                       f'computed {zlib.crc32(data):#010x})')
    try:
        return parse_records(data)
    except PARSE_ERRORS as exc:
        raise BagError(f'{where}: malformed record inside ({reason(exc)})') from None


def read_chunk(stream: Any, offset: int, length: int, where: str, *,
               uncompressed_size: int = -1, max_size: int = DEFAULT_MAX_CHUNK_SIZE) -> list:
    """Read, check and parse the chunk record at ``offset`` of an open file.

    :param stream: The binary file.
    :param offset: Where the record starts (validated against the file size by the caller).
    :param length: Its full length, opcode and length field included.
    :param where: What to name in errors.
    :param uncompressed_size: What the chunk index says, or -1; the chunk's header must agree.
    :param max_size: As for :func:`decompress`.
    :raises BagError: On anything that is not the chunk the index promised.
    """
    try:
        stream.seek(offset)
        data = stream.read(length)
        if len(data) != length or length < RECORD_HEAD.size:
            raise BagError(f'{where}: chunk runs past the end of the file')
        opcode, body_length = RECORD_HEAD.unpack_from(data)
        if opcode != Opcode.CHUNK:
            raise BagError(f'{where}: no chunk record there (opcode {opcode:#04x})')
        if body_length != length - RECORD_HEAD.size:
            raise BagError(f'{where}: the chunk record is {body_length} bytes long, its index '
                           f'says {length - RECORD_HEAD.size}')
        chunk = parse_record(opcode, data[RECORD_HEAD.size:])
    except BagError:
        raise
    except OSError as exc:
        raise BagError(f'{where}: cannot read: {exc.strerror or exc}') from None
    except PARSE_ERRORS as exc:
        raise BagError(f'{where}: malformed chunk record ({reason(exc)})') from None
    if uncompressed_size >= 0 and chunk.uncompressed_size != uncompressed_size:
        raise BagError(f'{where}: the chunk says {chunk.uncompressed_size} bytes uncompressed, '
                       f'its index says {uncompressed_size}')
    return chunk_records(chunk, where, max_size)
