"""MCAP bags in rosbag2's layout: writer, reader, schema text, QoS YAML, info (no DDS).

Messages are serialised by rclpy's real typesupport; independent readers (rosbags, mcap_ros2)
must decode what the writer stored from the schemas embedded in the file alone.
"""

import array
import dataclasses
import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap

from mcap.reader import make_reader
import numpy as np
import pytest
import yaml

from ebf_identifier.io.bag import BagError
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.io.bag import adapt_request_to_offers
from ebf_identifier.io.bag import dump_profiles
from ebf_identifier.io.bag import message_definition
from ebf_identifier.io.bag import offered_profile
from ebf_identifier.io.bag import parse_profiles
from ebf_identifier.io.bag import type_hash
from ebf_identifier.io.bag.schema import package_share_directory

T0 = 1_700_000_000_000_000_000
ESTIMATE = 'ebf_identifier_msgs/msg/IdentifierEstimate'
SAMPLE = 'ebf_identifier_msgs/msg/PlantSample'
DIAG = 'diagnostic_msgs/msg/DiagnosticArray'
STRING = 'std_msgs/msg/String'
DELIM = '\n' + '=' * 80 + '\n'


# ---------------------------------------------------------------------------- helpers
def _estimate(i: int):
    from ebf_identifier_msgs.msg import IdentifierEstimate
    msg = IdentifierEstimate(index=i, n=2, m=1, g=[0.5 * i, -1.0, 2.0, 3.25],
                             h=[1.0, float(i)], y=[0.1, 0.2], e=[1e-3, -2e-3],
                             lyapunov=0.125 * i, gains_revision=i % 3, samples_missed=i // 7)
    msg.header.stamp.sec = i // 100
    msg.header.stamp.nanosec = (i % 100) * 10_000_000
    msg.header.frame_id = 'ebf_sinusoid'
    return msg


def _sample(i: int):
    from ebf_identifier_msgs.msg import PlantSample
    msg = PlantSample(index=i, x=[0.01 * i, -0.02 * i], u=[1.0], x_abs=[100.0 + i, 0.5],
                      u_abs=[2.0])
    msg.header.frame_id = 'spring'
    return msg


def _diagnostics(i: int):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    status = DiagnosticStatus(level=DiagnosticStatus.WARN if i % 2 else DiagnosticStatus.OK,
                              name='/identifier', message=f'sample {i}', hardware_id='sim',
                              values=[KeyValue(key='rate', value=str(100 + i))])
    return DiagnosticArray(status=[status])


def _serialize(msg) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)


def _plain(value):
    """Messages of rclpy, rosbags or mcap_ros2 as plain nested dicts and lists."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {k: _plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith('__') and not f.name.isupper()}  # no constants
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes) and len(value) == 1:  # a `byte` field (rclpy: bytes)
        return value[0]
    if hasattr(type(value), '__slots__') and not isinstance(value, (str, bytes, int, float)):
        return {k: _plain(getattr(value, k)) for k in type(value).__slots__}
    return value


def _exact_cdr(typestore, type_name: str, msg) -> bytes:
    """CDR of ``msg`` by an independent serialiser (rosbags), with the exact length.

    rclpy's serialize_message() returns rmw_fastrtps' *estimated* buffer length, which can
    exceed the real CDR by tens of bytes of uninitialised tail; rosbags rejects such a size.
    """
    def convert(value, ftype):
        if hasattr(value, 'get_fields_and_field_types'):
            cls = typestore.types[ftype]
            types = {f.name: f.type for f in dataclasses.fields(cls)}
            return cls(**{k: convert(getattr(value, k), _field_type(cls, k))
                          for k in value.get_fields_and_field_types() if k in types})
        if isinstance(value, array.array) or (isinstance(value, np.ndarray)):
            return np.array(value, dtype=np.float64)
        if isinstance(value, list):
            return [convert(v, ftype) for v in value]
        if isinstance(value, bytes) and len(value) == 1:  # rclpy's `byte` is bytes, rosbags' int
            return value[0]
        return value

    def _field_type(cls, name):
        spec = typestore.fielddefs[cls.__msgtype__][1]
        for fname, desc in spec:
            if fname == name:
                kind, rest = desc
                while isinstance(rest, tuple) and kind.name in ('ARRAY', 'SEQUENCE'):
                    kind, rest = rest[0]
                return rest if kind.name == 'NAME' else None
        return None

    return bytes(typestore.serialize_cdr(convert(msg, type_name), type_name))


def _write_bag(path: Path, compression: str = 'zstd', count: int = 30, **kw) -> dict:
    """Write estimates, samples and diagnostics; return {topic: [bytes...]}."""
    from ebf_identifier.nodes.qos import LATCHED, STREAM
    written = {'/est': [], '/sample': [], '/diagnostics': []}
    with BagWriter(path, compression=compression,
                   custom_data={'scenario_name': 'spring', 'scenario_yaml': 'a: 1.0\nb: [x]\n'},
                   **kw) as bag:
        bag.add_topic('/est', ESTIMATE, [offered_profile(STREAM)])
        bag.add_topic('/sample', SAMPLE, [offered_profile(STREAM), offered_profile(LATCHED)])
        bag.add_topic('/diagnostics', DIAG, [])
        for i in range(count):
            t = T0 + i * 10_000_000
            for topic, make in (('/sample', _sample), ('/est', _estimate)):
                data = _serialize(make(i))
                bag.write(topic, data, t + (topic == '/est'), t - 1000)
                written[topic].append(data)
            if i % 10 == 0:
                data = _serialize(_diagnostics(i))
                bag.write('/diagnostics', data, t + 2, t)
                written['/diagnostics'].append(data)
    return written


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', *args],
                          capture_output=True, text=True, timeout=120)


def _chunk_offsets(mcap_file: Path) -> list:
    with open(mcap_file, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    return sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)


# ---------------------------------------------------------------------------- schema
def test_schema_text_starts_with_msg_and_appends_dependencies_in_order():
    encoding, text = message_definition(ESTIMATE)
    root = (package_share_directory('ebf_identifier_msgs') / 'msg/IdentifierEstimate.msg')
    assert encoding == 'ros2msg'
    assert text.startswith(root.read_text())
    header = text.index(DELIM + 'MSG: std_msgs/Header\n')
    stamp = text.index(DELIM + 'MSG: builtin_interfaces/Time\n')
    assert len(root.read_text()) == header < stamp
    assert text.count('MSG: ') == 2
    header_msg = (package_share_directory('std_msgs') / 'msg/Header.msg').read_text()
    assert text[header + len(DELIM + 'MSG: std_msgs/Header\n'):].startswith(header_msg)


def test_schema_dependencies_sorted_and_depth_first_each_once():
    _, text = message_definition(DIAG)
    sections = [line[5:] for line in text.split('\n') if line.startswith('MSG: ')]
    # sorted set of the root: DiagnosticStatus < std_msgs/Header; KeyValue nested under Status.
    assert sections == ['diagnostic_msgs/DiagnosticStatus', 'diagnostic_msgs/KeyValue',
                        'std_msgs/Header', 'builtin_interfaces/Time']


def test_schema_of_a_message_without_dependencies_is_the_msg_file():
    _, text = message_definition(STRING)
    assert text == (package_share_directory('std_msgs') / 'msg/String.msg').read_text()


@pytest.mark.parametrize('name, match', [
    ('ghost_msgs/msg/Ghost', r'ghost_msgs/msg/Ghost is not installed.*AMENT_PREFIX_PATH='),
    ('std_msgs/msg/NoSuchType', r'std_msgs/msg/NoSuchType is not installed'),
    ('not a type', r'not a ROS 2 type name'),
], ids=['unknown-package', 'unknown-type', 'malformed'])
def test_schema_of_unknown_type_is_a_bag_error(name, match):
    with pytest.raises(BagError, match=match):
        message_definition(name)
    if name != 'not a type':
        assert message_definition(name, missing='empty') == ('', '')


def test_type_hash_comes_from_the_installed_json():
    import json
    share = package_share_directory('ebf_identifier_msgs')
    expected = json.loads((share / 'msg/PlantSample.json').read_text())
    assert type_hash(SAMPLE) == expected['type_hashes'][0]['hash_string']
    assert type_hash(SAMPLE).startswith('RIHS01_') and len(type_hash(SAMPLE)) == 71
    assert type_hash('ghost_msgs/msg/Ghost') == ''


# ---------------------------------------------------------------------------- QoS YAML
def test_qos_yaml_round_trip_with_rclpy_profiles_and_infinite_durations():
    from rclpy.duration import Infinite
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, deadline=Infinite)
    text = dump_profiles([offered_profile(latched)])
    data = yaml.safe_load(text)
    assert data[0]['history'] == 'unknown' and data[0]['depth'] == 0
    assert data[0]['reliability'] == 'best_effort'
    assert data[0]['durability'] == 'transient_local'
    assert data[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert list(data[0]) == ['history', 'depth', 'reliability', 'durability', 'deadline',
                             'lifespan', 'liveliness', 'liveliness_lease_duration',
                             'avoid_ros_namespace_conventions']
    assert parse_profiles(text) == data
    assert dump_profiles([]) == '[]' and parse_profiles('[]') == []


def test_qos_yaml_reads_v8_integer_policies():
    v8 = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n'
          '  deadline: {sec: 0, nsec: 0}\n  lifespan: {sec: 0, nsec: 0}\n  liveliness: 1\n'
          '  liveliness_lease_duration: {sec: 0, nsec: 0}\n'
          '  avoid_ros_namespace_conventions: false\n')
    (profile,) = parse_profiles(v8)
    assert (profile['history'], profile['reliability'], profile['durability'],
            profile['liveliness']) == ('unknown', 'reliable', 'volatile', 'automatic')


def test_qos_yaml_rejects_nonsense():
    with pytest.raises(BagError, match='reliability'):
        dump_profiles([{'reliability': 'sometimes'}])
    with pytest.raises(BagError, match='sequence'):
        parse_profiles('just a string')


@pytest.mark.parametrize('offers, expected', [
    ([], ('reliable', 'volatile', False)),
    ([{'reliability': 'reliable', 'durability': 'transient_local'}] * 2,
     ('reliable', 'transient_local', False)),
    ([{'reliability': 'reliable', 'durability': 'volatile'},
      {'reliability': 'best_effort', 'durability': 'volatile'}],
     ('best_effort', 'volatile', True)),
    ([{'reliability': 'reliable', 'durability': 'transient_local'},
      {'reliability': 'reliable', 'durability': 'volatile'}], ('reliable', 'volatile', True)),
], ids=['none', 'all-latched', 'mixed-reliability', 'mixed-durability'])
def test_adapt_request_to_offers_like_rosbag2(offers, expected):
    got = adapt_request_to_offers(offers)
    assert (got['reliability'], got['durability'], got['mixed']) == expected


# ---------------------------------------------------------------------------- writer/reader
@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_round_trip_is_byte_identical_and_in_log_time_order(tmp_path, compression):
    bag_dir = tmp_path / 'run1'
    written = _write_bag(bag_dir, compression, chunk_size=4096)
    reader = BagReader(bag_dir)
    assert not reader.recovered
    assert reader.compression == compression
    got = list(reader.messages())
    assert [m.log_time for m in got] == sorted(m.log_time for m in got)
    for topic, datas in written.items():
        assert [m.data for m in got if m.topic == topic] == datas
    assert {t.name: t.count for t in reader.topics()} == {k: len(v) for k, v in written.items()}
    assert [m.data for m in reader.messages(topics=['/est'])] == written['/est']
    assert reader.custom_data()['scenario_name'] == 'spring'
    assert reader.custom_data()['scenario_yaml'] == 'a: 1.0\nb: [x]\n'
    assert len(_chunk_offsets(bag_dir / 'run1_0.mcap')) > 3  # chunk_size took effect


def test_out_of_order_log_times_are_read_sorted(tmp_path):
    with BagWriter(tmp_path / 'b', chunk_size=200) as bag:
        bag.add_topic('/s', STRING)
        for t in (5, 3, 9, 1, 7, 2, 8):
            bag.write('/s', _serialize(_string(str(t))), T0 + t, T0)
    times = [m.log_time - T0 for m in BagReader(tmp_path / 'b').messages()]
    assert times == [1, 2, 3, 5, 7, 8, 9]


def _string(text):
    from std_msgs.msg import String
    return String(data=text)


def test_metadata_yaml_is_rosbag2_v9(tmp_path):
    bag_dir = tmp_path / 'run1'
    written = _write_bag(bag_dir)
    assert sorted(os.listdir(bag_dir)) == ['metadata.yaml', 'run1_0.mcap']
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    for key in ('version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                'topics_with_message_count', 'compression_format', 'compression_mode',
                'relative_file_paths', 'files', 'custom_data', 'ros_distro'):
        assert key in info, key
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    first = min(m.log_time for m in BagReader(bag_dir).messages())
    last = max(m.log_time for m in BagReader(bag_dir).messages())
    assert info['starting_time']['nanoseconds_since_epoch'] == first == T0
    assert info['duration']['nanoseconds'] == last - first
    assert info['message_count'] == sum(len(v) for v in written.values())
    assert info['relative_file_paths'] == ['run1_0.mcap']
    assert info['files'][0]['path'] == 'run1_0.mcap'
    assert info['files'][0]['message_count'] == info['message_count']
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    sample = topics['/sample']['topic_metadata']
    assert sample['type'] == SAMPLE and sample['serialization_format'] == 'cdr'
    assert isinstance(sample['offered_qos_profiles'], list)
    assert [p['durability'] for p in sample['offered_qos_profiles']] == [
        'volatile', 'transient_local']
    assert sample['type_description_hash'] == type_hash(SAMPLE)
    assert topics['/diagnostics']['topic_metadata']['offered_qos_profiles'] == []
    assert info['custom_data']['scenario_name'] == 'spring'


def test_mcap_records_follow_rosbag2_storage_mcap(tmp_path):
    bag_dir = tmp_path / 'run1'
    _write_bag(bag_dir)
    with open(bag_dir / 'run1_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert sorted(schemas) == sorted([ESTIMATE, SAMPLE, DIAG])
        assert all(s.encoding == 'ros2msg' for s in schemas.values())
        assert schemas[ESTIMATE].data.decode() == message_definition(ESTIMATE)[1]
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert sorted(channel.metadata) == ['offered_qos_profiles', 'topic_type_hash']
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
            parse_profiles(channel.metadata['offered_qos_profiles'])
        records = list(reader.iter_metadata())
        messages = list(reader.iter_messages())
    names = [r.name for r in records]
    assert names.count('rosbag2') == 2 and names.count('ebf_identifier') == 2
    last = yaml.safe_load([r for r in records if r.name == 'rosbag2'][-1].metadata[
        'serialized_metadata'])
    assert last['version'] == 9 and last['message_count'] == len(messages)
    assert 'rosbag2_bagfile_information' not in last
    assert all(m.sequence == 0 and m.publish_time < m.log_time for _, _, m in messages)


def test_rosbags_and_mcap_ros2_decode_every_message_from_embedded_schemas(tmp_path):
    from rclpy.serialization import deserialize_message
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.msg import get_types_from_msg
    from mcap_ros2.decoder import DecoderFactory
    from ebf_identifier_msgs.msg import IdentifierEstimate, PlantSample
    from diagnostic_msgs.msg import DiagnosticArray

    store = get_typestore(Stores.EMPTY)
    for name in (ESTIMATE, SAMPLE, DIAG):
        store.register(get_types_from_msg(message_definition(name)[1], name))
    originals = {}
    bag_dir = tmp_path / 'run1'
    with BagWriter(bag_dir, chunk_size=2048) as bag:
        for topic, name, cls, make in (('/est', ESTIMATE, IdentifierEstimate, _estimate),
                                       ('/sample', SAMPLE, PlantSample, _sample),
                                       ('/diagnostics', DIAG, DiagnosticArray, _diagnostics)):
            bag.add_topic(topic, name)
            for i in range(25):
                msg = make(i)
                data = _exact_cdr(store, name, msg)
                assert deserialize_message(data, cls) == msg  # rclpy agrees with rosbags
                bag.write(topic, data, T0 + 3 * i + len(topic), T0)
                originals[(topic, T0 + 3 * i + len(topic))] = _plain(msg)

    decoded = {}
    with AnyReader([bag_dir]) as reader:  # rosbags: from metadata.yaml + embedded schemas
        assert {c.msgtype for c in reader.connections} == {ESTIMATE, SAMPLE, DIAG}
        for connection, timestamp, raw in reader.messages():
            decoded[(connection.topic, timestamp)] = _plain(
                reader.deserialize(raw, connection.msgtype))
    assert decoded == originals

    decoded = {}
    with open(bag_dir / 'run1_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, value in reader.iter_decoded_messages():
            decoded[(channel.topic, message.log_time)] = _plain(value)
    assert decoded == originals


def test_mcap_ros2_decodes_rclpy_serialize_message_bytes(tmp_path):
    from mcap_ros2.decoder import DecoderFactory
    written = _write_bag(tmp_path / 'run1', count=12)
    with open(tmp_path / 'run1/run1_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        values = [(c.topic, v) for _, c, _, v in reader.iter_decoded_messages()]
    assert [_plain(v) for t, v in values if t == '/est'] == [
        _plain(_estimate(i)) for i in range(12)]
    assert len(values) == sum(len(v) for v in written.values())


def test_never_overwrites(tmp_path):
    bag_dir = tmp_path / 'run1'
    _write_bag(bag_dir, count=2)
    before = (bag_dir / 'run1_0.mcap').read_bytes()
    with pytest.raises(BagError, match=r'run1: already exists; refusing to overwrite'):
        BagWriter(bag_dir)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'empty')
    assert (bag_dir / 'run1_0.mcap').read_bytes() == before


def test_writer_close_is_idempotent_and_guards_misuse(tmp_path):
    bag = BagWriter(tmp_path / 'b', compression='none')
    bag.add_topic('/s', STRING)
    with pytest.raises(BagError, match='topic /other was not added'):
        bag.write('/other', b'', 0, 0)
    with pytest.raises(BagError, match='already recorded as std_msgs/msg/String'):
        bag.add_topic('/s', SAMPLE)
    with pytest.raises(BagError, match='str to str'):
        bag.set_custom_data({'n': 3})
    bag.close()
    bag.close()
    with pytest.raises(BagError, match='closed'):
        bag.write('/s', b'', 0, 0)
    with pytest.raises(BagError, match="compression must be one of zstd, none, not 'lz9'"):
        BagWriter(tmp_path / 'c', compression='lz9')
    assert BagReader(tmp_path / 'b').message_count == 0


def test_reader_opens_bare_file_and_directory_without_metadata(tmp_path):
    bag_dir = tmp_path / 'run1'
    written = _write_bag(bag_dir, count=5)
    (bag_dir / 'metadata.yaml').unlink()
    for path in (bag_dir, bag_dir / 'run1_0.mcap'):
        reader = BagReader(path)
        assert {t.name: t.count for t in reader.topics()} == {
            k: len(v) for k, v in written.items()}
        (est,) = [t for t in reader.topics() if t.name == '/est']
        assert est.type == ESTIMATE and est.type_hash == type_hash(ESTIMATE)
        assert est.offered_qos[0]['depth'] == 0 and est.offered_qos[0]['history'] == 'unknown'
        assert reader.rosbag2_metadata()['message_count'] == reader.message_count


def test_bag_package_does_not_import_rclpy():
    code = ('import sys, ebf_identifier.io.bag, ebf_identifier.commands.info; '
            "sys.exit(1 if 'rclpy' in sys.modules else 0)")
    assert subprocess.run([sys.executable, '-c', code], timeout=60).returncode == 0


# ---------------------------------------------------------------------------- bad inputs
def _flip_inside_chunk(bag_dir: Path) -> Path:
    file = bag_dir / f'{bag_dir.name}_0.mcap'
    offset, length = _chunk_offsets(file)[1]
    data = bytearray(file.read_bytes())
    data[offset + length - 40] ^= 0xFF  # inside the chunk's (compressed) records
    file.write_bytes(bytes(data))
    return file


def _make_bad(kind: str, tmp_path: Path) -> tuple[Path, str]:
    if kind == 'empty':
        path = tmp_path / 'empty.mcap'
        path.write_bytes(b'')
        return path, r'empty\.mcap: empty file \(0 bytes\)'
    if kind == 'not-mcap':
        path = tmp_path / 'notes.mcap'
        path.write_text('rosbag2_bagfile_information:\n  version: 9\n')
        return path, r'notes\.mcap: not an MCAP file \(bad magic'
    if kind == 'not-found':
        return tmp_path / 'nothing', r'nothing: no such file or directory'
    if kind == 'truncated':
        _write_bag(tmp_path / 'full', count=5)
        path = tmp_path / 'cut.mcap'
        path.write_bytes((tmp_path / 'full/full_0.mcap').read_bytes()[:300])
        return path, r'cut\.mcap: truncated at byte 300.*nothing to recover'
    if kind in ('flipped-zstd', 'flipped-none'):
        bag_dir = tmp_path / kind
        _write_bag(bag_dir, kind.split('-')[1], count=40, chunk_size=2048)
        offset = _chunk_offsets(_flip_inside_chunk(bag_dir))[1][0]
        return bag_dir, (rf'{kind}_0\.mcap: corrupt chunk 1 at offset {offset}: '
                         r'(CRC mismatch|decompression failed)')
    if kind == 'type-not-installed':
        bag_dir = tmp_path / 'ghost'
        with BagWriter(bag_dir) as bag:
            bag.add_topic('/ghost', 'ghost_msgs/msg/Ghost', definition=('ros2msg', 'int32 a\n'))
            bag.write('/ghost', b'\x00\x01\x00\x00\x07\x00\x00\x00', T0, T0)
        return bag_dir, (r'ghost: topic /ghost has type ghost_msgs/msg/Ghost, which is not '
                         r'installed here \(searched AMENT_PREFIX_PATH=')
    raise AssertionError(kind)


BAD = ['empty', 'not-mcap', 'not-found', 'truncated', 'flipped-zstd', 'flipped-none',
       'type-not-installed']


@pytest.mark.parametrize('kind', BAD)
def test_bad_input_is_one_line_bag_error(kind, tmp_path):
    path, match = _make_bad(kind, tmp_path)
    with pytest.raises(BagError, match=match) as err:
        reader = BagReader(path)
        reader.verify()
        reader.require_types()
    assert '\n' not in str(err.value)


@pytest.mark.parametrize('kind', BAD)
def test_info_on_bad_input_exits_nonzero_with_one_line(kind, tmp_path):
    path, match = _make_bad(kind, tmp_path)
    args = ['info', '--check-types', str(path)] if kind == 'type-not-installed' else [
        'info', str(path)]
    result = _cli(*args)
    assert result.returncode == 2, result
    assert 'Traceback' not in result.stderr + result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('ebf_identifier info: error: ')
    import re
    assert re.search(match, lines[0]), lines[0]


def test_info_still_works_when_a_type_is_not_installed(tmp_path):
    path, _ = _make_bad('type-not-installed', tmp_path)
    result = _cli('info', str(path))
    assert result.returncode == 0, result.stderr
    assert 'ghost_msgs/msg/Ghost (type not installed here) | Count: 1' in result.stdout


def test_info_prints_what_ros2_bag_info_shows(tmp_path):
    _write_bag(tmp_path / 'run1', count=10)
    result = _cli('info', str(tmp_path / 'run1'))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    for label in ('Files:             run1_0.mcap', 'Bag size:', 'Storage id:        mcap',
                  'ROS Distro:        jazzy', 'Duration:          0.090000001s', 'Start:',
                  'End:', 'Messages:          21', 'Compression:       zstd',
                  f'Topic information: Topic: /est | Type: {ESTIMATE} | Count: 10 | '
                  'Serialization Format: cdr', 'Scenario:          spring'):
        assert label in out, (label, out)
    assert f'({T0 // 10**9}.000000000)' in out


# ---------------------------------------------------------------------------- recovery
def test_truncated_file_is_recovered_up_to_its_last_complete_chunk(tmp_path):
    bag_dir = tmp_path / 'run1'
    written = _write_bag(bag_dir, count=60, chunk_size=3000)
    file = bag_dir / 'run1_0.mcap'
    chunks = _chunk_offsets(file)
    offset, length = chunks[3]
    cut = tmp_path / 'crashed'
    cut.mkdir()
    (cut / 'crashed_0.mcap').write_bytes(file.read_bytes()[:offset + length // 2])
    full = list(BagReader(bag_dir).messages())
    with open(file, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    in_first_three = sum(1 for m in full if m.log_time <= sorted(
        c.message_end_time for c in summary.chunk_indexes)[2])
    reader = BagReader(cut)
    assert reader.recovered
    assert reader.recovered_messages == in_first_three > 0
    got = list(reader.messages())
    assert [m.data for m in got] == [m.data for m in full[:in_first_three]]
    assert reader.custom_data()['scenario_name'] == 'spring'  # written at open
    assert sum(t.count for t in reader.topics()) == in_first_three
    assert any('recovered' in w for w in reader.warnings)
    result = _cli('info', str(cut))
    assert result.returncode == 0, result.stderr
    assert f'Recovered:         {in_first_three} messages' in result.stdout
    assert 'warning' in result.stderr and 'Traceback' not in result.stderr
    del written


WRITER_SCRIPT = textwrap.dedent('''
    import sys
    from ebf_identifier.io.bag import BagWriter
    from std_msgs.msg import String
    from rclpy.serialization import serialize_message
    # chunks closed by size only (1 KiB, ~21 messages), so what is on disk does not depend on
    # the speed of the machine; closing by age is tested with the recorder (test_faults)
    bag = BagWriter(sys.argv[1], chunk_size=1024, flush_period=3600.0,
                    custom_data={'scenario_name': 'killed'})
    bag.add_topic('/s', 'std_msgs/msg/String')
    i = 0
    while True:
        bag.write('/s', serialize_message(String(data=f'm{i:06d}')), 1 + i, 1 + i)
        i += 1
        if i % 50 == 0:
            print(i, flush=True)
''')


def test_writer_killed_with_sigkill_is_recovered(tmp_path):
    script = tmp_path / 'writer.py'
    script.write_text(WRITER_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path / 'killed')],
                            stdout=subprocess.PIPE, text=True)
    try:
        written = 0
        for line in proc.stdout:   # until 400 are written (pytest's timeout bounds a hang)
            written = int(line)
            if written >= 400:
                break
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    assert written >= 400
    assert not (tmp_path / 'killed/metadata.yaml').exists()
    reader = BagReader(tmp_path / 'killed')
    assert reader.recovered
    assert 0 < reader.recovered_messages
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String
    texts = [deserialize_message(m.data, String).data for m in reader.messages()]
    # A prefix of what was written, in order; at most the last (unfinished) chunk lost.
    assert texts == [f'm{i:06d}' for i in range(len(texts))]
    assert len(texts) >= 400 - 1024 // 47     # 47 bytes a message with its record
    assert reader.custom_data() == {'scenario_name': 'killed'}


# ---------------------------------------------------------------------------- recorder output
def test_recorder_output_must_stay_inside_output_root(tmp_path):
    from ebf_identifier.core.errors import UserError
    from ebf_identifier.nodes.recorder import resolve_output
    root = tmp_path / 'bags'
    (root / 'ok').mkdir(parents=True)
    (tmp_path / 'elsewhere').mkdir()
    (root / 'link').symlink_to(tmp_path / 'elsewhere')
    assert resolve_output('run1', str(root)) == root / 'run1'
    assert resolve_output(str(root / 'ok/run2'), str(root)) == root / 'ok/run2'
    assert resolve_output('ok/../run3', str(root)) == root / 'run3'
    for bad in ('../run1', 'link/run1', str(tmp_path / 'run1'), '.'):
        with pytest.raises(UserError, match='is not inside output_root'):
            resolve_output(bad, str(root))
    with pytest.raises(UserError, match="parameter 'output' is required"):
        resolve_output('', str(root))
    assert resolve_output('rel', '') == Path.cwd() / 'rel'
