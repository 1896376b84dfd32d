"""Stall watch: acknowledgements that stop -- publish the resume once, trickle, give up."""

from typing import NamedTuple

__all__ = ['StallActions', 'StallWatch']


class StallActions(NamedTuple):
    """What :meth:`StallWatch.poll` asks the sender to do now."""

    #: publish the last estimate for a restarting consumer (once per stall)
    resume: bool = False
    #: let one sample past the full window
    trickle: bool = False
    #: give up: no acknowledgement for ``ack_timeout`` (final)
    fail: bool = False


class StallWatch:
    """Time since the last acknowledgement, and what a sender does when they stop.

    After :meth:`start`, :meth:`poll` is called periodically. Once no acknowledgement has come
    for ``stall_timeout`` s the stream is *stalled*: the first poll that sees it asks for
    ``resume`` (publish the last estimate once, for a restarted consumer), and while it stays
    stalled a ``trickle`` is due every ``trickle_period`` s (the first at once), so that a
    restarted consumer gets samples to acknowledge even though the window is full. After
    ``ack_timeout`` s without an acknowledgement it asks to ``fail``, once. An
    acknowledgement (:meth:`ack`) ends the stall. A ``None`` timeout or period turns its
    action off.

    :param stall_timeout: s, > 0, or None (never stalled: no resume, no trickle).
    :param trickle_period: s, > 0, or None (no trickle).
    :param ack_timeout: s, >= 0, or None (never fails).
    """

    def __init__(self, *, stall_timeout: float | None = None,
                 trickle_period: float | None = None, ack_timeout: float | None = None):
        for name, value in (('stall_timeout', stall_timeout),
                            ('trickle_period', trickle_period)):
            if value is not None and not value > 0:
                raise ValueError(f'{name}: expected > 0 or None, got {value!r}')
        if ack_timeout is not None and ack_timeout < 0:
            raise ValueError(f'ack_timeout: expected >= 0 or None, got {ack_timeout!r}')
        self.stall_timeout, self.trickle_period = stall_timeout, trickle_period
        self.ack_timeout = ack_timeout
        self.stalled = False
        self.failed = False
        #: how often the stream stalled
        self.stalls = 0
        self._last_ack: float | None = None
        self._last_trickle: float | None = None

    @property
    def started(self) -> bool:
        """Whether :meth:`start` has been called."""
        return self._last_ack is not None

    def start(self, now: float) -> None:
        """The stream starts at ``now``: the acknowledgement clock starts."""
        self._last_ack = now
        self.stalled = False

    def ack(self, now: float) -> bool:
        """An acknowledgement at ``now``; True if it ended a stall."""
        self._last_ack = now
        ended, self.stalled = self.stalled, False
        return ended

    def quiet(self, now: float) -> float:
        """s since the last acknowledgement (or the start); 0 before the start."""
        return 0.0 if self._last_ack is None else now - self._last_ack

    def poll(self, now: float) -> StallActions:
        """What to do at ``now`` (nothing before the start and after a failure)."""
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
