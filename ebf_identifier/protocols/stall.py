"""Stall watch: acknowledgements that stop -- publish the resume once, trickle, give up."""

from typing import NamedTuple

__all__ = ['StallActions', 'StallWatch']


class StallActions(NamedTuple):
    """What :meth:`StallWatch.poll` asks the sender to do now."""

    #: publish the last estimate for a restarting consumer (once per stall)
    resume: bool = False
    #: let one sample past the full window
    trickle: bool = False
    #: give up: no acknowledgement for ``ack_timeout_ns`` (final)
    fail: bool = False


class StallWatch:
    """Time since the last acknowledgement, and what a sender does when they stop.

    After :meth:`start`, :meth:`poll` is called periodically. Once no acknowledgement has come
    for ``stall_timeout_ns`` the stream is *stalled*: the first poll that sees it asks for
    ``resume`` (publish the last estimate once, for a restarted consumer), and while it stays
    stalled a ``trickle`` is due every ``trickle_period_ns`` (the first at once), so that a
    restarted consumer gets samples to acknowledge even though the window is full. After
    ``ack_timeout_ns`` without an acknowledgement it asks to ``fail``, once. An
    acknowledgement (:meth:`ack`) ends the stall. A ``None`` timeout or period turns its
    action off. Times are integer ns of the sender's one clock.

    :param stall_timeout_ns: ns, > 0, or None (never stalled: no resume, no trickle).
    :param trickle_period_ns: ns, > 0, or None (no trickle).
    :param ack_timeout_ns: ns, >= 0, or None (never fails).
    """

    def __init__(self, *, stall_timeout_ns: int | None = None,
                 trickle_period_ns: int | None = None, ack_timeout_ns: int | None = None):
        for name, value in (('stall_timeout_ns', stall_timeout_ns),
                            ('trickle_period_ns', trickle_period_ns)):
            if value is not None and not value > 0:
                raise ValueError(f'{name}: expected > 0 or None, got {value!r}')
        if ack_timeout_ns is not None and ack_timeout_ns < 0:
            raise ValueError(f'ack_timeout_ns: expected >= 0 or None, got {ack_timeout_ns!r}')
        self.stall_timeout, self.trickle_period = stall_timeout_ns, trickle_period_ns
        self.ack_timeout = ack_timeout_ns
        self.stalled = False
        self.failed = False
        #: how often the stream stalled
        self.stalls = 0
        self._last_ack: int | None = None
        self._last_trickle: int | None = None

    @property
    def started(self) -> bool:
        """Whether :meth:`start` has been called."""
        return self._last_ack is not None

    def start(self, now: int) -> None:
        """The stream starts at ``now`` (ns): the acknowledgement clock starts (again: a
        stall or a failure before is forgotten)."""
        self._last_ack = now
        self.stalled = self.failed = False

    def ack(self, now: int) -> bool:
        """An acknowledgement at ``now`` (ns); True if it ended a stall."""
        self._last_ack = now
        ended, self.stalled = self.stalled, False
        return ended

    def quiet(self, now: int) -> int:
        """ns since the last acknowledgement (or the start); 0 before the start."""
        return 0 if self._last_ack is None else now - self._last_ack

    def poll(self, now: int) -> StallActions:
        """What to do at ``now`` (ns; nothing before the start and after a failure)."""
        if self._last_ack is None or self.failed:
            return StallActions()
        quiet = now - self._last_ack
        resume = False
        if (self.stall_timeout is not None and not self.stalled
                and quiet >= self.stall_timeout):
            self.stalled, resume = True, True
            self.stalls += 1
            self._last_trickle = None
        if self.ack_timeout is not None and quiet >= self.ack_timeout:
            self.failed = True
            return StallActions(resume=resume, fail=True)
        trickle = (self.stalled and self.trickle_period is not None and (
            self._last_trickle is None or now - self._last_trickle >= self.trickle_period))
        if trickle:
            self._last_trickle = now
        return StallActions(resume=resume, trickle=trickle)
