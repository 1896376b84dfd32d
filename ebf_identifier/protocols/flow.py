"""Flow control by acknowledgement: at most ``window`` samples ahead of the last one acked."""

import bisect

__all__ = ['AckWindow']

#: Most runs of consecutive unacknowledged indices kept (a stream without gaps is one run);
#: beyond it the oldest are forgotten, and acknowledgements of them count as rogue.
MAX_RUNS = 4096


class AckWindow:
    """Which samples went out, which are acknowledged, and whether the next may go.

    The sender calls :meth:`sent` for each sample it publishes (indices increasing, gaps
    allowed) and :meth:`ack` for each acknowledgement (an estimate's index). An
    acknowledgement counts only if it names a sample this sender published and that is not
    yet acknowledged: an index it never sent -- a rogue estimate with index 1e9, one from
    another run, one ahead of the last sample sent -- is ignored and counted in
    :attr:`rogue`, so it can neither open the window nor end the run. A consumer takes
    samples in order, so acknowledging index k acknowledges every sample up to k; an
    acknowledgement at or before the last one accepted arrives out of order, changes nothing
    and is counted in :attr:`stale`.

    :param window: most samples ahead of the last acknowledged one, >= 1 (in indices: sample
        k may go when ``k - acked <= window``; before any acknowledgement, counted from the
        first sample sent).
    """

    def __init__(self, window: int):
        if int(window) < 1:
            raise ValueError(f'window: expected >= 1, got {window!r}')
        self.window = int(window)
        #: last acknowledged index (None: none yet)
        self.acked: int | None = None
        #: first and last index sent (None: nothing sent yet)
        self.first_sent: int | None = None
        self.last_sent: int | None = None
        #: acknowledgements ignored: of samples never sent / already acknowledged
        self.rogue = 0
        self.stale = 0
        self._starts: list[int] = []     # unacknowledged indices as runs [start, stop)
        self._stops: list[int] = []

    def sent(self, index: int) -> None:
        """Sample ``index`` has been published.

        :raises ValueError: if ``index`` is not after the last one sent.
        """
        index = int(index)
        if self.last_sent is not None and index <= self.last_sent:
            raise ValueError(f'sample {index} sent after sample {self.last_sent}: indices '
                             'must increase')
        if self._stops and self._stops[-1] == index:
            self._stops[-1] = index + 1
        else:
            self._starts.append(index)
            self._stops.append(index + 1)
            if len(self._starts) > MAX_RUNS:
                del self._starts[0], self._stops[0]
        if self.first_sent is None:
            self.first_sent = index
        self.last_sent = index

    def ack(self, index: int) -> bool:
        """An acknowledgement of sample ``index``; True if it counts (see the class)."""
        index = int(index)
        if self.acked is not None and index <= self.acked and index >= self.first_sent:
            self.stale += 1
            return False
        run = bisect.bisect_right(self._starts, index) - 1
        if run < 0 or index >= self._stops[run]:
            self.rogue += 1
            return False
        self.acked = index
        # everything up to index is acknowledged: drop the runs before, trim this one
        if index + 1 < self._stops[run]:
            self._starts[run] = index + 1
            run -= 1
        del self._starts[:run + 1], self._stops[:run + 1]
        return True

    def can_send(self, index: int) -> bool:
        """Whether sample ``index`` may go now (fewer than ``window`` outstanding)."""
        base = self.acked
        if base is None:
            if self.first_sent is None:
                return True
            base = self.first_sent - 1
        return int(index) - base <= self.window

    @property
    def unacked(self) -> int:
        """Samples sent and not yet acknowledged."""
        return sum(stop - start for start, stop in zip(self._starts, self._stops))

    @property
    def all_acked(self) -> bool:
        """Whether every sample sent has been acknowledged (true before the first)."""
        return not self._starts
