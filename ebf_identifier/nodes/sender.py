"""The one rclpy adapter of the flow-controlled sender
(:class:`~ebf_identifier.protocols.sender.FlowSender`).

The plant simulator and the replayer each hold a :class:`SenderLink`: it gives the sender the
node's one clock -- the ROS steady clock, in integer ns -- and its acknowledgements (the
estimates, raw: only the index is read in place, :func:`~ebf_identifier.io.cdr.read_index`;
the ``SampleRejection`` of the current run), and it runs the waits the node's ``run(spin)``
loop is made of: :meth:`SenderLink.wait_for_start`, :meth:`SenderLink.wait_to_send` before
each item, :meth:`SenderLink.wait_for_end` after the last. While it waits it spins the node
(``spin(timeout_s)``, :mod:`~ebf_identifier.nodes.lifecycle`), so acknowledgements, a stop
signal and the node's other callbacks are served, and it does what the sender decides: the
resume (the node's ``on_resume``), a trickle, the failure.
"""

from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import SampleRejection
from rclpy.clock import Clock
from rclpy.clock import ClockType

from ebf_identifier.core.clock import seconds
from ebf_identifier.io.cdr import read_index
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.drain import subscribe
from ebf_identifier.protocols.gate import WAIT

__all__ = ['SenderLink']


class SenderLink:
    """A node's :class:`~ebf_identifier.protocols.sender.FlowSender` on rclpy.

    :param node: the rclpy node.
    :param sender: its flow control.
    :param estimate_topic: where the acknowledging estimates come (a topic name as the node
        creates it); ``rejection_topic``: the identifier's ``SampleRejection`` messages.
    :param run_id: returns the run id of the samples sent (rejections of another run are
        ignored).
    :param on_resume: called with the last estimate's bytes when a stall begins (None: no
        estimate kept).
    :ivar rejected: samples acknowledged by their rejection, not an estimate.
    :ivar failure: why a wait failed ('' while none did).
    """

    def __init__(self, node, sender, *, estimate_topic: str, rejection_topic: str,
                 run_id=lambda: 0, on_resume=None):
        self.node, self.sender = node, sender
        self._clock = Clock(clock_type=ClockType.STEADY_TIME)   # the node's one clock
        self._estimate_topic, self._rejection_topic = estimate_topic, rejection_topic
        self._run_id, self._on_resume = run_id, on_resume
        self.estimates = None
        self.last_estimate = None
        self.rejected = 0
        self.resumed = 0
        self.failure = ''

    def now_ns(self) -> int:
        """The node's one clock: the steady clock, ns."""
        return self._clock.now().nanoseconds

    # ------------------------------------------------------------------ acknowledgements
    def listen(self, rejections: bool = True) -> None:
        """Subscribe to the acknowledgements: the estimates (raw; one wakeup takes every one
        already received, one wait-set rebuild of the executor for a burst) and, with
        ``rejections``, the rejections."""
        self.estimates = subscribe(self.node, IdentifierEstimate, self._estimate_topic,
                                   self.on_estimate, qos.STREAM, qos.STREAM_DEPTH, raw=True)
        if rejections:
            self.node.create_subscription(SampleRejection, self._rejection_topic,
                                          self.on_rejection, qos.STREAM)

    def estimate_publishers(self) -> int:
        """Publishers of the estimates matched so far (0 before :meth:`listen`)."""
        return 0 if self.estimates is None else self.estimates.get_publisher_count()

    def on_estimate(self, data: bytes) -> None:
        """An estimate (its serialized bytes) acknowledges its sample and is kept for a
        restart. Only its index is read: converting ~15 arrays into a message cost more than
        the rest of a sender's work."""
        index = read_index(data)
        if index is None:
            self.node.get_logger().warning(f'ignored an estimate of {len(data)} bytes that '
                                           'does not decode', throttle_duration_sec=1.0)
            return
        if self._acknowledged(index, 'an estimate'):
            self.last_estimate = data

    def on_rejection(self, msg: SampleRejection) -> None:
        """A sample of this run the identifier rejected is acknowledged by that, as by an
        estimate; a stretch of them then neither fills the window nor ends the run after
        the acknowledgement timeout. (The run still lacks their estimates: the
        orchestrator's completeness check names the first one missing.)"""
        if msg.run_id != self._run_id():
            return                        # of another run: another plant's
        if self._acknowledged(msg.index, 'a rejection'):
            self.rejected += 1
            self.node.get_logger().warning(
                f'sample {msg.index} rejected by the identifier ({msg.reason}): {msg.message}'
                f' ({self.rejected} rejected in all)', throttle_duration_sec=1.0)

    def _acknowledged(self, index: int, what: str) -> bool:
        ack = self.sender.ack(index, self.now_ns())
        if ack.rogue:
            self.node.get_logger().warning(
                f'ignored {what} of sample {index}, which this node did not send (last sent '
                f'{self.sender.last_sent}; {self.sender.rogue} such in all)',
                throttle_duration_sec=1.0)
        if ack.stall_ended:
            self.node.get_logger().info(
                f'acknowledgements again (sample {index}); {self.sender.trickled} samples '
                'trickled out meanwhile')
        return ack.counted

    # ------------------------------------------------------------------ the waits
    def wait_for_start(self, spin, counts, idle=None) -> str:
        """Spin until the start gate opens; its final state (GO or TIMEOUT).

        :param counts: returns the gate's counts now.
        :param idle: called between two looks (e.g. to compute ahead), briefly.
        """
        while (state := self.sender.wait(self.now_ns(), counts())) == WAIT:
            if idle is not None:
                idle()
            spin(0.01 if idle is not None else 0.05)
        return state

    def wait_to_send(self, spin, index: int | None = None, offset_ns: int = 0) -> bool:
        """Spin until the next item may go (:meth:`FlowSender.decide`); False if the sender
        gave up (:attr:`failure` says why).

        :param index: fast: the sample's index (None: an item that is not flow-controlled).
        :param offset_ns: paced: its time after the start.
        """
        while True:
            decision = self.sender.decide(self.now_ns(), index, offset_ns)
            if not self._act(decision):
                return False
            if decision.send:
                return True
            spin(seconds(decision.wait_ns))

    def wait_for_end(self, spin) -> bool:
        """After the last item: spin until every sample sent is acknowledged (fast); False
        if the sender gave up."""
        while True:
            decision = self.sender.decide_end(self.now_ns())
            if not self._act(decision):
                return False
            if decision.send:
                return True
            spin(seconds(decision.wait_ns))

    def _act(self, decision) -> bool:
        """Do the resume and note a failure; False for a failure."""
        now = self.now_ns()
        if decision.resume:
            quiet = seconds(self.sender.quiet(now))
            note = ''
            if self._on_resume is not None and self.last_estimate is not None:
                self._on_resume(self.last_estimate)
                self.resumed += 1
                note = '; last estimate published for a restart'
            trickle = self.sender.fast and self.sender.watch.trickle_period is not None
            self.node.get_logger().warning(
                f'no estimate for {quiet:.2f} s (last acknowledged sample '
                f'{self.sender.acked}){note}'
                + ('; letting samples trickle out' if trickle else ''))
        if decision.fail:
            timeout = seconds(self.sender.watch.ack_timeout)
            self.failure = (f'no estimate for {timeout:g} s (last acknowledged sample '
                            f'{self.sender.acked})')
            return False
        return True
