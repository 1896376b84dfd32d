"""PlantSample's bounds (issue 11, memory under floods): what the senders refuse, the bytes
of samples beyond them, and the Fast DDS settings that make the identifier's reader refuse
them (nodes/sample_memory.py; the refusal itself: tests/integration/test_admission.py)."""

import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import SampleHeader
from rclpy.serialization import deserialize_message

from ebf_identifier.ros.conversions import check_sample_bounds
from ebf_identifier.ros.conversions import MessageError
from ebf_identifier.ros.conversions import sample_msg
from ebf_identifier.io.cdr import parse
from ebf_identifier.io.cdr import serialize
from ebf_identifier.core.simulate import PlantSample as CorePlantSample
from ebf_identifier.nodes.sample_memory import bound_sample_memory
from ebf_identifier.nodes.sample_memory import is_bounded
from ebf_identifier.nodes.sample_memory import sample_topic

REPO = pathlib.Path(__file__).resolve().parents[2]
FASTDDS = REPO / 'config' / 'fastdds'
NS = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def _sample(n: int, m: int, rng=None) -> CorePlantSample:
    rng = rng or np.random.default_rng(0)
    return CorePlantSample(index=3, t_ns=30_000_000, x=rng.normal(size=n), u=rng.normal(size=m),
                           x_abs=rng.normal(size=n), u_abs=rng.normal(size=m))


def test_the_type_is_bounded_by_its_constants():
    fields = PlantSample.get_fields_and_field_types()
    assert (PlantSample.MAX_STATES, PlantSample.MAX_INPUTS, SampleHeader.MAX_FRAME_ID) == (
        64, 64, 255)
    assert [fields[f] for f in ('x', 'x_abs')] == [f'sequence<double, {PlantSample.MAX_STATES}>'] * 2
    assert [fields[f] for f in ('u', 'u_abs')] == [f'sequence<double, {PlantSample.MAX_INPUTS}>'] * 2
    assert SampleHeader.get_fields_and_field_types()['frame_id'] == 'string<255>'


def test_a_sample_at_the_bounds_crosses_the_serializer_unchanged():
    s = _sample(PlantSample.MAX_STATES, PlantSample.MAX_INPUTS)
    msg = sample_msg(s, 'n' * SampleHeader.MAX_FRAME_ID, run_id=5)
    from rclpy.serialization import serialize_message
    assert deserialize_message(serialize_message(msg), PlantSample) == msg


@pytest.mark.parametrize('n, m, name, words', [
    (65, 3, 'spring', 'n = 65 states and m = 3 inputs, but a PlantSample carries at most 64'),
    (4, 65, 'spring', 'm = 65 inputs'),
    (4, 3, 'x' * 256, 'has 256 bytes, but a PlantSample carries at most 255'),
    (4, 3, '\u00e9' * 128, 'has 256 bytes'),            # bytes of UTF-8, not characters
], ids=['n', 'm', 'name', 'name-utf8'])
def test_beyond_a_bound_is_refused_in_one_line_naming_it(n, m, name, words):
    with pytest.raises(MessageError, match=words) as info:
        sample_msg(_sample(n, m), name)
    assert '\n' not in str(info.value) and 'sample 3' in str(info.value)
    with pytest.raises(MessageError, match=words):
        check_sample_bounds(n, m, name, 'mapping cart')
    check_sample_bounds(64, 64, 'x' * 255)               # at the bounds: nothing


@pytest.mark.parametrize('seed', range(8))
def test_serialize_gives_the_bytes_the_rmw_reads(seed):
    """Any lengths within the bounds, any frame_id: what a publisher of the type sends."""
    rng = np.random.default_rng(seed)
    n, m = (int(v) for v in rng.integers(0, 65, size=2))
    name = 'f' * int(rng.integers(0, 40))
    s = _sample(n, m, rng)
    data = serialize(s.index, s.t_ns, name, s.x, s.u, s.x_abs, s.u_abs, run_id=seed + 1)
    assert deserialize_message(data, PlantSample) == sample_msg(s, name, run_id=seed + 1)


def test_serialize_goes_beyond_the_bounds_where_the_message_class_cannot():
    data = serialize(1, 0, '', np.zeros(10**5), [0.5])
    assert len(data) > 800_000 and parse(data).x.size == 10**5


# ------------------------------------------------------------------ Fast DDS settings
SHIPPED = str(FASTDDS / 'localhost_only.xml')


@pytest.mark.parametrize('env, profile, from_xml', [
    ({}, 'bounded_samples.xml', '1'),
    ({'FASTRTPS_DEFAULT_PROFILES_FILE': ''}, 'bounded_samples.xml', '1'),
    ({'FASTRTPS_DEFAULT_PROFILES_FILE': SHIPPED}, SHIPPED, '1'),
    ({'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/own.xml'}, '/etc/own.xml', None),
    ({'RMW_FASTRTPS_USE_QOS_FROM_XML': '0'}, None, '0'),
    ({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, None, None),
], ids=['none', 'empty', 'shipped', 'own-profile', 'user-choice', 'other-rmw'])
def test_the_identifier_bounds_its_reader_only_where_a_shipped_profile_is_in_effect(
        env, profile, from_xml):
    note = bound_sample_memory(env)
    got = env.get('FASTRTPS_DEFAULT_PROFILES_FILE')
    if profile is not None and profile.endswith('bounded_samples.xml'):
        assert got is not None and pathlib.Path(got).is_file() and got.endswith(profile)
    else:
        assert got == (profile or None) or (profile is None and got in (None, ''))
    assert env.get('RMW_FASTRTPS_USE_QOS_FROM_XML') == from_xml
    assert (note is not None) == (from_xml == '1' and 'RMW_IMPLEMENTATION' not in env)


@pytest.mark.parametrize('name', ['localhost_only.xml', 'bounded_samples.xml'])
def test_both_profiles_bound_the_sample_reader_and_restate_rmw_defaults(name):
    """PREALLOCATED for /ebf/plant/sample (refuses a sample beyond the type's size); every
    other endpoint as rmw_fastrtps would set it (it no longer does, with the variable)."""
    root = ET.parse(FASTDDS / name).getroot()

    def policy(tag, profile):
        (el,) = [e for e in root.findall(f'p:{tag}', NS) if e.get('profile_name') == profile
                 or (profile is None and e.get('is_default_profile') == 'true')]
        return (el.findtext('p:historyMemoryPolicy', namespaces=NS),
                el.findtext('p:qos/p:data_sharing/p:kind', namespaces=NS))
    assert policy('data_reader', '/ebf/plant/sample') == ('PREALLOCATED', 'OFF')
    assert policy('data_reader', None) == ('PREALLOCATED_WITH_REALLOC', 'OFF')
    assert policy('data_writer', None) == ('PREALLOCATED_WITH_REALLOC', 'OFF')
    (writer,) = [e for e in root.findall('p:data_writer', NS)]
    assert writer.findtext('p:qos/p:publishMode/p:kind', namespaces=NS) == 'SYNCHRONOUS'
    builtin = root.find('p:participant/p:rtps/p:builtin', NS)
    assert {e.tag.split('}')[1]: e.text for e in builtin} == {
        'readerHistoryMemoryPolicy': 'PREALLOCATED_WITH_REALLOC',
        'writerHistoryMemoryPolicy': 'PREALLOCATED_WITH_REALLOC'}


# ------------------------------------------------------------------ a reader in a namespace
@pytest.mark.parametrize('ros_args, topic', [
    ([], '/ebf/plant/sample'),
    (['-r', '__ns:=/fleet/p1'], '/fleet/p1/ebf/plant/sample'),
    (['--remap', 'identifier:__ns:=/a', '-r', 'plant_simulator:__ns:=/b'], '/a/ebf/plant/sample'),
    (['-r', 'ebf/plant/sample:=/robot/samples'], '/robot/samples'),
    (['-r', '__ns:=/r1', '-r', '/r1/ebf/plant/sample:=s2'], '/r1/s2'),
    (['-r', 'other:ebf/plant/sample:=/x'], '/ebf/plant/sample'),
], ids=['root', 'namespace', 'node-rule', 'remapped', 'namespace-remapped', 'other-node'])
def test_the_sample_topic_is_worked_out_of_the_ros_args_as_rcl_resolves_it(ros_args, topic):
    assert sample_topic(['identifier', '--ros-args', *ros_args]) == topic
    # arguments after '--' are the program's own, not rcl's
    assert sample_topic(['identifier', '--ros-args', '--', *ros_args]) == '/ebf/plant/sample'


@pytest.mark.parametrize('shipped', [None, SHIPPED], ids=['bounded_samples', 'localhost_only'])
def test_a_namespaced_identifier_bounds_its_own_reader_in_a_copy_of_the_profile(shipped):
    env = {} if shipped is None else {'FASTRTPS_DEFAULT_PROFILES_FILE': shipped}
    note = bound_sample_memory(env, ['identifier', '--ros-args', '-r', '__ns:=/fleet/p3'])
    copy = pathlib.Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
    assert '/fleet/p3/ebf/plant/sample' in note and copy.is_file()
    original = FASTDDS / (pathlib.Path(shipped).name if shipped else 'bounded_samples.xml')
    assert copy != original
    root, base = ET.parse(copy).getroot(), ET.parse(original).getroot()
    readers = {e.get('profile_name'): e for e in root.findall('p:data_reader', NS)}
    assert readers['/fleet/p3/ebf/plant/sample'].findtext(
        'p:historyMemoryPolicy', namespaces=NS) == 'PREALLOCATED'
    # everything else as shipped (transports, defaults, the root-namespace reader)
    assert len(root) == len(base) + 1
    assert is_bounded('/fleet/p3/ebf/plant/sample') and not is_bounded('/fleet/p9/ebf/plant/sample')
