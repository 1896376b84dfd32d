"""Messages <-> core objects: the one place where ROS messages meet the numpy core.

The nodes, the replay, the report and the tests all convert through this module, like
ros2_numpy's numpify/msgify. Importing it needs the message packages, not rclpy.

Time: a stamp is integer nanoseconds (:mod:`ebf_identifier.core.clock`), converted exactly
(:func:`stamp_from_ns`, :func:`ns_from_stamp`; no float on the way), so a sample's stamp
in the core, in its message, in its estimate and in a bag are one and the same integer.

The estimate conversions iterate the record's field metadata
(:data:`ebf_identifier.core.estimate.FIELDS`): a field added to the record (and the
``.msg``) is converted without a change here.
"""

import array
import functools
import os

from builtin_interfaces.msg import Time
from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier_msgs.msg import Identifiability
from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import RunStatus
from ebf_identifier_msgs.msg import SampleHeader
import numpy as np

from ebf_identifier.io.cdr import Template
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import join_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.clock import split_ns
from ebf_identifier.core.estimate import Estimate
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.identifiability import regressor_names
from ebf_identifier.core.simulate import PlantSample as CorePlantSample
from ebf_identifier.core.errors import UserError

__all__ = ['MAX_FRAME_ID', 'MAX_INPUTS', 'MAX_STATES', 'MessageError', 'check_sample_bounds',
           'description_dt_ns', 'description_msg', 'estimate_cdr', 'estimate_from_msg',
           'estimate_msg', 'identifiability_msg', 'new_run_id', 'ns_from_stamp', 'sample_cdr',
           'sample_from_msg', 'sample_msg', 'stamp_from_ns', 'status_msg']

#: the stamp is the header's, not a field of its own
_STAMP = 'header.stamp'
#: PlantSample's bounds (msg_defs/msg/PlantSample.msg, SampleHeader.msg): most states n,
#: inputs m and bytes of frame_id (UTF-8) a sample can carry
MAX_STATES = PlantSample.MAX_STATES
MAX_INPUTS = PlantSample.MAX_INPUTS
MAX_FRAME_ID = SampleHeader.MAX_FRAME_ID


class MessageError(UserError, ValueError):
    """A message whose fields disagree (e.g. an array length against n, m); one line."""


def stamp_from_ns(t_ns: int) -> Time:
    """Integer ns -> ``builtin_interfaces/Time``, exactly."""
    sec, nanosec = split_ns(t_ns)
    return Time(sec=sec, nanosec=nanosec)


def ns_from_stamp(stamp) -> int:
    """``builtin_interfaces/Time`` -> integer ns, exactly."""
    return join_ns(stamp.sec, stamp.nanosec)


def _f64(values) -> array.array:
    # from the bytes: array's one copy (a list would box every value first; the estimate's
    # ~15 arrays per sample made this a third of estimate_msg, bench/profile_identifier.py)
    return array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())


def new_run_id() -> int:
    """A new run id for ``PlantDescription.run_id`` and ``PlantSample.run_id``: 64 random
    bits, never 0 (0 is "unspecified"). A publisher draws one at every start."""
    return int.from_bytes(os.urandom(8), 'little') or 1


def check_sample_bounds(n: int, m: int, frame_id: str = '', what: str = 'a sample') -> None:
    """Refuse dimensions or a name that a ``PlantSample`` cannot carry (its bounds,
    :data:`MAX_STATES`, :data:`MAX_INPUTS`, :data:`MAX_FRAME_ID`; docs/failure.md, "Floods").

    :param what: what has these dimensions, for the message (e.g. ``'scenario spring'``).
    :raises MessageError: one line naming the value and the bound.
    """
    if n > MAX_STATES or m > MAX_INPUTS:
        raise MessageError(f'{what}: n = {n} states and m = {m} inputs, but a PlantSample '
                           f'carries at most {MAX_STATES} and {MAX_INPUTS} '
                           '(PlantSample.MAX_STATES, MAX_INPUTS)')
    size = len(frame_id.encode())
    if size > MAX_FRAME_ID:
        raise MessageError(f'{what}: name {frame_id[:40]!r}... has {size} bytes, but a '
                           f'PlantSample carries at most {MAX_FRAME_ID} '
                           '(SampleHeader.MAX_FRAME_ID)')


def sample_msg(sample, frame_id: str, run_id: int = 0) -> PlantSample:
    """A core :class:`~ebf_identifier.core.simulate.PlantSample` as a message of run
    ``run_id`` (0: unspecified).

    :raises MessageError: beyond the bounds of the message (:func:`check_sample_bounds`).
    """
    check_sample_bounds(len(sample.x), len(sample.u), frame_id,
                        f'sample {int(sample.index)}')
    msg = PlantSample()
    msg.header.stamp = stamp_from_ns(sample.t_ns)
    msg.header.frame_id = frame_id
    msg.index = int(sample.index)
    msg.run_id = int(run_id)
    msg.x = _f64(sample.x)
    msg.u = _f64(sample.u)
    msg.x_abs = _f64(sample.x_abs)
    msg.u_abs = _f64(sample.u_abs)
    return msg


_SAMPLE_ARRAYS = ('x', 'u', 'x_abs', 'u_abs')


@functools.lru_cache(maxsize=64)
def _template(msg_class, strings: tuple, counts: tuple) -> Template:
    """The CDR template (ebf_identifier.io.cdr) of a type, strings and lengths: a run has one
    or two."""
    return Template(msg_class, dict(strings), dict(counts))


def sample_cdr(sample, frame_id: str, run_id: int = 0) -> bytes:
    """:func:`sample_msg` serialized: the same bytes as ``serialize_message(sample_msg(...))``,
    written from the arrays without a Python message (:mod:`ebf_identifier.io.cdr`). Publish
    them with ``publisher.publish(bytes)``.

    :raises MessageError: beyond the bounds of the message (:func:`check_sample_bounds`).
    """
    check_sample_bounds(len(sample.x), len(sample.u), frame_id,
                        f'sample {int(sample.index)}')
    arrays = {name: getattr(sample, name) for name in _SAMPLE_ARRAYS}
    template = _template(PlantSample, (('header.frame_id', frame_id),),
                         tuple((name, len(v)) for name, v in arrays.items()))
    sec, nanosec = split_ns(sample.t_ns)
    arrays.update({'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
                   'index': int(sample.index), 'run_id': int(run_id)})
    return template.serialize(arrays)


def sample_from_msg(msg: PlantSample, n: int | None = None,
                    m: int | None = None) -> CorePlantSample:
    """A sample message as a core sample; lengths are checked before anything is converted.

    :param n: expected length of x and x_abs (default: that of x).
    :param m: expected length of u and u_abs (default: that of u).
    :raises SampleRejected: reason ``'shape'``, for x, u of other lengths than n, m, or
        x_abs, u_abs of other lengths than x, u (one line, naming the field).
    """
    nx, nu = len(msg.x), len(msg.u)
    if (n is not None and nx != n) or (m is not None and nu != m):
        raise SampleRejected('shape', f'sample {msg.index}: expected x of length {n} and u of '
                             f'length {m}, got {nx} and {nu}')
    for name, want in (('x_abs', nx), ('u_abs', nu)):
        if len(getattr(msg, name)) != want:
            raise SampleRejected('shape', f'sample {msg.index}: expected {name} of length '
                                 f'{want}, got {len(getattr(msg, name))}')
    return CorePlantSample(
        index=int(msg.index), t_ns=ns_from_stamp(msg.header.stamp),
        x_abs=np.array(msg.x_abs, dtype=float), u_abs=np.array(msg.u_abs, dtype=float),
        x=np.array(msg.x, dtype=float), u=np.array(msg.u, dtype=float))


def estimate_msg(est: Estimate, frame_id: str,
                 out: IdentifierEstimate | None = None) -> IdentifierEstimate:
    """A core :class:`~ebf_identifier.core.estimate.Estimate` as a message (its stamp
    from ``est.t_ns``).

    :param out: a message to fill instead of a new one: every field is set, so a publisher
        may fill one message for every estimate (``publish`` copies it before it returns),
        without building ~25 default fields per sample.
    """
    msg = IdentifierEstimate() if out is None else out
    msg.header.frame_id = frame_id
    msg.n, msg.m = est.n, est.m
    for spec in FIELDS:
        value = getattr(est, spec.name)
        if spec.msg == _STAMP:
            msg.header.stamp = stamp_from_ns(value)
        elif spec.shape != 'scalar':
            setattr(msg, spec.msg, _f64(value))
        else:
            setattr(msg, spec.msg, spec.dtype(value))
    msg.method = est.method
    return msg


def estimate_cdr(est: Estimate, frame_id: str) -> bytes:
    """:func:`estimate_msg` serialized: the same bytes as
    ``serialize_message(estimate_msg(est, frame_id))`` (but for the padding,
    :mod:`ebf_identifier.io.cdr`), written from the estimate's arrays without a Python message;
    publish them with ``publisher.publish(bytes)``.

    :raises ValueError: an array whose size disagrees with n, m (from H's shape).
    """
    n, m = est.n, est.m
    template, scalars, arrays = _estimate_writer(frame_id, est.method, n, m)
    sec, nanosec = split_ns(est.t_ns)
    stamp = {'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec, 'n': n, 'm': m}
    return template.pack([stamp[name] if convert is None else convert(getattr(est, name))
                          for name, convert in scalars],
                         [getattr(est, name) for name in arrays])


@functools.lru_cache(maxsize=64)
def _estimate_writer(frame_id: str, method: str, n: int, m: int) -> tuple:
    """``(template, its scalars: (stamp key, None) or (record name, dtype), its arrays:
    record names)`` of the estimates of one layout."""
    counts = {s.msg: int(np.prod(s.dims(n, m))) for s in FIELDS if s.shape != 'scalar'}
    template = Template(IdentifierEstimate, {'header.frame_id': frame_id, 'method': method},
                        counts)
    by_msg = {s.msg: s for s in FIELDS}
    scalars = tuple((by_msg[name].name, by_msg[name].dtype) if name in by_msg else (name, None)
                    for name in template.scalar_names)
    # empty arrays (m = 0) are no field of the template
    return template, scalars, tuple(by_msg[name].name for name in template.array_names)


def estimate_from_msg(msg: IdentifierEstimate) -> Estimate:
    """An estimate message as a core :class:`~ebf_identifier.core.estimate.Estimate`.

    :raises MessageError: an array whose length disagrees with n, m (one line, naming the
        field): a crafted or corrupt message never gets as far as a reshape.
    """
    n, m = int(msg.n), int(msg.m)
    for spec in FIELDS:
        if spec.shape != 'scalar':
            want = int(np.prod(spec.dims(n, m)))
            got = len(getattr(msg, spec.msg))
            if got != want:
                raise MessageError(f'estimate {msg.index}: {spec.msg} has {got} values; '
                                   f'n = {n}, m = {m} need {want}')
    values = {}
    for spec in FIELDS:
        if spec.msg == _STAMP:
            values[spec.name] = ns_from_stamp(msg.header.stamp)
        elif spec.shape != 'scalar':
            values[spec.name] = np.array(getattr(msg, spec.msg), dtype=float).reshape(
                spec.dims(n, m))
        else:
            values[spec.name] = spec.dtype(getattr(msg, spec.msg))
    # '' in a message from before the field: the identifier had only the one method
    return Estimate(**values, method=msg.method or 'lyapunov')


def description_msg(scenario, plant, run_id: int = 0) -> PlantDescription:
    """What the plant simulator simulates, for ``/ebf/plant/description``, run ``run_id``
    (:func:`new_run_id`; 0: unspecified)."""
    msg = PlantDescription()
    msg.header.stamp = stamp_from_ns(0)
    msg.header.frame_id = scenario.name
    msg.scenario = scenario.name
    msg.run_id = int(run_id)
    msg.plant = plant.name
    msg.n, msg.m = plant.n, plant.m
    msg.state_names = list(plant.state_names)
    msg.state_units = list(plant.state_units)
    msg.input_names = list(plant.input_names)
    msg.input_units = list(plant.input_units)
    msg.x_ref = _f64(plant.x_ref)
    msg.u_ref = _f64(plant.u_ref)
    # the step itself in ns; dt in s for readers of the field before dt_ns
    msg.dt_ns = int(scenario.dt_ns)
    msg.dt = seconds(msg.dt_ns)
    msg.duration = float(scenario.duration)
    msg.a = _f64(scenario.A)
    msg.b = _f64(scenario.B)
    params = plant.parameters()
    msg.parameter_names = list(params)
    msg.parameter_values = _f64([float(v) for v in params.values()])
    msg.scenario_yaml = scenario_yaml(scenario)
    return msg


def description_dt_ns(msg) -> int | None:
    """The sample step of a ``PlantDescription``, ns: its ``dt_ns``; of one from before that
    field (0, or no such attribute: a message decoded with an old bag's schema) its ``dt`` in
    whole ns (:func:`~ebf_identifier.core.clock.dt_ns`); None for no valid step (a negative
    ``dt_ns``, a ``dt`` not finite and > 0)."""
    step = int(getattr(msg, 'dt_ns', 0) or 0)
    if step:
        return step if step > 0 else None
    try:
        dt = float(msg.dt)
        return dt_ns(dt) if dt > 0 else None
    except (ValueError, TypeError, AttributeError):
        return None


def status_msg(*, node: str, state: int, samples: int, samples_total: int, t_ns: int,
               frame_id: str, message: str = '') -> RunStatus:
    """A :class:`RunStatus` message (``state`` one of ``RunStatus.STARTING`` ...), stamped
    ``t_ns``."""
    msg = RunStatus()
    msg.header.stamp = stamp_from_ns(t_ns)
    msg.header.frame_id = frame_id
    msg.node = node
    msg.state = state
    msg.samples = int(samples)
    msg.samples_total = int(samples_total)
    msg.message = message
    return msg


#: ``Identifiability`` message field -> (attribute of the core report, conversion).
_IDENTIFIABILITY = {
    'index': ('index', int), 'window_samples': ('window_samples', int),
    'window': ('window_s', float), 'regressor_rms': ('regressor_rms', _f64),
    'min_eig': ('min_eig', float), 'cond': ('cond', float),
    'row_min_eig': ('row_min_eig', _f64), 'row_cond': ('row_cond', _f64),
    'elements': ('elements', list), 'excitation': ('excitation', _f64),
    'status': ('status', lambda v: bytes(int(c) for c in v)), 'reasons': ('reasons', list),
    'frozen': ('frozen', lambda v: [bool(f) for f in v]), 'verdict': ('verdict', str),
}


def identifiability_msg(report, frame_id: str) -> Identifiability:
    """A core :class:`~ebf_identifier.core.identifiability.Identifiability` report as a
    message (stamp: its last sample's)."""
    msg = Identifiability()
    msg.header.stamp = stamp_from_ns(report.t_ns)
    msg.header.frame_id = frame_id
    n = len(report.row_min_eig)
    msg.regressors = regressor_names(n, len(report.regressor_rms) - n)
    for name, (attr, convert) in _IDENTIFIABILITY.items():
        setattr(msg, name, convert(getattr(report, attr)))
    return msg
