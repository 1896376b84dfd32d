"""Crafted bags: each ends in one line naming the problem, never a traceback, a hang or a blow-up.

The corpus is generated here, from a small valid bag, case by case; tests/data/hostile/bags/
README.md lists every case and the one-line error it must produce. The type-resolution cases
(a bag folder holding a Python package named like a topic's type) are here too: resolving a
type from inside such a folder must not import it.
"""

import json
import os
from pathlib import Path
import re
import resource
import struct
import subprocess
import sys
import textwrap

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import DataEnd
from mcap.records import Footer
from mcap.records import Header
from mcap.records import Message
from mcap.records import Schema
import pytest
import yaml
import zstandard

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io.bag import BagError
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.io.bag import format_info

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000
STRING = 'std_msgs/msg/String'
MAGIC = b'\x89MCAP0\r\n'
SECRET = b'TOPSECRET-CONTENT-OF-ANOTHER-FILE\n'

#: The decompression bomb: a chunk of this many bytes (1.5 GiB) that compresses to ~49 KB.
BOMB_SIZE = 3 * 2**29
#: Peak memory the reader may reach on it (KiB): far below the chunk, above Python's own.
BOMB_RSS_LIMIT_KIB = 300 * 1024
#: Address space given to the measured child, so a failing reader cannot take the machine
#: (and 120 s of CPU time: the timeouts nest inside pytest's, so no child is left behind).
CHILD_ADDRESS_SPACE = 2 * 2**30


# ---------------------------------------------------------------------------- helpers
def _string_cdr(text: str) -> bytes:
    """A std_msgs/String in little-endian CDR (encapsulation header, length, text, NUL)."""
    data = text.encode() + b'\0'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(data)) + data


def _good_bag(path: Path, custom: bool = True, count: int = 12) -> Path:
    with BagWriter(path, chunk_size=200, flush_period=1e9,
                   custom_data={'scenario_name': 'spring'} if custom else None) as bag:
        bag.add_topic('/s', STRING, [])
        for i in range(count):
            bag.write('/s', _string_cdr(f'message {i}'), T0 + i, T0 + i)
    return path


def _edit_metadata(bag: Path, edit) -> Path:
    meta = bag / 'metadata.yaml'
    data = yaml.safe_load(meta.read_text())
    edit(data['rosbag2_bagfile_information'])
    meta.write_text(yaml.safe_dump(data))
    return bag


def _record(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _mcap_file(path: Path, records: list) -> Path:
    """A closed MCAP file without a summary (read by a scan): header, schema, the records."""
    path.write_bytes(b''.join([
        MAGIC, _record(Header(profile='ros2', library='hostile')),
        _record(Schema(id=1, name=STRING, encoding='ros2msg', data=b'string data')),
        *map(_record, records), _record(DataEnd(data_section_crc=0)),
        _record(Footer(summary_start=0, summary_offset_start=0, summary_crc=0)), MAGIC]))
    return path


def _env() -> dict:
    """The environment with this checkout first on PYTHONPATH (for a child in another cwd)."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))


def _cli(*args, cwd=None, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd, env=_env(),
                          preexec_fn=_limit_child)


def _limit_child() -> None:
    """A reader that fails a case must not take the machine: 2 GiB, 120 s of CPU."""
    resource.setrlimit(resource.RLIMIT_AS, (CHILD_ADDRESS_SPACE, CHILD_ADDRESS_SPACE))
    resource.setrlimit(resource.RLIMIT_CPU, (120, 120))


def _one_line_error(result: subprocess.CompletedProcess, command: str) -> str:
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert 'Traceback' not in result.stderr + result.stdout, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f'ebf_identifier {command}: error: '), lines[0]
    return lines[0]


def _read_all(path: Path) -> str:
    reader = BagReader(path)
    reader.verify()
    return format_info(reader)


# ---------------------------------------------------------------------------- metadata.yaml
def _first_topic(info):
    return info['topics_with_message_count'][0]


METADATA_CASES = {
    'topics-a-map': (lambda i: i.update(topics_with_message_count={'a': 1}),
                     r'rosbag2_bagfile_information\.topics_with_message_count: expected a '
                     r'list, got dict'),
    'count-a-string': (lambda i: _first_topic(i).update(message_count='many'),
                       r'topics_with_message_count\[0\]\.message_count: expected a '
                       r'non-negative integer, got str'),
    'topic-metadata-a-list': (lambda i: _first_topic(i).update(topic_metadata=[1]),
                              r'topics_with_message_count\[0\]\.topic_metadata: expected a '
                              r'map, got list'),
    'custom-data-a-list': (lambda i: i.update(custom_data=[1, 2]),
                           r'rosbag2_bagfile_information\.custom_data: expected a map of '
                           r'strings, got list'),
}


@pytest.mark.parametrize('case', list(METADATA_CASES))
def test_wrong_typed_metadata_entry_is_a_bag_error_naming_the_key(case, tmp_path):
    edit, match = METADATA_CASES[case]
    bag = _edit_metadata(_good_bag(tmp_path / 'bag', custom=False), edit)
    with pytest.raises(BagError, match=r'bag/metadata\.yaml: ' + '.*' + match) as err:
        _read_all(bag)
        BagReader(bag).custom_data()
    assert '\n' not in str(err.value)


def test_wrong_typed_metadata_on_the_command_line_is_one_line(tmp_path):
    bag = _edit_metadata(_good_bag(tmp_path / 'bag'),
                         lambda i: _first_topic(i).update(message_count='many'))
    line = _one_line_error(_cli('info', bag), 'info')
    assert 'message_count: expected a non-negative integer, got str' in line


BILLION_LAUGHS = textwrap.dedent('''\
    rosbag2_bagfile_information:
      version: 9
      l0: &l0 [x, x, x, x, x, x, x, x, x, x]
      l1: &l1 [*l0, *l0, *l0, *l0, *l0, *l0, *l0, *l0, *l0, *l0]
      l2: &l2 [*l1, *l1, *l1, *l1, *l1, *l1, *l1, *l1, *l1, *l1]
      l3: &l3 [*l2, *l2, *l2, *l2, *l2, *l2, *l2, *l2, *l2, *l2]
      l4: &l4 [*l3, *l3, *l3, *l3, *l3, *l3, *l3, *l3, *l3, *l3]
      l5: &l5 [*l4, *l4, *l4, *l4, *l4, *l4, *l4, *l4, *l4, *l4]
      l6: &l6 [*l5, *l5, *l5, *l5, *l5, *l5, *l5, *l5, *l5, *l5]
      l7: &l7 [*l6, *l6, *l6, *l6, *l6, *l6, *l6, *l6, *l6, *l6]
      l8: &l8 [*l7, *l7, *l7, *l7, *l7, *l7, *l7, *l7, *l7, *l7]
      relative_file_paths: [*l8]
    ''')


def test_alias_bomb_in_metadata_yaml_is_refused_at_once(tmp_path):
    bag = _good_bag(tmp_path / 'bag')
    (bag / 'metadata.yaml').write_text(BILLION_LAUGHS)
    line = _one_line_error(_cli('info', bag, timeout=120), 'info')
    assert 'metadata.yaml: not valid YAML (YAML anchors and aliases are not allowed' in line


# ---------------------------------------------------------------------------- listed files
def _secret(tmp_path: Path) -> Path:
    path = tmp_path / 'secret.mcap'
    path.write_bytes(SECRET)
    return path


def _listing(name):
    return lambda i: i.update(relative_file_paths=[name])


@pytest.mark.parametrize('how', ['dotdot', 'absolute', 'symlink', 'symlink-no-metadata'])
def test_listed_files_stay_inside_the_bag_folder(how, tmp_path):
    secret = _secret(tmp_path)
    bag = _good_bag(tmp_path / 'bag')
    if how == 'dotdot':
        _edit_metadata(bag, _listing('../secret.mcap'))
        match = r"relative_file_paths\[0\]: '\.\./secret\.mcap' is not a plain name inside"
    elif how == 'absolute':
        _edit_metadata(bag, _listing(str(secret)))
        # the quoted path is cut short when long (a worker's tmp_path can make it so)
        match = r"relative_file_paths\[0\]: '/.* is not a plain name inside"
    else:
        (bag / 'bag_0.mcap').unlink()
        (bag / 'bag_0.mcap').symlink_to(secret)
        if how == 'symlink-no-metadata':
            (bag / 'metadata.yaml').unlink()
        match = r"'bag_0\.mcap' leads outside the bag folder"
    with pytest.raises(BagError, match=match) as err:
        _read_all(bag)
    assert 'TOPSECRET' not in str(err.value) and '\n' not in str(err.value)


# ---------------------------------------------------------------------------- not regular files
@pytest.mark.parametrize('how', ['fifo-bare', 'fifo-in-folder', 'fifo-metadata', 'directory'])
def test_non_regular_files_are_refused_without_blocking(how, tmp_path):
    if how == 'fifo-bare':
        target = tmp_path / 'x.mcap'
        os.mkfifo(target)
        match = r'x\.mcap: a FIFO, not a regular file'
    elif how == 'fifo-in-folder':
        target = tmp_path / 'x'
        target.mkdir()
        os.mkfifo(target / 'x_0.mcap')
        match = r'x_0\.mcap: a FIFO, not a regular file'
    elif how == 'fifo-metadata':
        target = _good_bag(tmp_path / 'bag')
        (target / 'metadata.yaml').unlink()
        os.mkfifo(target / 'metadata.yaml')
        match = r'metadata\.yaml: a FIFO, not a regular file'
    else:
        target = tmp_path / 'x'
        (target / 'x_0.mcap').mkdir(parents=True)
        match = r'x_0\.mcap: a directory, not a regular file'
    # A reader that opened the FIFO would wait for a writer forever: the timeout fails it.
    line = _one_line_error(_cli('info', target, timeout=60), 'info')
    assert re.search(match, line), line


# ---------------------------------------------------------------------------- decompression
def _bomb_mcap(path: Path, stated_size: int) -> Path:
    """An MCAP file (no summary) whose one zstd chunk expands to :data:`BOMB_SIZE` bytes.

    The chunk header states ``stated_size`` as its uncompressed size; the zstd frame itself
    carries the real content size (so a decompressor that trusts the frame allocates it).
    """
    message = _record(Message(channel_id=1, sequence=0, log_time=T0, publish_time=T0,
                              data=_string_cdr('bomb')))
    compressor = zstandard.ZstdCompressor(level=1, write_content_size=True).compressobj(
        size=BOMB_SIZE)
    parts = [compressor.compress(message)]
    block = bytes(2**20)
    left = BOMB_SIZE - len(message)
    while left > 0:
        parts.append(compressor.compress(block[:min(left, len(block))]))
        left -= min(left, len(block))
    parts.append(compressor.flush())
    chunk = Chunk(compression='zstd', data=b''.join(parts), message_start_time=T0,
                  message_end_time=T0, uncompressed_crc=0, uncompressed_size=stated_size)
    channel = Channel(id=1, topic='/s', message_encoding='cdr', schema_id=1, metadata={})
    return _mcap_file(path, [channel, chunk])


MEASURE = textwrap.dedent('''\
    import json, resource, subprocess, sys
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[1]), int(sys.argv[1])))
        resource.setrlimit(resource.RLIMIT_CPU, (120, 120))
    out = subprocess.run(sys.argv[2:], capture_output=True, text=True, timeout=150,
                         preexec_fn=limit)
    print(json.dumps({'returncode': out.returncode, 'stdout': out.stdout, 'stderr': out.stderr,
                      'maxrss_kib': resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}))
''')


@pytest.mark.parametrize('stated', ['absurd', 'lying'])
def test_decompression_bomb_is_refused_in_bounded_memory(stated, tmp_path):
    """A 49 KB chunk of 1.5 GiB: refused for its size, or for expanding past its header."""
    size = BOMB_SIZE if stated == 'absurd' else 4096
    bomb = _bomb_mcap(tmp_path / 'bomb.mcap', size)
    assert bomb.stat().st_size < 100_000
    # measured in a fresh process: RUSAGE_CHILDREN then covers the reader alone
    run = subprocess.run([sys.executable, '-c', MEASURE, str(CHILD_ADDRESS_SPACE),
                          sys.executable, '-m', 'ebf_identifier', 'info', str(bomb)],
                         capture_output=True, text=True, timeout=200, env=_env(), check=True)
    result = json.loads(run.stdout)
    assert result['maxrss_kib'] < BOMB_RSS_LIMIT_KIB, result['maxrss_kib']
    line = _one_line_error(subprocess.CompletedProcess(
        [], result['returncode'], result['stdout'], result['stderr']), 'info')
    if stated == 'absurd':
        assert 'bomb.mcap: corrupt chunk 0 at offset ' in line, line
        assert f'uncompressed size {BOMB_SIZE} bytes is over the limit' in line, line
    else:
        assert 'decompresses to more than 4096 bytes, its header says 4096' in line, line


# ---------------------------------------------------------------------------- the chunk index
def _summary_records(data: bytes):
    """(opcode, body offset, body length) of every record in the summary section."""
    footer = len(data) - len(MAGIC) - 29
    start = struct.unpack_from('<Q', data, footer + 9)[0]
    pos = start
    while pos < footer:
        opcode, length = struct.unpack_from('<BQ', data, pos)
        yield opcode, pos + 9, length
        pos += 9 + length


def _patch_chunk_index(bag: Path, field_offset, value) -> list:
    """Overwrite one u64 of the first chunk index; zero the summary CRC (not checked then)."""
    file = bag / 'bag_0.mcap'
    data = bytearray(file.read_bytes())
    body, length = next((b, n) for op, b, n in _summary_records(data)
                        if op == Opcode.CHUNK_INDEX)
    offset = field_offset if field_offset >= 0 else length + field_offset
    old = struct.unpack_from('<Q', data, body + offset)[0]
    struct.pack_into('<Q', data, body + offset, value(old))
    struct.pack_into('<I', data, len(data) - len(MAGIC) - 4, 0)
    file.write_bytes(bytes(data))
    return old


def test_chunk_offset_past_the_file_is_never_seeked_to(tmp_path):
    """2**50 is past ext4's largest file: seeking there was ``OSError: [Errno 22]``."""
    bag = _good_bag(tmp_path / 'bag')
    expected = [m.data for m in BagReader(bag).messages()]
    _patch_chunk_index(bag, 16, lambda old: 2**50)  # chunk_start_offset
    reader = BagReader(bag)
    assert [m.data for m in reader.messages()] == expected
    assert reader.recovered
    assert 'summary unreadable (chunk index points outside the data section' \
        in reader.warnings[0]


def test_chunk_whose_header_disagrees_with_its_index_is_corrupt(tmp_path):
    bag = _good_bag(tmp_path / 'bag')
    old = _patch_chunk_index(bag, -8, lambda old: old + 1)  # uncompressed_size
    with pytest.raises(BagError, match=rf'bag_0\.mcap: corrupt chunk 0 at offset \d+: the '
                                       rf'chunk says {old} bytes uncompressed, its index says '
                                       rf'{old + 1}'):
        _read_all(bag)


# ---------------------------------------------------------------------------- channel QoS
def test_alias_bomb_in_a_channel_qos_string_is_refused(tmp_path):
    bomb = '\n'.join(line.strip() for line in BILLION_LAUGHS.splitlines()[2:-1])
    channel = Channel(id=1, topic='/s', message_encoding='cdr', schema_id=1,
                      metadata={'offered_qos_profiles': bomb + '\nprofiles: [*l8]',
                                'topic_type_hash': ''})
    message = Message(channel_id=1, sequence=0, log_time=T0, publish_time=T0,
                      data=_string_cdr('x'))
    path = _mcap_file(tmp_path / 'qos.mcap', [channel, message])
    line = _one_line_error(_cli('info', path, timeout=120), 'info')
    assert 'topic /s: offered_qos_profiles: not valid YAML (YAML anchors and aliases' in line


# ---------------------------------------------------------------------------- messages
@pytest.mark.parametrize('reader', ['history_from_bag', 'reidentify'])
def test_message_that_does_not_decode_is_a_bag_error_naming_topic_and_position(reader,
                                                                               tmp_path):
    """Valid CRC, undecodable CDR: a PlantSample whose first sequence claims 2**31 entries."""
    from ebf_identifier.io import topics
    from ebf_identifier.ros.history import history_from_bag
    from ebf_identifier.offline.replay import reidentify
    from ebf_identifier.io.scenario_file import load_scenario
    scenario = load_scenario('spring_stiffness_step')
    custom = {'scenario_name': scenario.name, 'scenario_yaml': scenario_yaml(scenario)}
    with BagWriter(tmp_path / 'bag', flush_period=1e9, custom_data=custom) as bag:
        bag.add_topic(topics.SAMPLE, 'ebf_identifier_msgs/msg/PlantSample', [])
        bag.add_topic(topics.ESTIMATE, 'ebf_identifier_msgs/msg/IdentifierEstimate', [])
        bag.write(topics.SAMPLE, b'\x00\x01\x00\x00\xff\xff\xff\x7f', T0, T0)
    with pytest.raises(BagError, match=rf'bag: {topics.SAMPLE} message 0 \(log time {T0} ns\) '
                                       r'does not decode as ebf_identifier_msgs/msg/PlantSample'
                       ) as err:
        if reader == 'history_from_bag':
            history_from_bag(tmp_path / 'bag')
        else:
            reidentify(tmp_path / 'bag', out=tmp_path / 'out')
    assert '\n' not in str(err.value)


# ---------------------------------------------------------------------------- message types
EVIL = textwrap.dedent('''\
    import pathlib
    pathlib.Path({marker!r}).write_text('imported from the bag folder')
''')

RESOLVE = textwrap.dedent('''\
    import sys
    from ebf_identifier.core.errors import UserError
    from ebf_identifier.nodes.typesupport import message_class
    try:
        print(message_class(sys.argv[1]).__module__)
    except UserError as exc:
        print(exc, file=sys.stderr)
        sys.exit(2)
''')


@pytest.mark.parametrize('package', ['rtevil', 'std_msgs'])
def test_message_types_never_import_from_the_bag_folder(package, tmp_path):
    """Run inside a bag folder that holds ``<package>/__init__.py``: it must not run."""
    bag = _good_bag(tmp_path / 'bag')
    marker = tmp_path / 'marker'
    for sub in ('', 'msg'):
        (bag / package / sub).mkdir(parents=True, exist_ok=True)
        (bag / package / sub / '__init__.py').write_text(
            EVIL.format(marker=str(marker)) + 'class Evil:\n    pass\nclass String:\n    pass\n')
    type_name = f'{package}/msg/' + ('Evil' if package == 'rtevil' else 'String')
    # python -c puts '' (the current directory, here the bag folder) first on sys.path
    result = subprocess.run([sys.executable, '-c', RESOLVE, type_name], cwd=bag, env=_env(),
                            capture_output=True, text=True, timeout=120)
    assert not marker.exists(), 'the bag folder\'s module was imported'
    if package == 'rtevil':
        assert result.returncode == 2, result
        lines = result.stderr.strip().splitlines()
        assert lines == [f'message type {type_name} is not installed here: package rtevil is '
                         f'in no prefix of AMENT_PREFIX_PATH={os.environ["AMENT_PREFIX_PATH"]}']
    else:
        assert result.returncode == 0, result.stderr
        assert result.stdout.strip() == 'std_msgs.msg._string'

