"""The mapping file: which fields of which ROS 2 messages are the states x and inputs u.

A mapping is a ROS 2 parameter file, like a scenario (``/**: ros__parameters:``), so the
``topic_adapter`` node takes it with ``--params-file`` and ``ebf_identifier identify`` reads
the same file. Its parameters, under ``mapping.``::

    mapping:
      name: cart_pendulum
      dt: 0.01                      # s, the grid the signals are resampled onto
      staleness: 0.1                # s, a signal older than this makes no sample
      time: auto                    # auto: header.stamp where the type has one, else
                                    # the receive time; or 'receive' for every signal
      states: [p, theta, v, omega]  # names of x, in order
      inputs: [F]                   # names of u, in order
      reference: {mode: estimate, seconds: 1.0}   # or {mode: given, x_ref: [...], u_ref: [...]}
      signal:
        theta: {topic: /joint_states, type: sensor_msgs/msg/JointState, field: position[1],
                unit: rad, scale: 1.0, offset: 0.0, rule: linear}

Each signal's value is ``scale * raw + offset`` of the field at ``field`` (a path of
attribute names and indices: ``twist.twist.linear.x``, ``position[2]``, ``data[0]``).

This module is ROS-free: it parses paths (:func:`parse_path`), reads a path from any object
with attributes and sequences (:func:`read_path`: a generated message class or a decoded
bag message), checks a path against a type's fields given by a callable
(:func:`check_path`: the node asks rosidl, ``identify`` the bag's schemas) and validates
the flat parameters (:func:`mapping_from_parameters`). Every error is one
:class:`~ebf_identifier.core.errors.ConfigError` naming the parameter.
"""

from dataclasses import dataclass
import re
from typing import Callable

import numpy as np

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.schema import check_choice
from ebf_identifier.core.schema import checked_values
from ebf_identifier.core.schema import Parameter
from ebf_identifier.core.errors import ConfigError

__all__ = ['MAPPING_PARAMETERS', 'Mapping', 'RULES', 'Signal', 'TIME_SOURCES', 'check_path',
           'mapping_from_parameters', 'mapping_parameters_for', 'normalise_type', 'parse_path',
           'read_path', 'signal_parameters']

#: Resampling rules: the latest value at or before a grid time, or linear interpolation
#: between the values either side of it.
RULES = ('latest', 'linear')
#: Where a signal's time comes from: ``auto`` (header.stamp where the type has a
#: ``std_msgs/Header header``, else receive time) or ``receive`` (always receive time).
TIME_SOURCES = ('auto', 'receive')
_REFERENCE_MODES = ('given', 'estimate')

_P = Parameter
#: The fixed parameters of a mapping (each signal's below, :func:`signal_parameters`).
MAPPING_PARAMETERS: tuple[Parameter, ...] = (
    _P('mapping.name', 'string', None, 'Name of the system (frame_id of the samples)'),
    _P('mapping.description', 'string', '', 'What the system is'),
    _P('mapping.dt', 'double', None, 'Grid step the signals are resampled onto, s'),
    _P('mapping.staleness', 'double', 0.1, 'A signal whose newest value is older than this '
       'at a grid time makes no sample (counted as missed), s'),
    _P('mapping.time', 'string', 'auto', "'auto': header.stamp where the message has a "
       "header, else receive time; 'receive': receive time for every signal"),
    _P('mapping.states', 'string_array', None, 'Names of the states x, in order'),
    _P('mapping.inputs', 'string_array', None, 'Names of the inputs u, in order'),
    _P('mapping.reference.mode', 'string', 'estimate', "'given' (x_ref, u_ref below) or "
       "'estimate' (the mean over the first reference.seconds of data)"),
    _P('mapping.reference.seconds', 'double', 1.0, 'Length of the window the reference is '
       'the mean of, s (mode estimate)'),
    _P('mapping.reference.x_ref', 'double_array', [], 'Reference state, n values (mode given)'),
    _P('mapping.reference.u_ref', 'double_array', [], 'Reference input, m values (mode given)'),
)

_SIGNAL_FIELDS = (
    ('topic', 'string', None, 'Topic the value comes from, e.g. /joint_states'),
    ('type', 'string', None, 'Message type of the topic, pkg/msg/Type'),
    ('field', 'string', None, 'Field path in the message, e.g. position[1], '
     'twist.twist.linear.x'),
    ('unit', 'string', '', 'Unit of the mapped value'),
    ('scale', 'double', 1.0, 'value = scale * field + offset'),
    ('offset', 'double', 0.0, 'value = scale * field + offset'),
    ('rule', 'string', 'latest', "Resampling: 'latest' (the newest value at or before the "
     "grid time) or 'linear' (interpolated between the values either side)"),
)
_SIGNAL_PREFIX = 'mapping.signal.'

#: ROS field types that are numbers (the last step of a path must be one).
_NUMERIC = frozenset(('double', 'float', 'float64', 'float32', 'int8', 'uint8', 'int16',
                      'uint16', 'int32', 'uint32', 'int64', 'uint64', 'octet', 'byte',
                      'char', 'boolean', 'bool'))
_STEP = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)')
_INDEX = re.compile(r'\[(\d+)\]')
_SEQUENCE = re.compile(r'^sequence<\s*([^,>]+?)\s*(?:,\s*\d+\s*)?>$|^(.+?)\[\d*\]$')


def signal_parameters(name: str) -> tuple[Parameter, ...]:
    """The parameters of signal ``name``: ``mapping.signal.<name>.{topic, type, ...}``."""
    return tuple(_P(f'{_SIGNAL_PREFIX}{name}.{f}', t, d, text)
                 for f, t, d, text in _SIGNAL_FIELDS)


def mapping_parameters_for(flat: dict) -> tuple[Parameter, ...]:
    """Every parameter a mapping with these values has (the signals named by states, inputs)."""
    params = list(MAPPING_PARAMETERS)
    for key in ('mapping.states', 'mapping.inputs'):
        names = flat.get(key)
        if isinstance(names, (list, tuple)):
            for n in names:
                if isinstance(n, str):
                    params += signal_parameters(n)
    return tuple(params)


def parse_path(path: str) -> tuple:
    """A field path as steps: ``'pose.position[2]'`` -> ``('pose', 'position', 2)``.

    :raises ValueError: not a path of names and ``[index]`` (the message says where).
    """
    if not isinstance(path, str) or not path:
        raise ValueError(f'expected a field path such as twist.twist.linear.x or data[0], '
                         f'got {path!r}')
    steps = []
    for part in path.split('.'):
        match = _STEP.fullmatch(part)
        if not match:
            raise ValueError(f'{path!r} is not a field path (names and [index], such as '
                             f'pose.position.x or data[0]): bad part {part!r}')
        steps.append(match.group(1))
        steps += [int(i) for i in _INDEX.findall(match.group(2))]
    return tuple(steps)


def read_path(msg, steps: tuple) -> float:
    """The number at ``steps`` (:func:`parse_path`) in ``msg``, as a float.

    Works on any object with attributes and sequences (rclpy messages, decoded bag messages).

    :raises LookupError: a field that is missing or an index beyond the sequence's length
        (the message names the step).
    """
    value = msg
    for step in steps:
        if isinstance(step, int):
            try:
                value = value[step]
            except (IndexError, TypeError):
                raise LookupError(f'index [{step}] is beyond the length '
                                  f'{_length(value)}') from None
        else:
            try:
                value = getattr(value, step)
            except AttributeError:
                raise LookupError(f'no field {step!r}') from None
    return float(value)


def _length(value) -> str:
    try:
        return str(len(value))
    except TypeError:
        return f'(not a sequence: {type(value).__name__})'


def normalise_type(name: str) -> str:
    """``'pkg/Type'`` or ``'pkg/msg/Type'`` -> ``'pkg/msg/Type'`` (as rosbag2 names types)."""
    parts = name.split('/')
    if len(parts) == 2 and all(parts):
        return f'{parts[0]}/msg/{parts[1]}'
    if len(parts) == 3 and all(parts):
        return name
    raise ValueError(f'{name!r} is not a message type name (pkg/msg/Type)')


def _element(field_type: str) -> str | None:
    """The element type of a sequence or array field type, or None if it is neither."""
    match = _SEQUENCE.match(field_type.strip())
    if not match:
        return None
    return (match.group(1) or match.group(2)).strip()


def check_path(type_name: str, path: str, fields_of: Callable[[str], dict]) -> None:
    """Refuse ``path`` unless it leads to a number in messages of type ``type_name``.

    :param fields_of: ``fields_of('pkg/msg/Type') -> {field: field type}``, field types as
        rosidl writes them (``'double'``, ``'sequence<double>'``, ``'double[3]'``,
        ``'geometry_msgs/Twist'``); raises :class:`LookupError` for an unknown type.
    :raises ValueError: one line naming the path, the bad step and the fields of the type
        there; or naming the type that cannot be found.
    """
    steps = parse_path(path)
    current = normalise_type(type_name)
    done = ''
    field_type = current
    for i, step in enumerate(steps):
        if isinstance(step, int):
            element = _element(field_type)
            if element is None:
                raise ValueError(f'field path {path!r}: {done} is {field_type}, not an array '
                                 f'or sequence, so [{step}] is not valid')
            field_type = element
            done += f'[{step}]'
            continue
        if field_type.strip() in _NUMERIC or _element(field_type) is not None:
            raise ValueError(f'field path {path!r}: {done} is {field_type}, it has no field '
                             f'{step!r}')
        try:
            current = normalise_type(field_type)
            fields = fields_of(current)
        except (LookupError, ValueError):
            raise ValueError(f'message type {field_type} cannot be found (field path '
                             f'{path!r})') from None
        if step not in fields:
            raise ValueError(f'field path {path!r}: {current} has no field {step!r}; its '
                             f'fields: {", ".join(fields) or "(none)"}')
        field_type = fields[step]
        done = f'{done}.{step}' if done else step
    if field_type.strip() not in _NUMERIC:
        kind = 'an array (add an [index])' if _element(field_type) else 'not a number'
        raise ValueError(f'field path {path!r}: {done} is {field_type}, {kind}')


@dataclass(frozen=True, kw_only=True)
class Signal:
    """One state or input: where its value comes from and how it is resampled.

    :param name: the state or input's name.
    :param topic: the topic, ``/joint_states``.
    :param type: the message type, ``pkg/msg/Type``.
    :param field: the field path (:func:`parse_path`).
    :param unit: unit of the mapped value.
    :param scale: value = ``scale * field + offset``.
    :param offset: as ``scale``, in the unit of the value.
    :param rule: one of :data:`RULES`.
    """

    name: str
    topic: str
    type: str
    field: str
    unit: str = ''
    scale: float = 1.0
    offset: float = 0.0
    rule: str = 'latest'

    @property
    def steps(self) -> tuple:
        """The parsed field path."""
        return parse_path(self.field)

    def value(self, msg) -> float:
        """The mapped value of this signal in ``msg``: ``scale * field + offset``."""
        return self.scale * read_path(msg, self.steps) + self.offset


@dataclass(frozen=True, kw_only=True)
class Mapping:
    """A validated mapping: the states and inputs, the grid, staleness and reference.

    :param dt_ns: the grid step, whole ns (``mapping.dt`` converted once,
        :mod:`~ebf_identifier.core.clock`); :attr:`dt` is it in s.
    :param x_ref: (n,) given reference state, or None (estimated from the first
        ``reference_seconds`` of data).
    :param u_ref: (m,) as ``x_ref``.
    """

    name: str
    description: str
    dt_ns: int
    staleness: float
    time: str
    states: tuple[Signal, ...]
    inputs: tuple[Signal, ...]
    reference_seconds: float
    x_ref: np.ndarray | None
    u_ref: np.ndarray | None
    parameters: dict

    #: numbers of states and of inputs
    n = property(lambda self: len(self.states), doc='Number of states.')
    m = property(lambda self: len(self.inputs), doc='Number of inputs.')

    @property
    def dt(self) -> float:
        """The grid step, s (:func:`~ebf_identifier.core.clock.seconds` of ``dt_ns``)."""
        return seconds(self.dt_ns)

    @property
    def signals(self) -> tuple[Signal, ...]:
        """States then inputs."""
        return self.states + self.inputs

    @property
    def topics(self) -> dict[str, str]:
        """``{topic: type}`` of every mapped topic."""
        return {s.topic: s.type for s in self.signals}

    def check_fields(self, fields_of: Callable[[str], dict]) -> None:
        """Check every signal's path with :func:`check_path`.

        :raises ConfigError: naming the signal's ``field`` or ``type`` parameter.
        """
        for s in self.signals:
            try:
                check_path(s.type, s.field, fields_of)
            except ValueError as exc:
                what = 'type' if 'cannot be found' in str(exc) else 'field'
                raise ConfigError(str(exc), parameter=f'{_SIGNAL_PREFIX}{s.name}.{what}') \
                    from None


def _positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f'expected a finite number > 0, got {value!r}', parameter=name)


def mapping_from_parameters(flat: dict) -> Mapping:
    """Validate flat mapping parameters (``{'mapping.dt': 0.01, ...}``) into a :class:`Mapping`.

    :raises ConfigError: unknown, missing or mistyped parameter, a bad value, naming it.
    """
    for key in ('mapping.states', 'mapping.inputs'):
        if key in flat and isinstance(flat[key], (list, tuple)) and not flat[key]:
            raise ConfigError('expected at least one name, got []', parameter=key)
    listed = [n for key in ('mapping.states', 'mapping.inputs')
              if isinstance(flat.get(key), (list, tuple)) for n in flat[key]]
    twice = sorted({str(n) for n in listed if listed.count(n) > 1})
    if twice:
        raise ConfigError(f'expected distinct names, got {twice} twice',
                          parameter='mapping.states, mapping.inputs')
    schema = {p.name: p for p in mapping_parameters_for(flat)}
    unknown = sorted(k for k in set(flat) - set(schema))
    if unknown:
        raise ConfigError(f'unknown parameter(s) {unknown} (a signal needs its name in '
                          'mapping.states or mapping.inputs)')
    values = checked_values(flat, schema.values())
    _positive('mapping.dt', values['mapping.dt'])
    try:
        step = dt_ns(values['mapping.dt'])
    except ValueError:
        raise ConfigError(f'expected at least 1 ns, got {values["mapping.dt"]!r} s',
                          parameter='mapping.dt') from None
    _positive('mapping.staleness', values['mapping.staleness'])
    check_choice('mapping.time', values['mapping.time'], TIME_SOURCES)
    check_choice('mapping.reference.mode', values['mapping.reference.mode'], _REFERENCE_MODES)
    names = values['mapping.states'] + values['mapping.inputs']
    signals = {}
    for n in names:
        p = f'{_SIGNAL_PREFIX}{n}.'
        check_choice(p + 'rule', values[p + 'rule'], RULES)
        for key in ('scale', 'offset'):
            if not np.isfinite(values[p + key]):
                raise ConfigError(f'expected a finite number, got {values[p + key]!r}',
                                  parameter=p + key)
        try:
            kind = normalise_type(values[p + 'type'])
            parse_path(values[p + 'field'])
        except ValueError as exc:
            key = 'type' if 'type name' in str(exc) else 'field'
            raise ConfigError(str(exc), parameter=p + key) from None
        if not values[p + 'topic'].startswith('/'):
            raise ConfigError(f'expected an absolute topic name such as /joint_states, got '
                              f'{values[p + "topic"]!r}', parameter=p + 'topic')
        signals[n] = Signal(name=n, topic=values[p + 'topic'], type=kind,
                            field=values[p + 'field'], unit=values[p + 'unit'],
                            scale=values[p + 'scale'], offset=values[p + 'offset'],
                            rule=values[p + 'rule'])
    kinds = {}
    for s in signals.values():
        if kinds.setdefault(s.topic, s.type) != s.type:
            raise ConfigError(f'topic {s.topic} is given two types, {kinds[s.topic]} and '
                              f'{s.type}', parameter=f'{_SIGNAL_PREFIX}{s.name}.type')
    n, m = len(values['mapping.states']), len(values['mapping.inputs'])
    x_ref = u_ref = None
    if values['mapping.reference.mode'] == 'given':
        x_ref = _reference(values, 'mapping.reference.x_ref', n)
        u_ref = _reference(values, 'mapping.reference.u_ref', m)
    else:
        _positive('mapping.reference.seconds', values['mapping.reference.seconds'])
    return Mapping(
        name=values['mapping.name'], description=values['mapping.description'],
        dt_ns=step, staleness=values['mapping.staleness'],
        time=values['mapping.time'],
        states=tuple(signals[k] for k in values['mapping.states']),
        inputs=tuple(signals[k] for k in values['mapping.inputs']),
        reference_seconds=values['mapping.reference.seconds'], x_ref=x_ref, u_ref=u_ref,
        parameters=values)


def _reference(values: dict, key: str, size: int) -> np.ndarray:
    ref = np.array(values[key], dtype=float)
    if ref.shape != (size,) or not np.isfinite(ref).all():
        raise ConfigError(f'expected {size} finite values (reference.mode given), got '
                          f'{values[key]!r}', parameter=key)
    ref.setflags(write=False)
    return ref
