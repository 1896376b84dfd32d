"""The flow-controlled sender, composed once: start gate, pacing, acknowledgements, stall watch.

Both senders of the graph -- the plant simulator (its samples) and the replayer (a bag's
messages) -- are one :class:`FlowSender` told the time in integer ns of one clock, and what
happened; it answers what to do next (:meth:`FlowSender.decide`). The nodes only wire it to
rclpy (:mod:`ebf_identifier.nodes.sender`).

- Before the first item: a :class:`~ebf_identifier.protocols.gate.StartGate` (the
  subscribers, then a settle time, or a timeout).
- Pacing. *Paced* (``fast=False``: the plant's realtime mode, the replayer's timed mode):
  item k goes at ``t_start + offset_k`` (ns; the plant's sample k at ``k dt_ns``, a replayed
  message at its log time divided by the rate), never waiting for acknowledgements: a late
  wakeup sends every item that is due, none is skipped, and the schedule is computed, never
  accumulated, so there is no drift. *Fast*: a flow-controlled item (a sample, by its
  index) goes while fewer than ``window`` are unacknowledged
  (:class:`~ebf_identifier.protocols.flow.AckWindow`); other items go at once.
- Acknowledgements (:meth:`FlowSender.ack`): a sample's estimate, or its rejection; only of
  a sample this sender sent (a rogue one is ignored and counted).
- Stalls (:class:`~ebf_identifier.protocols.stall.StallWatch`): no acknowledgement for a
  while asks for the resume once (the plant publishes the last estimate for a restarted
  identifier), then, fast, lets one item past the full window every trickle period (so that
  a restarted consumer has samples to acknowledge), and after the acknowledgement timeout
  the send fails.
- The end: paced, when the last item went; fast, once every sample sent is acknowledged.
"""

from typing import NamedTuple

from ebf_identifier.protocols.flow import AckWindow
from ebf_identifier.protocols.gate import GO
from ebf_identifier.protocols.gate import StartGate
from ebf_identifier.protocols.stall import StallWatch

__all__ = ['Ack', 'Decision', 'EARLY_NS', 'FlowSender', 'POLL_NS']

#: ns an item may go before its scheduled time: a wait that returns a hair early sends it
#: instead of waiting once more for a few microseconds
EARLY_NS = 1_000
#: ns at most between two decisions while waiting (the stall watch's resolution)
POLL_NS = 50_000_000


class Ack(NamedTuple):
    """What an acknowledgement did (:meth:`FlowSender.ack`)."""

    #: it counts: the window moved (a sample this sender sent, not yet acknowledged)
    counted: bool
    #: of a sample this sender never sent (ignored; counted in ``AckWindow.rogue``)
    rogue: bool = False
    #: it ended a stall
    stall_ended: bool = False


class Decision(NamedTuple):
    """What to do about the next item now (:meth:`FlowSender.decide`)."""

    #: send it now
    send: bool
    #: else: ns to wait at most before deciding again (an acknowledgement may come earlier)
    wait_ns: int = 0
    #: publish the last estimate once, for a restarting consumer (a stall began)
    resume: bool = False
    #: it goes past the full window (a trickle while stalled)
    trickle: bool = False
    #: give up: no acknowledgement for the timeout (final)
    fail: bool = False


class FlowSender:
    """One sender's flow control (see the module docstring). Times are integer ns.

    :param fast: fast mode (flow control by acknowledgement), else paced.
    :param window: fast: most samples ahead of the last acknowledged one, >= 1.
    :param required: the start gate's ``{label: count}``.
    :param settle_ns: the gate's settle time; ``wait_timeout_ns`` its timeout.
    :param stall_timeout_ns: quiet time before a stall (None: no resume, no trickle).
    :param trickle_period_ns: fast, while stalled: between two items let past the window
        (None: none).
    :param ack_timeout_ns: quiet time before the send fails (None: never).
    """

    def __init__(self, *, fast: bool, window: int, required: dict, settle_ns: int,
                 wait_timeout_ns: int, stall_timeout_ns: int | None = None,
                 trickle_period_ns: int | None = None, ack_timeout_ns: int | None = None):
        self.fast = bool(fast)
        self.window = int(window)
        self.flow = AckWindow(window)
        self.gate = StartGate(required, settle_ns=settle_ns, timeout_ns=wait_timeout_ns)
        self.watch = StallWatch(stall_timeout_ns=stall_timeout_ns,
                                trickle_period_ns=trickle_period_ns if fast else None,
                                ack_timeout_ns=ack_timeout_ns)
        #: when the stream (this pass) started, ns; None: not yet
        self.t_start: int | None = None
        #: items let past a full window while stalled
        self.trickled = 0

    # ------------------------------------------------------------------ start
    def wait(self, now: int, counts: dict) -> str:
        """The start gate at ``now`` with the ``counts`` seen (:class:`StartGate`); on its
        first GO the stream starts (:meth:`start`)."""
        state = self.gate.update(now, counts)
        if state == GO and self.t_start is None:
            self.start(now)
        return state

    def start(self, now: int) -> None:
        """The stream (a pass of it) starts at ``now``: the schedule's origin, a new window,
        the acknowledgement clock."""
        self.t_start = now
        self.flow = AckWindow(self.window)
        self.watch.start(now)

    def new_window(self) -> None:
        """A new run's samples (indices start again): flow control starts again, on the
        same schedule."""
        self.flow = AckWindow(self.window)

    # ------------------------------------------------------------------ sending
    def decide(self, now: int, index: int | None = None, offset: int = 0) -> Decision:
        """What to do about the next item at ``now``.

        :param index: the sample's index, if it is flow-controlled (fast); None: not.
        :param offset: paced: its time after the start, ns.
        """
        act = self.watch.poll(now)
        if act.fail:
            return Decision(False, resume=act.resume, fail=True)
        if not self.fast:
            left = self.t_start + int(offset) - EARLY_NS - now
            return Decision(left <= 0, wait_ns=min(max(left, 0), POLL_NS), resume=act.resume)
        if index is None or self.flow.can_send(index):
            return Decision(True, resume=act.resume)
        if act.trickle:
            self.trickled += 1
            return Decision(True, resume=act.resume, trickle=True)
        return Decision(False, wait_ns=POLL_NS, resume=act.resume)

    def decide_end(self, now: int) -> Decision:
        """After the last item: ``send`` once the stream has ended (paced: at once; fast:
        every sample sent acknowledged); else wait, resume or fail as :meth:`decide`."""
        if not self.fast:
            return Decision(True)
        act = self.watch.poll(now)
        if act.fail:
            return Decision(False, resume=act.resume, fail=True)
        return Decision(self.flow.all_acked, wait_ns=POLL_NS, resume=act.resume)

    def sent(self, index: int) -> None:
        """Sample ``index`` went out (indices increasing, gaps allowed)."""
        self.flow.sent(index)

    def ack(self, index: int, now: int) -> Ack:
        """An acknowledgement of sample ``index`` at ``now`` (its estimate or rejection)."""
        rogue = self.flow.rogue
        if not self.flow.ack(index):
            return Ack(False, rogue=self.flow.rogue > rogue)
        return Ack(True, stall_ended=self.watch.ack(now))

    # ------------------------------------------------------------------ state
    @property
    def acked(self) -> int | None:
        """The last sample acknowledged (None: none yet)."""
        return self.flow.acked

    @property
    def last_sent(self) -> int | None:
        """The last sample sent (None: none yet)."""
        return self.flow.last_sent

    @property
    def rogue(self) -> int:
        """Acknowledgements of samples this sender never sent."""
        return self.flow.rogue

    def quiet(self, now: int) -> int:
        """ns since the last acknowledgement (or the start)."""
        return self.watch.quiet(now)
