"""Read bags written by :mod:`ebf_identifier.io.bag.writer` or by rosbag2 (MCAP), without rclpy.

:class:`BagReader` opens a bag directory (its ``metadata.yaml`` if present, else the
``<name>_<N>.mcap`` files in it) or a bare ``.mcap`` file. A file with a valid summary is read
through its chunk index; a file without one (the writer was killed) is scanned record by record
and *recovered* up to its last complete chunk: :attr:`BagReader.recovered` is then True and
:attr:`BagReader.recovered_messages` tells how many messages it holds
(:mod:`ebf_identifier.io.bag.mcap_file`).

A bag is untrusted input. Only regular files inside the bag folder are read
(:mod:`ebf_identifier.io.bag.files`), every entry of ``metadata.yaml`` is type-checked before use
(:mod:`ebf_identifier.io.bag.metadata`), and chunks are decompressed into bounded memory
(:mod:`ebf_identifier.io.bag.chunks`, ``max_chunk_size``).

Every problem is a :class:`ebf_identifier.io.bag.errors.BagError` with a one-line message that
names the file: empty file, not an MCAP file, truncated with nothing to recover, corrupt chunk
(CRC mismatch, decompression failure or a size over the limit, with its offset), a wrong-typed
metadata entry (with its key), a listed file outside the folder or not a regular file, a type
not installed (only where it is needed: :meth:`BagReader.require_types`). The
mcap/zstd/struct/OS exceptions never escape.
"""

from collections import namedtuple
import heapq
import os
from pathlib import Path
import re
from typing import Any
from typing import Iterable
from typing import Iterator
from typing import Optional

from mcap.records import Channel
from mcap.records import Message

from ebf_identifier.io.ament import search_path_text
from ebf_identifier.io.bag import qos_yaml
from ebf_identifier.io.bag import schema as schema_mod
from ebf_identifier.io.bag.chunks import DEFAULT_MAX_CHUNK_SIZE
from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.io.bag.files import inside
from ebf_identifier.io.bag.files import load_yaml
from ebf_identifier.io.bag.files import open_regular
from ebf_identifier.io.bag.files import read_yaml_file
from ebf_identifier.io.bag.mcap_file import McapFile
from ebf_identifier.io.bag.mcap_file import open_mcap
from ebf_identifier.io.bag.metadata import check_bag_information
from ebf_identifier.io.bag.metadata import check_serialized_metadata
from ebf_identifier.io.bag.writer import CUSTOM_RECORD
from ebf_identifier.io.bag.writer import METADATA_FILE
from ebf_identifier.io.bag.writer import ROSBAG2_RECORD

#: One message of a bag: raw CDR bytes and its two times (ns since the epoch).
BagMessage = namedtuple('BagMessage', 'topic type_name data log_time publish_time')

#: One topic of a bag.
TopicInfo = namedtuple('TopicInfo', 'name type count offered_qos type_hash')

_SPLIT_FILE = re.compile(r'^.+_(\d+)\.mcap$')


class BagReader:
    """Read a bag directory or a bare MCAP file.

    :param path: A bag directory (with ``metadata.yaml``, or with ``<name>_0.mcap``) or a
        ``.mcap`` file.
    :param max_chunk_size: Largest uncompressed chunk to decompress (bytes); a bigger one is
        refused as corrupt.
    :raises BagError: If it does not exist or is not a readable bag (see the module doc).
    """

    def __init__(self, path: 'os.PathLike[str] | str', *,
                 max_chunk_size: int = DEFAULT_MAX_CHUNK_SIZE) -> None:
        self.path = Path(path)
        self.max_chunk_size = int(max_chunk_size)
        self.metadata_yaml: Optional[dict] = None
        self.files = [open_mcap(p, self.max_chunk_size) for p in self._find_files()]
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
        if meta.exists() or meta.is_symlink():
            self.metadata_yaml = check_bag_information(read_yaml_file(meta), str(meta))
            names = self.metadata_yaml.get('relative_file_paths') or []
            if not names:
                raise BagError(f'{meta}: relative_file_paths is empty')
            files = []
            for i, name in enumerate(names):
                where = f'{meta}: relative_file_paths[{i}]'
                # v<4 bags list "<bag>/<file>", relative to the bag's parent
                parts = Path(name).parts
                if len(parts) > 1 and parts[0] == path.name and not (path / name).exists():
                    name = str(Path(*parts[1:]))
                file = inside(path, name, where)
                if not file.exists():
                    raise BagError(f'{where}: {name!r} is not in {path}')
                files.append(file)
            return files
        found = [inside(path, p.name, str(p)) for p in path.glob('*.mcap')]
        split = sorted((int(m.group(1)), p) for p in found
                       if (m := _SPLIT_FILE.match(p.name)))
        if split:
            return [p for _, p in split]
        plain = sorted(found)
        if len(plain) == 1:
            return plain
        if not plain:
            raise BagError(f'{path}: no {METADATA_FILE} and no .mcap file in the directory')
        raise BagError(f'{path}: no {METADATA_FILE} and several .mcap files; open one of them')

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
                out.append(TopicInfo(  # types checked by check_bag_information
                    meta.get('name') or '', meta.get('type') or '',
                    entry.get('message_count') or 0,
                    self._qos(meta.get('offered_qos_profiles'), meta.get('name')),
                    meta.get('type_description_hash') or ''))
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
    def _schema_name(info: McapFile, channel: Channel) -> str:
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
                where = f'{info.path}: {ROSBAG2_RECORD} metadata record'
                try:
                    data = load_yaml(record['serialized_metadata'], where)
                except BagError:
                    return None  # unreadable: info falls back to the MCAP summary
                return check_serialized_metadata(data, where) if isinstance(data, dict) \
                    else None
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

        What needs the types (decoding, replay) calls this; :mod:`ebf_identifier.io.bag.info` and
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
                    f'installed here (searched {search_path_text()})')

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

    def _file_messages(self, info: McapFile, wanted: Optional[set]) -> Iterator[BagMessage]:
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
        stream, _ = open_regular(info.path)
        with stream:
            for ref in sorted(info.chunks, key=lambda c: (c.start, c.offset)):
                while pending and pending[0][0] < ref.start:
                    yield heapq.heappop(pending)[2]
                for record in info.read_chunk(stream, ref):
                    if isinstance(record, Message):
                        push(record)
        while pending:
            yield heapq.heappop(pending)[2]

    def verify(self) -> int:
        """Read every chunk (decompression and CRC); return the number of messages.

        :raises BagError: On the first corrupt chunk.
        """
        return sum(1 for _ in self.messages())
