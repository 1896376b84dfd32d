"""The ``recorder`` node: record topics of the graph into an MCAP bag, as ``ros2 bag record``.

It discovers publishers of the wanted topics (a timer polls the graph every
``discovery_period``, 0.1 s as rosbag2's ``--polling-interval``), subscribes with ``raw=True``
and a QoS adapted to the offers as rosbag2 does (reliable only if every publisher is,
transient_local only if every publisher is; a deep KEEP_LAST so a 100 Hz stream is not dropped
while the executor is busy), and writes the serialized bytes untouched with ``log_time`` =
receive time and ``publish_time`` = source time. Each topic keeps the offered QoS and type hash
of the publishers it was first recorded from -- in the MCAP channel and in ``metadata.yaml``
alike, as rosbag2 does; a publisher that joins later is recorded too (with a warning if its
QoS cannot reach the subscription) -- so the bag replays like one made by rosbag2.

A topic is subscribed only once the recorder has discovered a publisher of it, so a recorder's
subscription on the graph means it has found that publisher: a plant simulator that waits for
the recorder's subscriptions (``wait_for_*_subscribers``; ``ebf_identifier run`` counts a
recorder started before it) loses none of its first messages to it.

The scenario is stored with the bag: the first ``/ebf/plant/description`` received is decoded
(the only message that is) and its ``scenario`` and ``scenario_yaml`` go into the bag's
``ebf_identifier`` metadata record.

Parameters (all read once at start):

- ``output`` (string, required): bag directory to create, e.g. ``runs/run1``.
- ``topics`` (string[]): topics to record; default :data:`ebf_identifier.io.topics.RECORDED`.
- ``topic_regex`` (string): also record every topic matching this regex (``''``: off).
- ``compression`` (``zstd`` | ``none``): MCAP chunk compression.
- ``output_root`` (string): if set, ``output`` (relative to it, or absolute) must resolve inside
  it, symlinks included.
- ``if_exists`` (``new`` | ``fail``): what to do when ``output`` already exists -- a recorder
  restarted into the same run (after a crash or a stop). ``new`` (default) records into a new
  bag beside it, ``<output>-2`` (then ``-3``, ...), so the first bag is never touched and stays
  readable (recovered up to its last chunk if the recorder was killed); ``fail`` refuses.
  Nothing is ever overwritten.
- ``discovery_period`` (double, s): how often the graph is polled for new publishers
  (default 0.1, rosbag2's default polling interval).

Run: ``ros2 run ebf_identifier recorder --ros-args -p output:=runs/run1`` or
``python -m ebf_identifier.nodes.recorder --ros-args -p output:=runs/run1``; Ctrl-C (SIGINT)
or SIGTERM closes the bag cleanly.
"""

import os
from pathlib import Path
import re
import sys
from typing import Any

import rclpy
import rclpy.logging
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from ebf_identifier.io import topics as topic_names
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.io.bag import adapt_request_to_offers
from ebf_identifier.io.bag import offered_profile
from ebf_identifier.io.bag import type_hash as installed_type_hash
from ebf_identifier.core.errors import UserError
from ebf_identifier.nodes import lifecycle
from ebf_identifier.nodes.drain import subscribe
from ebf_identifier.nodes.qos import KEEP_EVERYTHING_DEPTH
from ebf_identifier.nodes.typesupport import message_class
from ebf_identifier.nodes.typesupport import qos_profile
from ebf_identifier.io.paths import fresh_path

#: History depth of the recording subscriptions (reader side): 200 s of a 100 Hz stream, so a
#: recorder that falls behind loses nothing (see ebf_identifier.nodes.qos).
RECORD_DEPTH = KEEP_EVERYTHING_DEPTH

#: Messages one wakeup takes from a subscription at most (then timers and the other topics).
DRAIN_MAX = 1000

#: s between two wakeups of the recorder (lifecycle's ``spin_pause``): at a thousand
#: samples and estimates a second, each wakeup takes ten or more instead of one
SPIN_PAUSE = 0.005

#: How often (s) a pending chunk is checked for its flush period when no message arrives.
FLUSH_CHECK_PERIOD = 0.25

DESCRIPTION_TYPE = 'ebf_identifier_msgs/msg/PlantDescription'


def resolve_output(output: str, output_root: str = '') -> Path:
    """Resolve the bag directory and check it stays inside ``output_root`` if one is set.

    :param output: Bag directory; relative paths are relative to ``output_root`` if set, else
        to the working directory.
    :param output_root: Directory the bag must end up in (``''``: no restriction). Symlinks are
        resolved before the check, so neither ``..`` nor a link can escape it.
    :return: The absolute bag directory.
    :raises UserError: If ``output`` is empty or resolves outside ``output_root``.
    """
    if not output:
        raise UserError("parameter 'output' is required (e.g. --ros-args -p output:=runs/run1)")
    path = Path(output).expanduser()
    if not output_root:
        return Path(os.path.abspath(path))
    root = Path(output_root).expanduser().resolve()
    resolved = (root / path).resolve()  # an absolute `path` replaces root
    if not resolved.is_relative_to(root) or resolved == root:
        raise UserError(f'output {output!r} resolves to {resolved}, which is not inside '
                        f'output_root {root}')
    return resolved


def _policies_from_offers(offers: list) -> tuple[str, str]:
    adapted = adapt_request_to_offers(offers)
    return adapted['reliability'], adapted['durability']


def _reaches(offer: dict, policies: tuple[str, str]) -> bool:
    """Whether a publisher offering ``offer`` delivers to a subscription with ``policies``."""
    reliability, durability = policies
    return not ((offer['reliability'] == 'best_effort' and reliability == 'reliable')
                or (offer['durability'] == 'volatile' and durability == 'transient_local'))


class Recorder(Node):
    """Record the wanted topics into one bag; :meth:`close` finishes it.

    :param kwargs: Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    :raises UserError: On an invalid parameter or an output that cannot be created.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self._declare_parameters()
        output = resolve_output(self.get_parameter('output').value,
                                self.get_parameter('output_root').value)
        if_exists = self.get_parameter('if_exists').value
        if if_exists not in ('new', 'fail'):
            raise UserError(f"parameter 'if_exists' must be new or fail, not {if_exists!r}")
        if if_exists == 'new':
            first = output
            output = fresh_path(output)
            if output != first:
                self.get_logger().warning(
                    f'{first} exists (a restart within the same run?): recording into a new '
                    f'bag {output}; the first one is left as it is')
        compression = self.get_parameter('compression').value
        if compression not in ('zstd', 'none'):
            raise UserError(f"parameter 'compression' must be zstd or none, not {compression!r}")
        regex = self.get_parameter('topic_regex').value
        try:
            self._regex = re.compile(regex) if regex else None
        except re.error as exc:
            raise UserError(f"parameter 'topic_regex' {regex!r} is not a regex: {exc}") from None
        self._wanted = set(self.get_parameter('topics').value or ())
        period = self.get_parameter('discovery_period').value
        self.bag = BagWriter(output, compression=compression)
        self._recorded: dict[str, str] = {}  # topic -> type, once in the bag
        self._subscriptions_by_topic: dict[str, Any] = {}
        self._policies: dict[str, tuple[str, str]] = {}  # topic -> (reliability, durability)
        self._publishers_seen: dict[str, list] = {}
        self._skipped: set[str] = set()
        self._have_description = False
        #: s lifecycle.main sleeps after each callback: messages gather and one wakeup
        #: takes them all (drain); a message's log_time is its DDS receive time all the same
        self.spin_pause = SPIN_PAUSE
        self._discovery_timer = self.create_timer(period, self._discover)
        self._flush_timer = self.create_timer(FLUSH_CHECK_PERIOD, self.bag.flush_if_due)
        self.get_logger().info(
            f'recording to {output} ({compression}): '
            + ', '.join(sorted(self._wanted)) + (f' and /{regex}/' if regex else ''))
        self._discover()

    def _declare_parameters(self) -> None:
        self.declare_parameter('output', '', ParameterDescriptor(
            description='Bag directory to create (required); if it exists, see if_exists.',
            read_only=True))
        self.declare_parameter('topics', list(topic_names.RECORDED), ParameterDescriptor(
            description='Topics to record.', read_only=True))
        self.declare_parameter('topic_regex', '', ParameterDescriptor(
            description="Also record topics matching this regex ('' = off).", read_only=True))
        self.declare_parameter('compression', 'zstd', ParameterDescriptor(
            description='MCAP chunk compression: zstd or none.', read_only=True))
        self.declare_parameter('output_root', '', ParameterDescriptor(
            description="If set, output must resolve inside this directory ('' = anywhere).",
            read_only=True))
        self.declare_parameter('if_exists', 'new', ParameterDescriptor(
            description="If output exists: 'new' (record into <output>-2, -3, ...) or 'fail'.",
            read_only=True))
        self.declare_parameter('discovery_period', 0.1, ParameterDescriptor(
            description='Seconds between polls of the graph for new publishers.',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)],
            read_only=True))

    # ------------------------------------------------------------------ discovery
    def _is_wanted(self, topic: str) -> bool:
        return topic in self._wanted or bool(self._regex and self._regex.search(topic))

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if not self._is_wanted(topic) or topic in self._skipped:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # as rosbag2: a topic is recorded once it has a publisher
            if topic in self._recorded:
                self._check_publishers(topic, infos)
                continue
            if len(types) != 1:
                self._skip(topic, f'has several types ({", ".join(types)})')
                continue
            offers = [offered_profile(info.qos_profile) for info in infos]
            if adapt_request_to_offers(offers)['mixed']:
                self.get_logger().warning(
                    f'{topic}: publishers offer different QoS; recording best-effort/volatile')
            self._subscribe(topic, types[0], infos)

    def _skip(self, topic: str, why: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f'not recording {topic}: {why}')

    def _subscribe(self, topic: str, type_name: str, infos: list) -> None:
        """Add ``topic`` to the bag, then subscribe it with a QoS adapted to the offers."""
        try:
            cls = message_class(type_name)
        except UserError as exc:
            self._skip(topic, str(exc))
            return
        offers = [offered_profile(info.qos_profile) for info in infos]
        policies = _policies_from_offers(offers)
        self._policies[topic] = policies
        self._add_to_bag(topic, type_name, infos)   # before a message can arrive

        def one(data: bytes, info: dict) -> None:
            self._on_message(topic, type_name, cls, data, info)

        # each wakeup takes every message already received (ebf_identifier.nodes.drain)
        self._subscriptions_by_topic[topic] = subscribe(
            self, cls, topic, one, qos_profile(*policies, RECORD_DEPTH), DRAIN_MAX, raw=True,
            with_info=True)

    def _add_to_bag(self, topic: str, type_name: str, infos: list) -> None:
        """Add ``topic`` to the bag with its publishers' offers, which stay as they are then."""
        offers = [offered_profile(info.qos_profile) for info in infos]
        hashes = {str(info.topic_type_hash) for info in infos}
        type_hash = next((h for h in sorted(hashes) if h.startswith('RIHS01_')), '')
        if not type_hash:
            type_hash = installed_type_hash(type_name)
        self.bag.add_topic(topic, type_name, offers, type_hash=type_hash)
        self._recorded[topic] = type_name
        self._publishers_seen[topic] = offers
        reliability, durability = self._policies[topic]
        self.get_logger().info(
            f'recording {topic} [{type_name}] ({reliability}, {durability}, '
            f'{len(infos)} publisher(s))')

    def _check_publishers(self, topic: str, infos: list) -> None:
        """A publisher joined (or left) a recorded topic: warn if it cannot be recorded.

        The bag keeps the offers the topic was added with, in the MCAP channel and in
        ``metadata.yaml`` alike (rosbag2 does the same); readers such as rosbags return no
        message of a channel whose QoS disagrees with ``metadata.yaml``.
        """
        offers = [offered_profile(info.qos_profile) for info in infos]
        if offers == self._publishers_seen[topic]:
            return
        self._publishers_seen[topic] = offers
        unreachable = [o for o in offers if not _reaches(o, self._policies[topic])]
        if unreachable:
            reliability, durability = self._policies[topic]
            self.get_logger().warning(
                f'{topic}: a publisher offers {unreachable[0]["reliability"]}/'
                f'{unreachable[0]["durability"]}, which the {reliability}/{durability} '
                f'subscription cannot receive: its messages are not recorded')
        else:
            self.get_logger().info(f'{topic}: now {len(offers)} publisher(s), all recorded')

    # ------------------------------------------------------------------ messages
    def _on_message(self, topic: str, type_name: str, cls: Any, data: bytes,
                    info: dict) -> None:
        received = int(info.get('received_timestamp') or 0)
        if received <= 0:
            received = self.get_clock().now().nanoseconds
        source = int(info.get('source_timestamp') or 0) or received
        self.bag.write(topic, data, received, source)
        if (topic == topic_names.DESCRIPTION and type_name == DESCRIPTION_TYPE
                and not self._have_description):
            self._store_scenario(cls, data)

    def _store_scenario(self, cls: Any, data: bytes) -> None:
        try:
            description = deserialize_message(data, cls)
        except Exception as exc:  # a malformed message must not stop the recording
            self.get_logger().warning(f'cannot decode the plant description: {exc}')
            return
        self._have_description = True
        self.bag.set_custom_data({'scenario_name': description.scenario,
                                  'scenario_yaml': description.scenario_yaml})
        self.get_logger().info(f'scenario {description.scenario!r} stored with the bag')

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Record what the subscriptions still hold, close the bag (idempotent), log it."""
        if self.bag.closed:
            return
        self._drain()
        self.bag.close()
        counts = self.bag.topic_counts()
        # Not the node's logger: after a signal the context (and /rosout) is already shut down.
        rclpy.logging.get_logger('ebf_identifier.recorder').info(
            f'bag {self.bag.path}: {self.bag.message_count} messages'
            + ''.join(f'\n  {topic}: {count}' for topic, count in sorted(counts.items())))


    def _drain(self) -> None:
        """Write the messages received but not yet taken when the stop came.

        A recorder that fell behind (a loaded machine, a run across hosts stopped as soon as
        the plant has finished) still holds them in its readers' histories: acknowledged to
        their publishers, which may be gone by now. Taken as the executor takes them
        (``take_message`` on the handle), at most :data:`RECORD_DEPTH` a topic.
        """
        for topic, sub in self._subscriptions_by_topic.items():
            for _ in range(RECORD_DEPTH):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                except Exception:  # the context is gone (SIGINT during the shutdown)
                    return
                if taken is None:
                    break
                sub.callback(*taken)


#: ``run`` for the commands (with parameter overrides), ``main`` for the executable
run, main = lifecycle.entry_points(Recorder, 'recorder')

__all__ = ['Recorder', 'main', 'resolve_output', 'run']

if __name__ == '__main__':
    sys.exit(main())
