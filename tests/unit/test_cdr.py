"""Samples and estimates written as CDR from numpy (ebf_identifier/io/cdr.py) are rclpy's bytes.

The reference is ``rclpy.serialization.serialize_message`` of the message the conversions
build (``sample_msg``, ``estimate_msg``): what the nodes published before they published
bytes. Fast CDR leaves the alignment padding as it finds it in memory (it differs from one
call to the next), so the padding is compared as zeros on our side and masked on rclpy's;
every other byte must be equal. rclpy also reports a few bytes of slack after a message
with empty sequences; the message itself ends where ours does.
"""

import numpy as np
import pytest
from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantSample
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message

from ebf_identifier.io.cdr import read_index
from ebf_identifier.io.cdr import Template
from ebf_identifier.ros.conversions import estimate_cdr
from ebf_identifier.ros.conversions import estimate_msg
from ebf_identifier.ros.conversions import sample_cdr
from ebf_identifier.ros.conversions import sample_msg
from ebf_identifier.io.cdr import parse
from ebf_identifier.core.estimate import Estimate
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.simulate import PlantSample as CoreSample
from ebf_identifier.graph.monitor import RawMessages

#: values a float64 field must carry bit for bit
SPECIAL = [float('nan'), -0.0, 0.0, float('inf'), -float('inf'), 5e-324, -1.7976931348623157e308]
#: the largest value of each integer field of the estimate
LARGEST = {'index': 2 ** 64 - 1, 'gains_revision': 2 ** 32 - 1, 'samples_missed': 2 ** 64 - 1,
           'step_halvings': 2 ** 64 - 1, 'step_doublings': 2 ** 64 - 1}
NAMES = ['ebf_sinusoid', '', 'a', 'ünïcode-ß', 'x' * 255]
SHAPES = [(4, 3), (2, 1), (1, 0), (1, 1), (6, 5), (3, 0)]


def _values(rng, shape) -> np.ndarray:
    """Random float64 values, some of them special, some very large or tiny."""
    values = rng.normal(size=shape) * 10.0 ** rng.integers(-300, 300, size=shape)  # finite
    flat = values.reshape(-1)
    if flat.size:
        k = rng.integers(0, flat.size + 1)
        flat[rng.choice(flat.size, k, replace=True)] = rng.choice(SPECIAL, k)
    return values


def _estimate(rng, n, m, largest=False) -> Estimate:
    values = {}
    for spec in FIELDS:
        if spec.shape != 'scalar':
            values[spec.name] = _values(rng, spec.dims(n, m))
        elif spec.name == 't_ns':
            values[spec.name] = int(rng.integers(0, 2 ** 31 * 10 ** 9))   # int32 s
        elif spec.dtype is int:
            top = LARGEST.get(spec.name, 2 ** 31)
            values[spec.name] = top if largest else int(rng.integers(0, min(top, 2 ** 62)))
        else:
            values[spec.name] = float(rng.choice(SPECIAL + [float(rng.normal())]))
    return Estimate(**values, method=str(rng.choice(['lyapunov', 'rls', 'kalman', ''])))


def _masked(theirs: bytes, ours: bytes, template: Template) -> bytes:
    """rclpy's bytes cut to our length, with our padding's places zeroed."""
    out = bytearray(theirs[:len(ours)])
    for offset, length in template.padding:
        out[offset:offset + length] = bytes(length)
    return bytes(out)


def _assert_same(theirs: bytes, ours: bytes, template: Template, msg_class) -> None:
    assert template.size == len(ours)
    assert len(theirs) >= len(ours)
    assert _masked(theirs, ours, template) == ours
    assert all(ours[o:o + k] == bytes(k) for o, k in template.padding)
    # and rclpy reads ours as the same message: serialized again, the same bytes
    again = serialize_message(deserialize_message(ours, msg_class))
    assert _masked(again, ours, template) == ours


def _estimate_template(est: Estimate, frame_id: str) -> Template:
    counts = {s.msg: int(np.prod(s.dims(est.n, est.m))) for s in FIELDS if s.shape != 'scalar'}
    return Template(IdentifierEstimate, {'header.frame_id': frame_id, 'method': est.method},
                    counts)


@pytest.mark.parametrize('n, m', SHAPES, ids=[f'n{n}-m{m}' for n, m in SHAPES])
@pytest.mark.parametrize('frame_id', NAMES, ids=['name', 'empty', 'one', 'unicode', 'long'])
def test_estimate_bytes_are_rclpys(n, m, frame_id):
    rng = np.random.default_rng([n, m, len(frame_id)])
    for k in range(20):
        est = _estimate(rng, n, m, largest=k == 0)
        ours = estimate_cdr(est, frame_id)
        theirs = serialize_message(estimate_msg(est, frame_id))
        _assert_same(theirs, ours, _estimate_template(est, frame_id), IdentifierEstimate)
        if m > 0:            # no slack after a message without empty sequences
            assert len(theirs) == len(ours)
        assert read_index(ours) == est.index


@pytest.mark.parametrize('n, m', SHAPES, ids=[f'n{n}-m{m}' for n, m in SHAPES])
@pytest.mark.parametrize('frame_id', NAMES, ids=['name', 'empty', 'one', 'unicode', 'long'])
def test_sample_bytes_are_rclpys(n, m, frame_id):
    rng = np.random.default_rng([n, m, len(frame_id), 1])
    template = Template(PlantSample, {'header.frame_id': frame_id},
                        {'x': n, 'u': m, 'x_abs': n, 'u_abs': m})
    for k in range(20):
        sample = CoreSample(index=2 ** 64 - 1 if k == 0 else int(rng.integers(0, 2 ** 62)),
                            t_ns=int(rng.integers(0, 2 ** 31 * 10 ** 9)), x=_values(rng, n),
                            u=_values(rng, m), x_abs=_values(rng, n), u_abs=_values(rng, m))
        run_id = 2 ** 64 - 1 if k == 1 else int(rng.integers(0, 2 ** 62))
        ours = sample_cdr(sample, frame_id, run_id)
        theirs = serialize_message(sample_msg(sample, frame_id, run_id))
        _assert_same(theirs, ours, template, PlantSample)
        # the identifier's byte pre-check reads the same sample
        view = parse(ours)
        assert (view.index, view.t_ns, view.run_id) == (sample.index, sample.t_ns, run_id)
        for name in ('x', 'u', 'x_abs', 'u_abs'):
            assert view.__getattribute__(name).tobytes() == np.asarray(
                getattr(sample, name), dtype='<f8').tobytes()
        assert read_index(ours) == sample.index


def test_a_template_refuses_arrays_of_other_lengths():
    rng = np.random.default_rng(3)
    est = _estimate(rng, 4, 3)
    template = _estimate_template(est, 'frame')
    values = {name: 0 for name in template.scalar_names}
    values.update({name: np.zeros(1) for name in template.array_names})
    with pytest.raises(ValueError, match='the template has'):
        template.serialize(values)


def test_an_estimate_whose_arrays_disagree_with_its_shape_is_refused():
    rng = np.random.default_rng(4)
    est = _estimate(rng, 4, 3)
    bad = Estimate(**{**est.__dict__, 'y': np.zeros(5)})
    with pytest.raises(ValueError, match='the template has'):
        estimate_cdr(bad, 'frame')


def test_read_index_refuses_what_is_no_message():
    assert read_index(b'') is None
    assert read_index(b'\x00\x01\x00\x00' + bytes(8)) is None          # no frame_id length
    assert read_index(b'\x07\x07\x00\x00' + bytes(40)) is None         # not classic CDR
    data = serialize_message(PlantSample(index=12))
    assert read_index(data) == 12
    assert read_index(data[:16]) is None                                # cut before the index


def test_raw_messages_deserialize_on_demand_as_rclpy_takes_them():
    rng = np.random.default_rng(5)
    raw = RawMessages(IdentifierEstimate)
    ests = [_estimate(rng, 2, 1) for _ in range(5)]
    for k, est in enumerate(ests):
        raw.put(k, estimate_cdr(est, 'frame'))
    raw.put(2, estimate_cdr(ests[4], 'frame'))        # the same index again: the later one
    assert len(raw) == 5 and sorted(raw) == [0, 1, 2, 3, 4] and 3 in raw and 9 not in raw
    assert raw.get(9) is None
    for k in range(5):
        msg = raw[k]
        assert isinstance(msg, IdentifierEstimate)
        assert raw[k] is msg                          # deserialized once
        est = ests[4 if k == 2 else k]
        ours = estimate_cdr(est, 'frame')
        assert _masked(serialize_message(msg), ours, _estimate_template(est, 'frame')) == ours
