"""A text progress bar for long jobs (a replay onto topics, an offline re-identification).

Standard library only, so a node, a command and an offline tool can all show one.
"""

import math
import sys
import time
from typing import Any

__all__ = ['Progress']


class Progress:
    """A text progress bar on stderr, shown once a job has run ``delay`` s.

    Redrawn at most ``max_rate`` times per second (on one line with ``\\r`` on a terminal;
    elsewhere, e.g. a log file, a new line at most every 5 s). No extra dependency.

    :param total: The value that means done (messages, or seconds of the bag).
    :param label: Text before the bar.
    :param unit: Text after the counts (``'msgs'``, ``'s'``).
    :param stream: Where to write (default ``sys.stderr``).
    :param delay: Seconds before the bar first appears: short jobs print nothing.
    :param max_rate: Redraws per second at most.
    """

    WIDTH = 30

    def __init__(self, total: float, label: str, *, unit: str = '', stream: Any = None,
                 delay: float = 3.0, max_rate: float = 5.0) -> None:
        self.total = max(float(total), 0.0)
        self.label, self.unit = label, unit
        self.stream = sys.stderr if stream is None else stream
        self.delay = delay
        isatty = getattr(self.stream, 'isatty', None)
        self._tty = bool(isatty and isatty())
        self._period = 1.0 / max_rate if self._tty else 5.0
        self._start = time.monotonic()
        self._last = -math.inf
        self._shown = False
        self._line = ''
        self._done = 0.0

    def update(self, done: float) -> None:
        """Record progress ``done`` (of ``total``); redraw if it is time to."""
        self._done = done
        now = time.monotonic()
        if now - self._start < self.delay or now - self._last < self._period:
            return
        self._last = now
        self._draw(now)

    def _draw(self, now: float) -> None:
        frac = min(self._done / self.total, 1.0) if self.total > 0 else 1.0
        filled = int(round(frac * self.WIDTH))
        fmt = '{:.0f}' if self.unit != 's' else '{:.1f}'
        counts = f'{fmt.format(self._done)}/{fmt.format(self.total)} {self.unit}'.rstrip()
        line = (f'{self.label} [{"#" * filled}{"." * (self.WIDTH - filled)}] '
                f'{100 * frac:3.0f}%  {counts}  {now - self._start:.1f} s')
        if line != self._line:
            self.stream.write(('\r' + line) if self._tty else (line + '\n'))
            self.stream.flush()
        self._line = line
        self._shown = True

    def close(self) -> None:
        """Draw the final state (if the bar was shown) and end its line."""
        if self._shown:
            self._draw(time.monotonic())
            if self._tty:
                self.stream.write('\n')
            self.stream.flush()
