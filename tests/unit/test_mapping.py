"""The mapping file (core.mapping) and the resampling onto the grid (core.resample), ROS-free.

Messages here are plain objects with attributes and lists, as a decoded bag message is; the
integration tests (test_topic_adapter) send real ROS messages.
"""

from types import SimpleNamespace as NS

import numpy as np
import pytest

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import NS_PER_S
from ebf_identifier.core.mapping import check_path
from ebf_identifier.core.mapping import mapping_from_parameters
from ebf_identifier.core.mapping import parse_path
from ebf_identifier.core.mapping import read_path
from ebf_identifier.core.resample import Reference
from ebf_identifier.core.resample import Resampler
from ebf_identifier.core.errors import ConfigError

#: field types as rosidl's get_fields_and_field_types() gives them
TYPES = {
    'nav_msgs/msg/Odometry': {'header': 'std_msgs/Header', 'child_frame_id': 'string',
                              'pose': 'geometry_msgs/PoseWithCovariance',
                              'twist': 'geometry_msgs/TwistWithCovariance'},
    'geometry_msgs/msg/TwistWithCovariance': {'twist': 'geometry_msgs/Twist',
                                              'covariance': 'double[36]'},
    'geometry_msgs/msg/PoseWithCovariance': {'pose': 'geometry_msgs/Pose',
                                             'covariance': 'double[36]'},
    'geometry_msgs/msg/Twist': {'linear': 'geometry_msgs/Vector3',
                                'angular': 'geometry_msgs/Vector3'},
    'geometry_msgs/msg/Vector3': {'x': 'double', 'y': 'double', 'z': 'double'},
    'std_msgs/msg/Header': {'stamp': 'builtin_interfaces/Time', 'frame_id': 'string'},
    'sensor_msgs/msg/JointState': {'header': 'std_msgs/Header', 'name': 'sequence<string>',
                                   'position': 'sequence<double>',
                                   'velocity': 'sequence<double>',
                                   'effort': 'sequence<double>'},
    'std_msgs/msg/Float64MultiArray': {'layout': 'std_msgs/MultiArrayLayout',
                                       'data': 'sequence<double>'},
}


def fields_of(name):
    return TYPES[name]


def base(**signals):
    flat = {'mapping.name': 'rig', 'mapping.dt': 0.01, 'mapping.states': ['v', 'theta'],
            'mapping.inputs': ['F'],
            'mapping.signal.v.topic': '/odom', 'mapping.signal.v.type': 'nav_msgs/msg/Odometry',
            'mapping.signal.v.field': 'twist.twist.linear.x', 'mapping.signal.v.unit': 'm/s',
            'mapping.signal.theta.topic': '/joint_states',
            'mapping.signal.theta.type': 'sensor_msgs/msg/JointState',
            'mapping.signal.theta.field': 'position[1]',
            'mapping.signal.theta.scale': 2.0, 'mapping.signal.theta.offset': -0.5,
            'mapping.signal.F.topic': '/u', 'mapping.signal.F.type': 'std_msgs/Float64MultiArray',
            'mapping.signal.F.field': 'data[0]'}
    flat.update(signals)
    return flat


# ------------------------------------------------------------------ paths and values
@pytest.mark.parametrize('path, steps', [
    ('twist.twist.linear.x', ('twist', 'twist', 'linear', 'x')),
    ('position[2]', ('position', 2)),
    ('data[0]', ('data', 0)),
    ('a[1][2].b', ('a', 1, 2, 'b')),
], ids=['nested', 'array', 'data', 'twice'])
def test_parse_path(path, steps):
    assert parse_path(path) == steps


@pytest.mark.parametrize('path', ['', 'a..b', 'a[x]', '1a', 'a[-1]', 'a b'])
def test_parse_path_refuses_what_is_not_a_path(path):
    with pytest.raises(ValueError, match='field path'):
        parse_path(path)


def test_mapped_values_are_the_values_sent_scaled_and_offset():
    mapping = mapping_from_parameters(base())
    odom = NS(twist=NS(twist=NS(linear=NS(x=3.25, y=0.0, z=0.0))))
    joints = NS(position=[0.1, 0.7, 9.0])
    u = NS(data=[-4.5])
    v, theta, F = mapping.signals
    assert v.value(odom) == 3.25                         # nested message fields
    assert theta.value(joints) == 2.0 * 0.7 - 0.5        # an array, scale and offset
    assert F.value(u) == -4.5
    assert mapping.topics == {'/odom': 'nav_msgs/msg/Odometry',
                              '/joint_states': 'sensor_msgs/msg/JointState',
                              '/u': 'std_msgs/msg/Float64MultiArray'}   # pkg/Type normalised


def test_reading_beyond_a_sequence_names_the_index():
    with pytest.raises(LookupError, match=r'index \[1\] is beyond the length 1'):
        read_path(NS(position=[0.0]), ('position', 1))


# ------------------------------------------------------------------ field checks
def test_a_valid_mapping_passes_the_field_check():
    mapping_from_parameters(base()).check_fields(fields_of)


@pytest.mark.parametrize('key, value, match', [
    ('mapping.signal.v.field', 'twist.twist.linear.q',
     r"^mapping.signal.v.field: field path 'twist.twist.linear.q': geometry_msgs/msg/Vector3 "
     r"has no field 'q'; its fields: x, y, z$"),
    ('mapping.signal.v.field', 'twist.twist',
     r"twist.twist is geometry_msgs/Twist, not a number$"),
    ('mapping.signal.theta.field', 'position',
     r"position is sequence<double>, an array \(add an \[index\]\)$"),
    ('mapping.signal.theta.field', 'header[0]',
     r"header is std_msgs/Header, not an array or sequence"),
    ('mapping.signal.theta.field', 'positions[0]',
     r"sensor_msgs/msg/JointState has no field 'positions'; its fields: header, name, "
     r"position, velocity, effort$"),
    ('mapping.signal.F.type', 'my_pkg/msg/Thrust',
     r"^mapping.signal.F.type: message type my_pkg/msg/Thrust cannot be found"),
], ids=['unknown_leaf', 'not_a_number', 'array_without_index', 'index_on_message',
        'unknown_field', 'unknown_type'])
def test_a_wrong_field_path_is_one_line_naming_it_and_the_valid_fields(key, value, match):
    mapping = mapping_from_parameters(base(**{key: value}))
    with pytest.raises(ConfigError, match=match) as info:
        mapping.check_fields(fields_of)
    assert '\n' not in str(info.value)


def test_check_path_on_a_nested_type_that_cannot_be_found():
    with pytest.raises(ValueError, match='message type std_msgs/MultiArrayLayout cannot be '
                                         'found'):
        check_path('std_msgs/msg/Float64MultiArray', 'layout.data_offset', fields_of)


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize('change, match', [
    ({'mapping.dt': 0.0}, r'^mapping.dt: expected a finite number > 0, got 0.0$'),
    ({'mapping.dt': 1}, r'^mapping.dt: expected a float \(write integers as floats'),
    ({'mapping.staleness': -1.0}, r'^mapping.staleness: expected a finite number > 0'),
    ({'mapping.time': 'gps'}, r"^mapping.time: expected one of \['auto', 'receive'\]"),
    ({'mapping.signal.F.rule': 'cubic'}, r"^mapping.signal.F.rule: expected one of "
                                         r"\['latest', 'linear'\], got 'cubic'$"),
    ({'mapping.signal.F.field': 'data[x]'}, r"^mapping.signal.F.field: 'data\[x\]' is not a "
                                            r"field path"),
    ({'mapping.signal.F.type': 'Float64'}, r"^mapping.signal.F.type: 'Float64' is not a "
                                           r"message type name"),
    ({'mapping.signal.F.topic': 'u'}, r"^mapping.signal.F.topic: expected an absolute topic"),
    ({'mapping.signal.F.scale': float('nan')}, r'^mapping.signal.F.scale: expected a finite'),
    ({'mapping.signal.G.topic': '/g'}, r"unknown parameter\(s\) \['mapping.signal.G.topic'\]"),
    ({'mapping.inputs': []}, r'^mapping.inputs: expected at least one name'),
    ({'mapping.inputs': ['v']}, r"^mapping.states, mapping.inputs: expected distinct names, "
                                r"got \['v'\] twice$"),
    ({'mapping.signal.F.topic': '/odom'}, r'^mapping.signal.F.type: topic /odom is given two '
                                          r'types'),
    ({'mapping.reference.mode': 'given', 'mapping.reference.x_ref': [0.0]},
     r'^mapping.reference.x_ref: expected 2 finite values'),
    ({'mapping.reference.seconds': 0.0}, r'^mapping.reference.seconds: expected a finite'),
], ids=['dt_zero', 'dt_integer', 'staleness', 'time', 'rule', 'path_syntax', 'type_name',
        'topic', 'scale_nan', 'unknown_signal', 'no_inputs', 'twice', 'two_types', 'x_ref',
        'seconds'])
def test_bad_mappings_are_one_line_naming_the_parameter(change, match):
    with pytest.raises(ConfigError, match=match) as info:
        mapping_from_parameters(base(**change))
    assert '\n' not in str(info.value)


def test_a_missing_signal_parameter_is_named():
    flat = base()
    del flat['mapping.signal.theta.field']
    with pytest.raises(ConfigError, match=r'^mapping.signal.theta.field: missing'):
        mapping_from_parameters(flat)


def test_given_reference():
    m = mapping_from_parameters(base(**{'mapping.reference.mode': 'given',
                                        'mapping.reference.x_ref': [1.0, 2.0],
                                        'mapping.reference.u_ref': [3.0]}))
    assert m.x_ref.tolist() == [1.0, 2.0] and m.u_ref.tolist() == [3.0]


# ------------------------------------------------------------------ resampling
MS = NS_PER_S // 1000


def test_latest_takes_the_newest_value_at_or_before_the_grid_time():
    r = Resampler(['a'], ['latest'], dt_ns=dt_ns(0.01), staleness=0.1)
    for t_ms, v in [(0, 0.0), (7, 7.0), (13, 13.0), (21, 21.0)]:
        r.add('a', t_ms * MS, v)
    points = r.ready()
    assert [(p.t_ns, p.values.tolist()) for p in points] == [
        (0, [0.0]), (10 * MS, [7.0]), (20 * MS, [13.0])]
    assert [p.index for p in points] == [0, 1, 2]


def test_linear_interpolates_between_the_values_either_side():
    r = Resampler(['a'], ['linear'], dt_ns=dt_ns(0.01), staleness=0.1)
    for t_ms in (0, 7, 13, 21, 40):
        r.add('a', t_ms * MS, 2.0 * t_ms)      # a ramp: interpolation is exact
    points = r.ready()
    assert [p.values[0] for p in points] == pytest.approx([0.0, 20.0, 40.0, 60.0, 80.0])


def test_the_grid_starts_once_every_signal_has_a_value():
    r = Resampler(['a', 'b'], ['latest', 'latest'], dt_ns=dt_ns(0.01), staleness=0.1)
    r.add('a', 1 * MS, 1.0)
    r.add('a', 11 * MS, 2.0)
    assert r.ready() == []
    r.add('b', 25 * MS, 5.0)
    assert r.t0_ns == 30 * MS                   # first grid time after b's first stamp
    r.add('a', 31 * MS, 3.0)
    r.add('b', 35 * MS, 6.0)
    (p,) = r.ready()
    assert (p.index, p.t_ns, p.source_ns, p.values.tolist()) == (0, 0, 30 * MS, [2.0, 5.0])


def test_a_stale_signal_makes_no_sample_and_is_counted_with_its_name():
    r = Resampler(['a', 'b'], ['latest', 'linear'], dt_ns=dt_ns(0.01), staleness=0.025)
    r.add('a', 0, 0.0)
    r.add('b', 0, 0.0)
    for t_ms in range(10, 110, 10):             # b stops after t = 0
        r.add('a', t_ms * MS, float(t_ms))
    points = r.ready()
    # b is within 25 ms until 20 ms; linear also needs a later value, which never comes
    assert points[0].values.tolist() == [0.0, 0.0]
    missed = [p for p in points if p.values is None]
    assert missed and all(p.reason == 'stale: b' for p in missed)
    assert r.missed == {'b': len(missed)} and r.samples == len(points) - len(missed)
    # a signal that stopped does not hold the others up: decided up to newest - staleness
    assert points[-1].source_ns <= 100 * MS - 25 * MS


def test_a_gap_longer_than_the_staleness_is_missed_and_the_signal_recovers():
    r = Resampler(['a'], ['latest'], dt_ns=dt_ns(0.01), staleness=0.015)
    for t_ms in (0, 10, 20, 60, 70):
        r.add('a', t_ms * MS, float(t_ms))
    points = r.ready()
    assert [None if p.values is None else p.values[0] for p in points] == [
        0.0, 10.0, 20.0, 20.0, None, None, 60.0, 70.0]


def test_stamps_that_do_not_increase_are_dropped_and_counted():
    r = Resampler(['a'], ['latest'], dt_ns=dt_ns(0.01), staleness=0.1)
    r.add('a', 10 * MS, 1.0)
    r.add('a', 10 * MS, 2.0)
    r.add('a', 5 * MS, 3.0)
    assert r.dropped == {'a': 2}


def test_now_decides_grid_times_when_every_signal_is_silent():
    r = Resampler(['a'], ['latest'], dt_ns=dt_ns(0.01), staleness=0.02)
    r.add('a', 0, 1.0)
    assert len(r.ready()) == 1
    points = r.ready(now_ns=100 * MS)
    assert [p.values is None for p in points] == [False, False, True, True, True, True, True]


def test_reference_is_the_mean_of_the_first_seconds_and_held_samples_come_out():
    r = Resampler(['x', 'u'], ['latest', 'latest'], dt_ns=dt_ns(0.1), staleness=0.5)
    ref = Reference(1, seconds=0.3)
    out = []
    for k in range(8):
        r.add('x', k * 100 * MS, 10.0 + k)
        r.add('u', k * 100 * MS, 2.0)
        for p in r.ready():
            out += ref.push(p)
    assert ref.x_ref.tolist() == [np.mean([10.0, 11.0, 12.0])] and ref.u_ref.tolist() == [2.0]
    assert [o[0].index for o in out] == list(range(8))
    assert [o[3][0] for o in out] == pytest.approx([k - 1.0 for k in range(8)])


def test_a_given_reference_releases_every_sample_at_once():
    ref = Reference(1, x_ref=[1.0], u_ref=[0.0])
    r = Resampler(['x', 'u'], ['latest', 'latest'], dt_ns=dt_ns(0.1), staleness=0.5)
    r.add('x', 0, 4.0)
    r.add('u', 0, 1.0)
    (p,) = r.ready()
    ((_, x_abs, u_abs, x, u),) = ref.push(p)
    assert (x_abs[0], x[0], u[0]) == (4.0, 3.0, 1.0)
