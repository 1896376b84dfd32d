"""The byte pre-check of samples (core/cdr_check.py) gives the full path's verdict (issue 11).

The bytes are real CDR, serialized by the rmw (``rclpy.serialization``); the full path is
what the identifier does with a typed message: deserialize, the node's cheap checks
(:func:`~ebf_identifier.core.admission.check_early` on the message's arrays), the
conversion to a core sample (``sample_from_msg``) and the core's admission (``update``).
"""

import struct

import numpy as np
import pytest
from ebf_identifier_msgs.msg import PlantSample
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message

from ebf_identifier.ros.conversions import sample_from_msg
from ebf_identifier.ros.conversions import stamp_from_ns
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.admission import check_early
from ebf_identifier.io.cdr import parse
from ebf_identifier.io.cdr import precheck
from ebf_identifier.io.cdr import read_sample
from ebf_identifier.io.cdr import serialize
from ebf_identifier.nodes.sample_reader import decode_sample
from ebf_identifier.nodes.sample_reader import record_of
from ebf_identifier.io.scenario_file import load_scenario
from tests.unit.test_hostile_inputs import SAMPLES
from tests.unit.test_hostile_inputs import _stamp
from tests.unit.test_hostile_inputs import _vector

RUN = 0x1234_5678_9ABC_DEF0
#: Cases beyond the corpus: what only a message carries (run id, x_abs / u_abs).
EXTRA = [
    {'id': 'foreign-run', 'before': 2, 'run_id': RUN + 1,
     'sample': {'index': 2, 't_ns': 'dt*2', 'x': [0.0, 0.0], 'u': [0.4]}},
    {'id': 'no-run-id', 'before': 2, 'run_id': 0,
     'sample': {'index': 2, 't_ns': 'dt*2', 'x': [0.0, 0.0], 'u': [0.4]}},
    {'id': 'x_abs-too-long', 'before': 2, 'x_abs': [0.0] * 1000,
     'sample': {'index': 2, 't_ns': 'dt*2', 'x': [0.0, 0.0], 'u': [0.4]}},
    {'id': 'u_abs-empty', 'before': 2, 'u_abs': [],
     'sample': {'index': 2, 't_ns': 'dt*2', 'x': [0.0, 0.0], 'u': [0.4]}},
    {'id': 'nan-and-bad-x_abs', 'before': 2, 'x_abs': [1.0],
     'sample': {'index': 2, 't_ns': 'dt*2', 'x': [float('nan'), 0.0], 'u': [0.4]}},
    {'id': 'good', 'before': 2, 'sample': SAMPLES['good'][2]},
    {'id': 'first-good', 'before': 0, 'sample': SAMPLES['good'][0]},
]
CASES = SAMPLES['cases'] + EXTRA


def _message(spec: dict, dt_ns: int, case: dict) -> PlantSample:
    msg = PlantSample()
    msg.header.frame_id = 'spring_stiffness_step'
    msg.header.stamp = stamp_from_ns(_stamp(spec, dt_ns))
    msg.index = spec['index']
    msg.x, msg.u = _vector(spec, 'x'), _vector(spec, 'u')
    msg.x_abs = case.get('x_abs', list(msg.x))
    msg.u_abs = case.get('u_abs', list(msg.u))
    msg.run_id = case.get('run_id', RUN)
    return msg


def _serialized(msg: PlantSample) -> bytes:
    """The rmw's bytes of ``msg``; beyond PlantSample's bounds (which the rmw refuses to
    serialize), :func:`~ebf_identifier.io.cdr.serialize`'s: what a publisher of the
    unbounded definition sends."""
    if max(len(msg.x), len(msg.x_abs)) <= PlantSample.MAX_STATES and \
            max(len(msg.u), len(msg.u_abs)) <= PlantSample.MAX_INPUTS:
        return serialize_message(msg)
    return serialize(msg.index, msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                     msg.header.frame_id, msg.x, msg.u, msg.x_abs, msg.u_abs, msg.run_id)


def _verdict(call) -> tuple | None:
    try:
        call()
    except SampleRejected as exc:
        return exc.reason, str(exc)
    return None


def _full_path(data: bytes, core, n: int, m: int, current_run: int) -> None:
    """What the identifier does with a typed sample (nodes/identifier.py)."""
    msg = deserialize_message(data, PlantSample)
    check_early(msg.index, np.frombuffer(msg.x), np.frombuffer(msg.u), n, m, msg.run_id,
                current_run)
    s = sample_from_msg(msg, n, m)
    core.update(s.t_ns, s.x, s.u, index=s.index)


@pytest.mark.parametrize('case', CASES, ids=[c['id'] for c in CASES])
def test_byte_check_gives_the_full_paths_verdict(case):
    scenario = load_scenario('spring_stiffness_step')
    core = scenario.make_identifier()
    n, m, dt_ns = core.config.n, core.config.m, round(scenario.dt * 1e9)
    for spec in SAMPLES['good'][:case['before']]:
        core.update(_stamp(spec, dt_ns), spec['x'], spec['u'], index=spec['index'])
    data = _serialized(_message(case['sample'], dt_ns, case))
    early = _verdict(lambda: precheck(data, n, m, RUN))
    full = _verdict(lambda: _full_path(data, core, n, m, RUN))
    if full is not None and full[0] in ('shape', 'non_finite', 'foreign_run'):
        assert early == full          # refused in the bytes, with the same reason and words
    else:
        assert early is None          # left to the full path, which decides
    if 'reason' in case:
        assert full[0] == case['reason']


@pytest.mark.parametrize('seed', range(20))
def test_parse_reads_every_field_of_a_serialized_sample(seed):
    """Any lengths and any frame_id: the layout (alignment) is the serializer's."""
    rng = np.random.default_rng(seed)
    msg = PlantSample()
    msg.header.frame_id = 'f' * int(rng.integers(0, 18))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 2**31)), 999_999_999
    msg.index, msg.run_id = int(rng.integers(0, 2**63)), int(rng.integers(0, 2**63))
    arrays = [rng.normal(size=int(rng.integers(0, 6))) for _ in range(4)]
    msg.x, msg.u, msg.x_abs, msg.u_abs = arrays
    s = parse(serialize_message(msg))
    assert (s.index, s.run_id) == (msg.index, msg.run_id)
    assert s.t_ns == msg.header.stamp.sec * 10**9 + 999_999_999
    for got, want in zip((s.x, s.u, s.x_abs, s.u_abs), arrays):
        np.testing.assert_array_equal(got, want)


def _by_hand(order: str) -> bytes:
    """stamp (1 s, 2 ns), frame_id 'ab', index 7, x = x_abs = [1.5, -2], u = u_abs = [0.25],
    run id 9, laid out as the module's docstring says, in byte order ``order``."""
    enc = b'\x00\x01\x00\x00' if order == '<' else b'\x00\x00\x00\x00'
    body = struct.pack(order + 'iII3sxQ', 1, 2, 3, b'ab', 7)     # index at 16
    for values in ([1.5, -2.0], [0.25], [1.5, -2.0], [0.25]):
        body += struct.pack(order + 'I', len(values))
        body += b'\x00' * (-len(body) % 8) + struct.pack(order + f'{len(values)}d', *values)
    return enc + body + struct.pack(order + 'Q', 9)


def test_the_layout_is_the_serializers_and_big_endian_reads_the_same():
    msg = PlantSample()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 1, 2, 'ab'
    msg.index, msg.run_id = 7, 9
    msg.x, msg.u, msg.x_abs, msg.u_abs = [1.5, -2.0], [0.25], [1.5, -2.0], [0.25]
    little = _by_hand('<')
    for data in (little, _by_hand('>')):
        assert deserialize_message(data, PlantSample) == msg     # the rmw reads it as we do
        s = parse(data)
        assert (s.index, s.t_ns, s.run_id) == (7, 10**9 + 2, 9)
        np.testing.assert_array_equal(s.x, [1.5, -2.0])
        np.testing.assert_array_equal(s.u_abs, [0.25])


@pytest.mark.parametrize('data, what', [
    (b'', 'no encapsulation header'),
    (b'\x00\x01\x00\x00' + b'\x00' * 8, 'header past the end'),
    (b'\x00\x01\x00\x00' + b'\x00' * 8 + struct.pack('<I', 2**32 - 1), 'index past the end'),
    (b'\x00\x01\x00\x00' + b'\x00' * 8 + struct.pack('<I', 1) + b'\x00' * 12
     + struct.pack('<I', 10**6), 'x past the end'),
], ids=['empty', 'short', 'huge-frame_id', 'x-beyond'])
def test_bytes_that_cannot_be_a_sample_are_refused_as_shape(data, what):
    with pytest.raises(SampleRejected, match=what) as info:
        precheck(data, 2, 1)
    assert info.value.reason == 'shape'
    with pytest.raises(RuntimeError):
        deserialize_message(data, PlantSample)


def test_other_encapsulations_are_left_to_the_full_path():
    data = bytearray(serialize_message(PlantSample()))
    data[:2] = b'\x00\x07'                      # XCDR2, little endian
    assert parse(data) is None and precheck(bytes(data), 2, 1) is None


def test_a_megabyte_x_is_refused_without_a_copy():
    data = serialize(0, 0, '', np.zeros(1 << 17), [])    # beyond PlantSample.MAX_STATES
    s = parse(data)
    assert s.x.size == 1 << 17 and not s.x.flags.owndata and not s.x.flags.writeable
    with pytest.raises(SampleRejected, match='got 131072 and 0') as info:
        precheck(data, 2, 1)
    assert info.value.reason == 'shape'


def _reference(data: bytes, n: int, m: int, current_run: int = 0):
    """The path before read_sample: pre-check, Fast CDR, the cheap checks on the message."""
    precheck(data, n, m, current_run)
    try:
        msg = deserialize_message(data, PlantSample)
    except RuntimeError:
        raise SampleRejected('shape', f'sample of {len(data)} bytes does not decode '
                             'as PlantSample (Fast CDR)') from None
    check_early(msg.index, np.frombuffer(msg.x), np.frombuffer(msg.u), n, m, msg.run_id,
                current_run, len(msg.x_abs), len(msg.u_abs))
    return record_of(msg)


def _outcome(call):
    """A rejection's (reason, words), or the record's every field, arrays as their bits."""
    try:
        r = call()
    except SampleRejected as exc:
        return exc.reason, str(exc)
    return (r.index, r.t_ns, r.run_id, r.frame_id) + tuple(
        np.asarray(a, dtype=np.float64).tobytes() for a in (r.x, r.u, r.x_abs, r.u_abs))


def _random_sample(rng, n, m, run) -> PlantSample:
    msg = PlantSample()
    names = ['spring_stiffness_step', '', 'é' * 127, 'f' * 255, 'ab\u00e9\u4e2d', 'x' * 254]
    msg.header.frame_id = names[int(rng.integers(len(names)))]
    msg.header.stamp.sec = int(rng.integers(-2**31, 2**31))
    msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
    msg.index, msg.run_id = int(rng.integers(0, 2**64, dtype=np.uint64)), run
    special = np.array([0.0, -0.0, 5e-324, 1.7976931348623157e308, np.nan, np.inf])
    msg.x = np.where(rng.random(n) < 0.1, special[rng.integers(0, 4, n)], rng.normal(size=n))
    msg.u = rng.normal(size=m)
    msg.x_abs = np.where(rng.random(n) < 0.3, special[rng.integers(0, 6, n)], rng.normal(size=n))
    msg.u_abs = rng.normal(size=m)
    return msg


@pytest.mark.parametrize('seed', range(6))
def test_one_pass_decoding_gives_what_deserializing_gives_on_good_and_mangled_bytes(seed):
    """read_sample (through the reader's decode_sample) against pre-check + Fast CDR + checks:
    the same record, bit for bit, or the same rejection, on serialized samples and on those
    bytes truncated, extended and with bytes overwritten (headers, lengths, frame_id)."""
    rng = np.random.default_rng(seed)
    fast = 0
    for trial in range(60):
        n, m = int(rng.integers(1, 7)), int(rng.integers(0, 6))
        run = int(rng.choice([0, RUN]))
        data = serialize_message(_random_sample(rng, n, m, run))
        variants = [data]
        for _ in range(8):
            b = bytearray(data)
            kind = rng.integers(4)
            if kind == 0:
                b = b[:int(rng.integers(0, len(b)))]
            elif kind == 1:
                b += bytes(rng.integers(0, 256, int(rng.integers(1, 9)), dtype=np.uint8))
            else:
                # mostly the first 40 bytes: encapsulation, stamp, frame_id length and text
                at = int(rng.integers(0, min(len(b), 40) if kind == 2 else len(b)))
                b[at] = int(rng.choice([0, 0xff, 0x80, int(rng.integers(256))]))
            variants.append(bytes(b))
        for v in variants:
            for expect in ((n, m, run), (n, m, RUN), (n + 1, m, 0)):
                got = _outcome(lambda: decode_sample(v, *expect))
                assert got == _outcome(lambda: _reference(v, *expect))
                fast += read_sample(v, *expect) is not None if len(got) > 2 else 0
    assert fast > 60          # the one-pass decoder took the good samples itself


def test_one_pass_decoding_leaves_unusual_names_to_fast_cdr():
    msg = PlantSample()
    msg.x, msg.u, msg.x_abs, msg.u_abs = [1.0, 2.0], [0.5], [1.0, 2.0], [0.5]
    msg.header.frame_id = 'abc'
    good = serialize_message(msg)
    assert read_sample(good, 2, 1).frame_id == 'abc'
    for name in (b'a\x00c\x00', b'\xff\xfe\xfd\x00', b'abcd'):     # NUL inside, not UTF-8, no NUL
        data = good[:16] + name + good[20:]
        assert read_sample(data, 2, 1) is None
        assert _outcome(lambda: decode_sample(data, 2, 1)) == \
            _outcome(lambda: _reference(data, 2, 1))
