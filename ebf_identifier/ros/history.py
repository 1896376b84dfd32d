"""The history of a recorded run: a bag's samples and estimates as one core history.

:func:`history_from_bag` is the one reader of a run's trajectories from a bag, used by the
report, the orchestrator and tests; :func:`history_from_messages` pairs sample and
estimate messages however they were received (a bag, the orchestrator's monitor). Samples
and estimates are paired by sample index (samples without an estimate are left out; of
repeated indices the last message counts) and stacked by the core's
:func:`~ebf_identifier.core.estimate.history_from_estimates`, so a bag, a live run and the
offline core give the same arrays.

Messages are decoded with rclpy's serialization functions, imported when a bag is read:
importing this module does not import rclpy.

A bag recorded before ``PlantDescription`` had its field ``dt_ns`` holds descriptions of the
old layout, which today's message class cannot decode. :func:`description_upgrade` decodes
them with the bag's own schema (``mcap_ros2``, as :mod:`ebf_identifier.io.bag.foreign` does
foreign bags) into today's message, ``dt_ns`` the step of their ``dt``
(:func:`~ebf_identifier.ros.conversions.description_dt_ns`); :func:`description_from_bag`
reads a bag's description either way, and the replayer publishes the upgraded bytes.
"""

from dataclasses import dataclass
import os
from typing import Any
from typing import Callable

import numpy as np

from ebf_identifier.io import topics
from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.io.bag.foreign import schema_fields
from ebf_identifier.io.bag.reader import BagReader
from ebf_identifier.ros.conversions import description_dt_ns
from ebf_identifier.ros.conversions import estimate_from_msg
from ebf_identifier.ros.conversions import MessageError
from ebf_identifier.ros.conversions import sample_from_msg
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.estimate import History
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.io.results import from_history

__all__ = ['BagHistory', 'DESCRIPTION_TYPE', 'description_from_bag', 'description_upgrade',
           'history_from_bag', 'history_from_messages']

#: the type of ``/ebf/plant/description``
DESCRIPTION_TYPE = 'ebf_identifier_msgs/msg/PlantDescription'


@dataclass(frozen=True)
class BagHistory:
    """A recorded run: the history, the absolute states and inputs, the scenario.

    :ivar history: samples and estimates paired by index, N first.
    :ivar x_abs: absolute states of those samples, (N, n); ``u_abs`` (N, m).
    :ivar scenario_yaml: the bag's scenario (custom data), '' if it has none.
    """

    history: History
    x_abs: np.ndarray
    u_abs: np.ndarray
    scenario_yaml: str = ''

    def results(self) -> dict:
        """The arrays of a results file (:data:`ebf_identifier.io.results.KEYS`)."""
        return from_history(self.history, x_abs=self.x_abs, u_abs=self.u_abs)


def history_from_messages(samples, estimates, scenario_yaml: str = '') -> BagHistory:
    """Pair ``PlantSample`` and ``IdentifierEstimate`` messages by index.

    :param samples: sample messages (any order; of repeated indices the last counts).
    :param estimates: estimate messages, likewise.
    :raises MessageError: a message whose lengths disagree with n, m (one line).
    :raises ValueError: no sample has an estimate.
    """
    by_index = {int(s.index): s for s in samples}
    ests = {int(e.index): e for e in estimates}
    idx = sorted(set(by_index) & set(ests))
    if not idx:
        raise ValueError(f'no sample has an estimate ({len(by_index)} samples, '
                         f'{len(ests)} estimates)')
    first = ests[idx[0]]
    n, m = int(first.n), int(first.m)
    E, S = [], []
    for i in idx:
        est = ests[i]
        if (est.n, est.m) != (n, m):
            raise MessageError(f'estimate {i}: n, m = {est.n}, {est.m}; the first estimate '
                               f'has {n}, {m}')
        E.append(estimate_from_msg(est))
        try:
            S.append(sample_from_msg(by_index[i], n, m))
        except SampleRejected as exc:
            raise MessageError(str(exc)) from None
    history = history_from_estimates(E, [s.x for s in S], [s.u for s in S])
    return BagHistory(history=history, x_abs=np.array([s.x_abs for s in S]).reshape(-1, n),
                      u_abs=np.array([s.u_abs for s in S]).reshape(-1, m),
                      scenario_yaml=scenario_yaml)


def decode(reader: BagReader, msg: Any, position: int, cls: type,
           deserialize: Callable[[bytes, type], Any]) -> Any:
    """Deserialise one bag message; a payload that does not decode is a one-line BagError.

    A chunk's CRC only says the bytes are the ones written: a crafted bag can hold CDR that
    does not decode (a sequence longer than the message, a truncated string).

    :param reader: The bag (named in the error).
    :param msg: A :data:`~ebf_identifier.io.bag.reader.BagMessage`.
    :param position: The message's position among its topic's messages (from 0).
    :param cls: The message class.
    :param deserialize: ``rclpy.serialization.deserialize_message`` (rclpy is imported by the
        caller, when a bag is read).
    :raises BagError: ``<bag>: <topic> message <position> (log time <ns> ns) does not decode as
        <type>: <reason>``.
    """
    try:
        return deserialize(msg.data, cls)
    except (RuntimeError, ValueError, TypeError, MemoryError) as exc:
        lines = str(exc).strip().splitlines()
        raise BagError(f'{reader.path}: {msg.topic} message {position} (log time '
                       f'{msg.log_time} ns) does not decode as {msg.type_name or cls.__name__}: '
                       f'{lines[0] if lines else type(exc).__name__}') from None


def history_from_bag(bag: 'os.PathLike[str] | str | BagReader',
                     namespace: str = '') -> BagHistory:
    """The run recorded in a bag (``/ebf/plant/sample`` and ``/ebf/identifier/estimate``).

    :param bag: a bag directory, an ``.mcap`` file or an open :class:`BagReader`.
    :param namespace: the nodes' namespace (a fleet member's, ``'/fleet/p1'``: its
        ``/fleet/p1/ebf/plant/sample`` ...); ``''``: the root namespace.
    :raises BagError: (one line, naming the bag) unreadable, types not installed, no sample
        with an estimate, or a message whose lengths disagree.
    """
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    sample_topic = topics.in_namespace(topics.SAMPLE, namespace)
    estimate_topic = topics.in_namespace(topics.ESTIMATE, namespace)
    reader.require_types([sample_topic, estimate_topic])
    samples, estimates = [], []
    for msg in reader.messages([sample_topic, estimate_topic]):
        if msg.topic == sample_topic:
            samples.append(decode(reader, msg, len(samples), PlantSample, deserialize_message))
        else:
            estimates.append(decode(reader, msg, len(estimates), IdentifierEstimate,
                                    deserialize_message))
    try:
        return history_from_messages(samples, estimates,
                                     reader.custom_data().get('scenario_yaml') or '')
    except ValueError as exc:
        raise BagError(f'{reader.path}: {exc}') from None


def description_upgrade(reader: BagReader):
    """For a bag whose ``PlantDescription`` schema has no ``dt_ns`` (recorded before the
    field): ``upgrade(data) -> bytes``, a recorded description as today's message, serialized
    (every field it has, and ``dt_ns`` the step of its ``dt``); None when the bag's
    descriptions are today's (or it has none, or a schema that is not ``ros2msg``).

    :raises BagError: (from ``upgrade``) a description that does not decode, naming the bag.
    """
    encoding, text = reader.definitions().get(DESCRIPTION_TYPE, ('', ''))
    if encoding != 'ros2msg' or 'dt_ns' in schema_fields(DESCRIPTION_TYPE, text).get(
            DESCRIPTION_TYPE, {'dt_ns': None}):
        return None
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import serialize_message
    decoder = DecoderFactory().decoder_for('cdr', Schema(
        id=1, data=text.encode('utf-8'), encoding='ros2msg', name=DESCRIPTION_TYPE))

    def upgrade(data: bytes) -> bytes:
        try:
            old = decoder(bytes(data))
        except Exception as exc:   # mcap_ros2 raises what its reader meets (struct, index)
            raise BagError(f'{reader.path}: a {DESCRIPTION_TYPE} does not decode with the '
                           f'bag\'s schema: {exc}') from None
        return serialize_message(_current_description(old))
    return upgrade


def _current_description(old):
    """Today's ``PlantDescription`` with the fields of ``old`` (decoded with an older
    schema: attributes of the same names), ``dt_ns`` the step of its ``dt``."""
    from ebf_identifier_msgs.msg import PlantDescription
    msg = PlantDescription()
    msg.header.stamp.sec = int(old.header.stamp.sec)
    msg.header.stamp.nanosec = int(old.header.stamp.nanosec)
    msg.header.frame_id = str(old.header.frame_id)
    for name in msg.get_fields_and_field_types():
        if name in ('header', 'dt_ns') or not hasattr(old, name):
            continue
        value = getattr(old, name)
        setattr(msg, name, list(value) if isinstance(value, (list, tuple)) or hasattr(
            value, 'tolist') else value)
    msg.dt_ns = description_dt_ns(old) or 0
    return msg


def description_from_bag(bag: 'os.PathLike[str] | str | BagReader', namespace: str = ''):
    """The last ``PlantDescription`` recorded in a bag, as today's message (one recorded
    before ``dt_ns`` existed upgraded, :func:`description_upgrade`); None: none recorded.

    :raises BagError: unreadable, or a description that does not decode (one line).
    """
    from ebf_identifier_msgs.msg import PlantDescription
    from rclpy.serialization import deserialize_message
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    topic = topics.in_namespace(topics.DESCRIPTION, namespace)
    upgrade = description_upgrade(reader)
    last = None
    for position, msg in enumerate(reader.messages([topic])):
        data = upgrade(msg.data) if upgrade is not None else msg.data
        last = decode(reader, msg._replace(data=data), position, PlantDescription,
                      deserialize_message)
    return last
