"""The ``replayer`` node: play a bag back onto its topics, as ``ros2 bag play``, byte for byte.

Every message goes out as the bytes that were recorded (``Publisher.publish(bytes)``; the
publisher is created with the real message class, for its typesupport). Each topic is offered
with the QoS it was recorded with, as the player does (``publisher_qos_for_topic``,
``adapt_offer_to_recorded_offers``): the reliability and durability of the recorded offers if
they all agree, else reliable/volatile with a warning; history KEEP_LAST 1000 for the
100 Hz streams (samples, estimates), rosbag2's 10 for the rest. So latched topics stay latched.
A topic whose type is not installed here is skipped with a warning naming it. The one
exception to byte for byte: a ``PlantDescription`` recorded before its field ``dt_ns`` is
published as today's message, ``dt_ns`` the step of its ``dt``
(:func:`~ebf_identifier.ros.history.description_upgrade`), since a live identifier cannot
decode the old layout.

Pacing (parameter ``mode``):

- ``timed``: the recorded timing, from ``log_time`` differences, divided by ``rate``.
- ``fast``: as fast as a live identifier takes them: ``/ebf/plant/sample`` messages are
  published at most ``window`` ahead of the last ``/ebf/identifier/estimate`` index received
  (the flow control of the plant simulator's fast mode, so no sample is lost); the other
  topics go out in log-time order between them. The recorded estimates, and recorded
  rejections (``/ebf/identifier/rejected``), are not republished (``exclude_estimates``,
  default true in fast mode): the acknowledgements must come from the live identifier.

Parameters (read once at start):

- ``bag`` (string, required): bag directory or ``.mcap`` file.
- ``topics`` (string[]): topics to replay; empty (default): all.
- ``rate`` (double, 1.0): timed mode, speed factor.
- ``start_offset`` (double, s): skip the first seconds of the bag.
- ``loop`` (bool): replay again and again until Ctrl-C.
- ``mode`` (``timed`` | ``fast``).
- ``window`` (int, 8): fast mode, samples ahead of the last one acknowledged: by its
  estimate, or by its rejection on ``/ebf/identifier/rejected`` (a bad sample in the bag).
- ``exclude_estimates`` (bool): do not republish ``/ebf/identifier/estimate`` (nor
  ``/ebf/identifier/rejected``, the identifier's other answer); default true in fast mode,
  false in timed mode.
- ``wait_for_subscribers`` (int, 0): start once that many subscriptions to the sample topic
  exist (fast mode: at least 1, and an estimate publisher), then ``settle_time`` s more. A
  bag without samples: that many on every replayed topic.
- ``settle_time``, ``wait_timeout``, ``ack_timeout`` (double, s).

It exits 0 at the end of the bag (never, with ``loop``), 1 when the waiting or the flow
control timed out, 2 on a bad parameter or bag, 128 + the signal when SIGINT (130), SIGTERM
or SIGHUP stops it (0 with ``loop``, which runs until stopped).

The pacing, the wait, the flow control and the acknowledgement timeout are the plant
simulator's: one ROS-free :class:`~ebf_identifier.protocols.sender.FlowSender` (timed mode is
its paced mode, each message at its log time after the first divided by ``rate``; only
acknowledgements of samples this node replayed count) and its one rclpy adapter
(:class:`~ebf_identifier.nodes.sender.SenderLink`), on one clock: the steady clock, in integer
ns. A progress bar goes to stderr when the replay takes more than a few seconds.

Run: ``ros2 run ebf_identifier replayer --ros-args -p bag:=runs/run1 -p mode:=fast`` or
``ebf_identifier replay runs/run1 --fast``.
"""

import sys
from typing import Any
from typing import Callable

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor

from ebf_identifier.core.clock import ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.io import topics as topic_names
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag.qos_yaml import normalize_profile
from ebf_identifier.core.errors import UserError
from ebf_identifier.nodes import lifecycle
from ebf_identifier.nodes import qos as project_qos
from ebf_identifier.nodes.typesupport import message_class
from ebf_identifier.nodes.typesupport import qos_profile
from ebf_identifier.ros.history import DESCRIPTION_TYPE
from ebf_identifier.ros.history import description_upgrade
from ebf_identifier.io.progress import Progress
from ebf_identifier.nodes.sender import SenderLink
from ebf_identifier.protocols import TIMEOUT
from ebf_identifier.protocols.sender import FlowSender

MODES = ('timed', 'fast')

#: Topics that are 100 Hz streams: published with the project's deep stream history.
STREAM_TOPICS = (topic_names.SAMPLE, topic_names.ESTIMATE)

#: rosbag2's playback history depth (``Rosbag2QoS{}.default_history()``).
PLAYER_DEPTH = 10

SAMPLE_TYPE = 'ebf_identifier_msgs/msg/PlantSample'


def playback_qos(topic: str, offers: list) -> tuple[QoSProfile, bool]:
    """The QoS to offer ``topic`` with, from its recorded offers, as ``ros2 bag play``.

    :return: ``(profile, mixed)``; ``mixed`` is True when the recorded offers disagree (the
        profile is then the default reliable/volatile one, and rosbag2 warns).
    """
    depth = project_qos.STREAM_DEPTH if topic in STREAM_TOPICS else PLAYER_DEPTH
    policies = {(p['reliability'], p['durability'])
                for p in (normalize_profile(o) for o in offers)}
    if len(policies) == 1:
        reliability, durability = policies.pop()
        return qos_profile(reliability, durability, depth), False
    return qos_profile('reliable', 'volatile', depth), len(policies) > 1


class Replayer(Node):
    """Publish a bag's messages on their topics; :meth:`run` does the replay.

    :param kwargs: Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    :raises UserError: On an invalid parameter or an unreadable bag.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('replayer', **kwargs)
        self._declare_parameters()
        p = {name: self.get_parameter(name).value for name in (
            'bag', 'topics', 'rate', 'start_offset', 'loop', 'mode', 'window',
            'exclude_estimates', 'wait_for_subscribers', 'settle_time', 'wait_timeout',
            'ack_timeout')}
        if not p['bag']:
            raise UserError("parameter 'bag' is required (e.g. --ros-args -p bag:=runs/run1)")
        self.mode, self.rate, self.loop = p['mode'], p['rate'], p['loop']
        self.window = p['window']
        self.settle_time, self.wait_timeout = p['settle_time'], p['wait_timeout']
        self.ack_timeout = p['ack_timeout']
        self.wait_subscribers = p['wait_for_subscribers']
        if self.mode == 'fast':
            self.wait_subscribers = max(self.wait_subscribers, 1)
        self.reader = BagReader(p['bag'])
        for warning in self.reader.warnings:
            self.get_logger().warning(warning)
        start = self.reader.start_time or 0
        self.t_first = start + ns(p['start_offset'])
        self.t_last = self.reader.end_time or start

        infos = {t.name: t for t in self.reader.topics()}
        wanted = [t for t in p['topics'] if t] or sorted(infos)
        for topic in wanted:
            if topic not in infos:
                self.get_logger().warning(f'{topic} is not in the bag {self.reader.path}')
        for answer in (topic_names.ESTIMATE, topic_names.REJECTED):
            if p['exclude_estimates'] and answer in wanted:
                wanted.remove(answer)
                self.get_logger().info(f'not replaying {answer} (exclude_estimates)')
        self._pubs: dict[str, Any] = {}
        self.skipped: list[str] = []
        for topic in wanted:
            if topic in infos:
                self._add_publisher(infos[topic])
        if not self._pubs:
            raise UserError(f'{self.reader.path}: nothing to replay (no topic with an '
                            'installed type selected)')

        # descriptions recorded before PlantDescription.dt_ns: published as today's message
        # (a live identifier could not decode the old layout)
        self._upgrade = description_upgrade(self.reader)
        self._upgraded = frozenset(t for t in self._pubs if infos[t].type == DESCRIPTION_TYPE
                                   and self._upgrade is not None)
        if self._upgraded:
            self.get_logger().info(
                f'{", ".join(sorted(self._upgraded))}: recorded before PlantDescription.dt_ns; '
                'replayed as today\'s message, dt_ns the step of the recorded dt')
        self._sample_cls = None
        self.published = 0
        #: the run id of the last sample replayed (its rejections acknowledge it)
        self._run_id = None
        fast = self.mode == 'fast'
        # the sample topic; a bag without one: every replayed topic
        self._watched = ([topic_names.SAMPLE] if topic_names.SAMPLE in self._pubs
                         else sorted(self._pubs))
        self._subs_label = f'on {", ".join(self._watched)}'
        self._acks_label = f'publisher(s) of {topic_names.ESTIMATE}'
        self.sender = FlowSender(
            fast=fast, window=self.window,
            required={self._subs_label: self.wait_subscribers, self._acks_label: int(fast)},
            settle_ns=ns(self.settle_time), wait_timeout_ns=ns(self.wait_timeout),
            ack_timeout_ns=ns(self.ack_timeout) if fast else None)
        self.link = SenderLink(self, self.sender, estimate_topic=topic_names.ESTIMATE,
                               rejection_topic=topic_names.REJECTED,
                               run_id=lambda: self._run_id)
        if fast:
            if topic_names.SAMPLE not in self._pubs:
                raise UserError(f'fast mode paces {topic_names.SAMPLE}, which is not replayed '
                                '(not selected or not in the bag); use mode timed')
            if infos[topic_names.SAMPLE].type != SAMPLE_TYPE:
                raise UserError(f'{topic_names.SAMPLE} has type '
                                f'{infos[topic_names.SAMPLE].type}, not {SAMPLE_TYPE}')
            self._sample_cls = message_class(SAMPLE_TYPE)
            # the estimates acknowledge their samples, and a sample the identifier rejected
            # is acknowledged by its rejection
            self.link.listen(rejections=True)
        self.get_logger().info(
            f'replaying {self.reader.path} ({self.mode}'
            + (f', rate {self.rate:g}' if self.mode == 'timed' else f', window {self.window}')
            + '): ' + ', '.join(sorted(self._pubs)))

    def _declare_parameters(self) -> None:
        d = ParameterDescriptor
        self.declare_parameter('bag', '', d(
            description='Bag directory or .mcap file to replay (required).', read_only=True))
        self.declare_parameter('topics', [''], d(
            description="Topics to replay; [''] (default): all.", read_only=True))
        self.declare_parameter('rate', 1.0, d(
            description='Timed mode: speed factor on the recorded timing.', read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=1000.0)]))
        self.declare_parameter('start_offset', 0.0, d(
            description='Seconds into the bag to start at.', read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e9)]))
        self.declare_parameter('loop', False, d(
            description='Replay again and again until Ctrl-C.', read_only=True))
        mode = self.declare_parameter('mode', 'timed', d(
            description="'timed' (recorded timing / rate) or 'fast' (flow-controlled by the "
                        'estimates of a live identifier)', read_only=True)).value
        if mode not in MODES:
            raise UserError(f"parameter 'mode': expected one of {list(MODES)}, got {mode!r}")
        self.declare_parameter('window', 8, d(
            description='Fast mode: samples published ahead of the last one acknowledged '
                        '(by its estimate or its rejection).',
            read_only=True, integer_range=[IntegerRange(
                from_value=1, to_value=project_qos.STREAM_DEPTH // 4, step=1)]))
        self.declare_parameter('exclude_estimates', mode == 'fast', d(
            description=f'Do not republish {topic_names.ESTIMATE} nor {topic_names.REJECTED} '
                        '(default: true in fast mode, where a live identifier makes new ones).',
            read_only=True))
        self.declare_parameter('wait_for_subscribers', 0, d(
            description=f'Subscriptions to {topic_names.SAMPLE} (a bag without it: to every '
                        'replayed topic) to wait for before starting.',
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=1000, step=1)]))
        self.declare_parameter('settle_time', 0.5, d(
            description='s to wait after the subscribers appeared (DDS endpoint matching).',
            read_only=True))
        self.declare_parameter('wait_timeout', 30.0, d(
            description='s to wait for subscribers before failing.', read_only=True))
        self.declare_parameter('ack_timeout', 10.0, d(
            description='Fast mode: s without an estimate before the replay fails.',
            read_only=True))

    def _add_publisher(self, info: Any) -> None:
        try:
            cls = message_class(info.type)
        except UserError as exc:
            self.skipped.append(info.name)
            self.get_logger().warning(f'not replaying {info.name}: {exc}')
            return
        profile, mixed = playback_qos(info.name, info.offered_qos)
        if mixed:
            self.get_logger().warning(f'{info.name} was recorded with varying QoS; replaying '
                                      'it reliable/volatile')
        self._pubs[info.name] = self.create_publisher(cls, info.name, profile)

    @property
    def rejected(self) -> int:
        """Fast mode: samples acknowledged by their rejection."""
        return self.link.rejected

    # ------------------------------------------------------------------ replay
    def _counts(self) -> dict:
        # matched endpoints, not merely discovered ones: a reliable reader matched before
        # the first message loses none
        return {self._subs_label: min(self._pubs[t].get_subscription_count()
                                      for t in self._watched),
                self._acks_label: self.link.estimate_publishers()}

    def run(self, spin: Callable[[float], None]) -> int:
        """Replay the bag (again and again with ``loop``); return the exit code.

        :param spin: ``spin(timeout_s)`` runs this node's callbacks (the estimates, in fast
            mode) for at most that long.
        """
        if self.wait_subscribers or self.mode == 'fast':
            if self.link.wait_for_start(spin, self._counts) == TIMEOUT:
                self.get_logger().error(
                    f'no subscribers after {self.wait_timeout:g} s: {self.sender.gate.reason}'
                    + (' (fast mode needs a live identifier)' if self.mode == 'fast' else ''))
                return 1
        passes = 0
        while True:
            code = self._play_once(spin)
            passes += 1
            if code != 0 or not self.loop:
                break
        self._flush()
        if code == 0:
            ignored = self.sender.rogue
            self.get_logger().info(
                f'replay finished: {self.published} messages' + (
                    f' in {passes} passes' if passes > 1 else '') + (
                    f' (skipped, type not installed: {", ".join(self.skipped)})'
                    if self.skipped else '') + (
                    f'; {ignored} estimates of samples not replayed ignored' if ignored else '')
                + (f'; {self.rejected} samples rejected by the identifier' if self.rejected
                   else ''))
        return code

    def stopped_code(self, signum: int) -> int:
        """Exit code after a stop signal: 0 with ``loop`` (it runs until stopped), else
        128 + signum."""
        return 0 if self.loop else 128 + signum

    def _play_once(self, spin: Callable[[float], None]) -> int:
        """One pass over the bag, paced by the sender: timed, each message at its log time
        after the first divided by ``rate``; fast, each sample when the window lets it go."""
        span = seconds(max(self.t_last - self.t_first, 0))
        progress = Progress(span, 'replay', unit='s')
        fast, t0 = self.mode == 'fast', None
        self.sender.start(self.link.now_ns())
        try:
            for m in self.reader.messages(topics=list(self._pubs)):
                if m.log_time < self.t_first:
                    continue
                t0 = m.log_time if t0 is None else t0
                index = None
                if fast and m.topic == topic_names.SAMPLE:
                    sample = deserialize_message(bytes(m.data), self._sample_cls)
                    index, self._run_id = sample.index, sample.run_id
                    last = self.sender.last_sent
                    if last is not None and index <= last:
                        self.get_logger().warning(
                            f'sample {index} after sample {last} (a new run in the bag?): flow '
                            'control starts again')
                        self.sender.new_window()
                if not self.link.wait_to_send(spin, index, round((m.log_time - t0) / self.rate)):
                    self.get_logger().error(
                        f'{self.link.failure} on {topic_names.ESTIMATE}; is an identifier '
                        'running?')
                    return 1
                data = m.data if isinstance(m.data, bytes) else bytes(m.data)
                if m.topic in self._upgraded:
                    data = self._upgrade(data)
                self._pubs[m.topic].publish(data)
                self.published += 1
                if index is not None:
                    self.sender.sent(index)
                if fast:
                    spin(0.0)
                progress.update(seconds(m.log_time - self.t_first))
            # fast: the last sample acknowledged too
            if not self.link.wait_for_end(spin):
                self.get_logger().error(f'{self.link.failure} on {topic_names.ESTIMATE}; is an '
                                        'identifier running?')
                return 1
        finally:
            progress.close()
        return 0

    def _flush(self) -> None:
        """Let the last messages reach reliable subscribers (at most 2 s)."""
        deadline = self.link.now_ns() + ns(2.0)
        for pub in self._pubs.values():
            pub.wait_for_all_acked(Duration(nanoseconds=max(0, deadline - self.link.now_ns())))


#: ``run`` for the commands (with parameter overrides), ``main`` for the executable
run, main = lifecycle.entry_points(Replayer, 'replayer')

__all__ = ['Replayer', 'main', 'playback_qos', 'run']

if __name__ == '__main__':
    sys.exit(main())
