"""Reading bags recorded elsewhere: any rosbag2 MCAP bag, decoded with its own schemas.

A bag from another machine holds types that may not be installed here. The MCAP files of a
rosbag2 bag carry every channel's message definition (``ros2msg`` schemas), so
``mcap_ros2.decoder`` -- the mcap project's own ROS 2 decoder -- decodes them into plain
objects with the fields as attributes, with no generated classes. Chunks compressed with
zstd or lz4 and uncompressed files are read alike (by ``mcap``); a bag folder with several
``.mcap`` files (a split recording) is read file by file, in the order of
``metadata.yaml`` (else of the names).

:func:`schema_fields` reads the field types of every type in a schema (the top-level one
and its ``MSG:`` dependencies) in rosidl's spelling, for
:func:`~ebf_identifier.core.mapping.check_path`. ROS-free: ``mcap`` and ``mcap_ros2`` only.
"""

from dataclasses import dataclass
from pathlib import Path
import re

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import yaml

from ebf_identifier.io.bag.errors import BagError

__all__ = ['ForeignBag', 'ForeignTopic', 'schema_fields']

_SEPARATOR = re.compile(r'^={3,}\s*$', flags=re.MULTILINE)
_MSG_LINE = re.compile(r'^MSG:\s+(\S+)\s*$', flags=re.MULTILINE)
_ARRAY = re.compile(r'^(.+?)\[(<=)?(\d*)\]$')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring'))
#: rosidl's names of the .msg primitives (get_fields_and_field_types spells them so)
_ROSIDL = {'float64': 'double', 'float32': 'float', 'bool': 'boolean', 'byte': 'octet',
           'char': 'uint8'}


def _field_type(raw: str, package: str) -> str:
    """A .msg field type in rosidl's spelling: ``float64[]`` -> ``sequence<double>``."""
    array = _ARRAY.match(raw)
    base = array.group(1) if array else raw
    base = re.sub(r'<=\d+$', '', base)                   # bounded string<=N
    if base in _PRIMITIVES:
        base = _ROSIDL.get(base, base)
    elif base == 'Header':
        base = 'std_msgs/Header'
    elif '/' not in base:
        base = f'{package}/{base}'
    if not array:
        return base
    if array.group(3) and not array.group(2):
        return f'{base}[{array.group(3)}]'
    return f'sequence<{base}>'


def schema_fields(name: str, text: str) -> dict[str, dict[str, str]]:
    """``{'pkg/msg/Type': {field: rosidl type}}`` of every type defined in a ros2msg schema."""
    out = {}
    for i, part in enumerate(_SEPARATOR.split(text)):
        match = _MSG_LINE.search(part)
        if i and not match:
            continue
        kind = match.group(1) if match else name
        pkg, *_, short = kind.split('/')
        fields = {}
        for line in part.splitlines():
            line = line.split('#', 1)[0].strip()
            if not line or line.startswith('MSG:'):
                continue
            words = line.split()
            if len(words) < 2 or '=' in words[1] or (len(words) > 2 and words[2] == '='):
                continue                                  # a constant, not a field
            fields[words[1]] = _field_type(words[0], pkg)
        out[f'{pkg}/msg/{short}'] = fields
    return out


@dataclass(frozen=True)
class ForeignTopic:
    """A topic of a foreign bag: its type and message count (over every file)."""

    name: str
    type: str
    count: int


class ForeignBag:
    """A rosbag2 MCAP bag (a folder or one ``.mcap`` file) of any types.

    :raises BagError: no such bag, no ``.mcap`` file, or a file that is not MCAP (one line).
    """

    def __init__(self, path):
        self.path = Path(path)
        if self.path.is_file():
            self.files = [self.path]
        elif self.path.is_dir():
            self.files = self._files()
        else:
            raise BagError(f'{self.path}: no such bag (a rosbag2 folder or an .mcap file)')
        if not self.files:
            raise BagError(f'{self.path}: no .mcap file in the bag folder')
        self.topics: dict[str, ForeignTopic] = {}
        self.fields: dict[str, dict] = {}
        for f in self.files:
            try:
                with open(f, 'rb') as stream:
                    summary = make_reader(stream).get_summary()
            except (McapError, OSError, ValueError) as exc:
                raise BagError(f'{f}: not a readable MCAP file ({exc})') from None
            if summary is None:
                raise BagError(f'{f}: the MCAP file has no summary (not closed?)')
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, channel in summary.channels.items():
                schema = summary.schemas.get(channel.schema_id)
                kind = schema.name if schema else ''
                if schema is not None and schema.encoding == 'ros2msg':
                    self.fields.update(schema_fields(kind, schema.data.decode('utf-8')))
                old = self.topics.get(channel.topic)
                self.topics[channel.topic] = ForeignTopic(
                    channel.topic, kind, (old.count if old else 0) + counts.get(cid, 0))

    def _files(self) -> list[Path]:
        meta = self.path / 'metadata.yaml'
        if meta.is_file():
            try:
                info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
                files = [self.path / p for p in info.get('relative_file_paths', [])]
                if files and all(f.is_file() for f in files):
                    return files
            except (yaml.YAMLError, KeyError, TypeError, OSError):
                pass
        return sorted(self.path.glob('*.mcap'))

    def fields_of(self, type_name: str) -> dict:
        """The fields of a type as the bag's schemas define it (for core check_path).

        :raises LookupError: no schema of the bag defines it.
        """
        try:
            return self.fields[type_name]
        except KeyError:
            raise LookupError(type_name) from None

    def messages(self, topics):
        """``(topic, decoded message, log_time_ns)`` of ``topics``, file by file, by log time."""
        for f in self.files:
            with open(f, 'rb') as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                for _, channel, message, decoded in reader.iter_decoded_messages(
                        topics=list(topics), log_time_order=True):
                    yield channel.topic, decoded, message.log_time
