"""The live one-screen view of a realtime ``run``: progress, rate, lag, G/H, errors, diagnostics.

:func:`snapshot` takes what the orchestrator's monitor has received (the newest sample and
estimate, the estimates' receive times, the plant's status, the latest ``/diagnostics``
status of each node) and returns a :class:`Snapshot`; :func:`render_frame` turns one into
the lines of a frame, a pure function. :class:`LiveView` redraws the frame in place a few
times a second with ANSI cursor control only (no curses): up to the frame's first line,
each line cleared and rewritten, the rest of the screen cleared. When the stream is not a
terminal, or the view is turned off, it prints a plain progress line every few seconds.
"""

from dataclasses import dataclass
import math
import shutil
import sys
import time
from typing import Any

import numpy as np

from ebf_identifier.core.clock import join_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.schedule import element_index

__all__ = ['LiveView', 'Snapshot', 'monitor_snapshot', 'plain_line', 'render_frame',
           'snapshot']

#: RunStatus.state names (ebf_identifier_msgs/msg/RunStatus)
_PLANT_STATES = {0: 'STARTING', 1: 'RUNNING', 2: 'FINISHED', 3: 'FAILED'}
#: DiagnosticStatus.level names
_LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
#: rows of elements and of diagnostics shown at most (one screen)
MAX_ROWS = 12
_BAR = 30


@dataclass(frozen=True)
class Snapshot:
    """What one frame shows.

    :param title: first line (scenario, mode, domain).
    :param elapsed: s of wall-clock time since the run started.
    :param done: estimates received; ``total``: samples the scenario has.
    :param rate: estimates received per second over the last second.
    :param sim_time: s, simulation time of the newest estimate (None before the first).
    :param lag_samples: newest sample index minus newest estimate index (the identifier's
        backlog as the monitor sees it).
    :param behind: s the estimates are behind the realtime schedule when the newest arrived:
        wall-clock time from the first estimate's arrival to the newest's minus the
        simulation time between them.
    :param plant: the plant simulator's state (``RUNNING``...), ``''`` before its status.
    :param gains_revision: of the newest estimate.
    :param elements: ``(name, estimate, reference or None)`` per varying element; the
        reference is the plant's (exact coefficient or local Jacobian) at the same sample.
    :param errors: ``(state, unit, e, e_linear)``: identifier and linear-model errors.
    :param diagnostics: ``(level, name, message)`` per node's latest status.
    """

    title: str
    elapsed: float
    done: int
    total: int
    rate: float = 0.0
    sim_time: float | None = None
    lag_samples: int | None = None
    behind: float | None = None
    plant: str = ''
    gains_revision: int | None = None
    elements: tuple = ()
    errors: tuple = ()
    diagnostics: tuple = ()


def _stamp(msg) -> float:
    return seconds(join_ns(msg.header.stamp.sec, msg.header.stamp.nanosec))


def _level(status) -> str:
    level = status.level
    level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    return _LEVELS.get(level, str(level))


def snapshot(title: str, elapsed: float, total: int, *, estimate=None, sample=None,
             reference_sample=None, estimate_count: int = 0, estimate_times=(),
             now: float | None = None, first_estimate: tuple[float, float] | None = None,
             status=None, diagnostics: dict | None = None, plant=None,
             element_names=()) -> Snapshot:
    """A :class:`Snapshot` from the messages the monitor holds (duck-typed, no rclpy).

    :param estimate: newest IdentifierEstimate; ``sample``: newest PlantSample.
    :param reference_sample: the PlantSample the estimate answers (for the reference).
    :param estimate_count: distinct estimates received.
    :param estimate_times: steady-clock receive times of the estimates, s, ascending.
    :param now: steady-clock time of the snapshot, s (default: now).
    :param first_estimate: ``(steady receive time s, simulation time s)`` of the first
        estimate.
    :param status: latest RunStatus; ``diagnostics``: latest DiagnosticStatus by name.
    :param plant: the scenario's plant (names, units, ``exact_coefficients``).
    :param element_names: the varying elements (``'g21'``...).
    """
    now = time.monotonic() if now is None else now
    recent = 0
    for t in reversed(estimate_times):
        if t < now - 1.0:
            break
        recent += 1
    fields: dict[str, Any] = {'rate': float(recent)}
    if estimate is not None:
        n, m = int(estimate.n), int(estimate.m)
        reference = {}
        if plant is not None and reference_sample is not None:
            try:
                reference = plant.exact_coefficients(np.asarray(reference_sample.x_abs),
                                                     np.asarray(reference_sample.u_abs))
            except (NotImplementedError, ValueError, ArithmeticError):
                reference = {}
        elements = []
        for name in element_names:
            which, r, c = element_index(name, n, m)
            value = estimate.g[r * n + c] if which == 'G' else estimate.h[r * m + c]
            elements.append((name, float(value), reference.get(name)))
        names = plant.state_names if plant is not None else [f'x{i + 1}' for i in range(n)]
        units = plant.state_units if plant is not None else [''] * n
        fields.update(sim_time=_stamp(estimate), gains_revision=int(estimate.gains_revision),
                      elements=tuple(elements), errors=tuple(
                          (names[i], units[i], float(estimate.e[i]),
                           float(estimate.e_linear[i])) for i in range(n)))
        if sample is not None:
            fields['lag_samples'] = int(sample.index) - int(estimate.index)
    if estimate is not None and first_estimate is not None and len(estimate_times):
        fields['behind'] = ((estimate_times[-1] - first_estimate[0])
                            - (_stamp(estimate) - first_estimate[1]))
    if status is not None:
        fields['plant'] = _PLANT_STATES.get(int(status.state), str(status.state))
    if diagnostics:
        fields['diagnostics'] = tuple((_level(s), s.name, s.message)
                                      for _, s in sorted(diagnostics.items()))
    return Snapshot(title=title, elapsed=elapsed, done=estimate_count, total=total, **fields)


def monitor_snapshot(monitor, title: str, elapsed: float, total: int, plant,
                     element_names, namespace: str = '') -> Snapshot:
    """:func:`snapshot` of one member of the run's monitor
    (:class:`~ebf_identifier.graph.monitor.Monitor`): its feed's ``samples`` and
    ``estimates`` (by index) and ``status``, the monitor's ``estimate_times`` and
    ``diagnostics``.

    :param namespace: the member's (``''``: the root namespace).
    """
    feed = monitor.feeds[namespace]
    estimates, samples = feed.estimates, feed.samples
    newest = estimates[max(estimates)] if estimates else None
    first = None
    if estimates:
        first = (monitor.estimate_times[0], _stamp(estimates[min(estimates)]))
    return snapshot(title, elapsed, total, estimate=newest,
                    sample=samples[max(samples)] if samples else None,
                    reference_sample=samples.get(newest.index) if newest else None,
                    estimate_count=len(estimates), estimate_times=monitor.estimate_times,
                    first_estimate=first, status=feed.status,
                    diagnostics=monitor.diagnostics, plant=plant, element_names=element_names)


def _num(value: float | None, fmt: str = '.5g') -> str:
    return '-' if value is None or not math.isfinite(value) else format(value, fmt)


def render_frame(snap: Snapshot, width: int = 80, height: int = 40) -> list[str]:
    """The lines of one frame: at most ``height`` lines of at most ``width`` characters."""
    frac = min(snap.done / snap.total, 1.0) if snap.total > 0 else 0.0
    filled = int(round(frac * _BAR))
    lag = '-' if snap.lag_samples is None else f'{snap.lag_samples} samples behind the plant'
    behind = '' if snap.behind is None else f', {snap.behind:+.3f} s on the realtime schedule'
    lines = [
        f'{snap.title}   {snap.elapsed:.1f} s',
        f'progress [{"#" * filled}{"." * (_BAR - filled)}] {100 * frac:3.0f}%  '
        f'{snap.done}/{snap.total} estimates   t = {_num(snap.sim_time, ".2f")} s',
        f'rate     {snap.rate:.1f} estimates/s   lag {lag}{behind}',
        f'plant    {snap.plant or "-"}   gains revision '
        f'{"-" if snap.gains_revision is None else snap.gains_revision}',
        '',
        f'  {"element":8} {"estimate":>12} {"reference":>12}',
    ]
    for name, value, ref in snap.elements[:MAX_ROWS]:
        lines.append(f'  {name:8} {_num(value):>12} {_num(ref):>12}')
    if len(snap.elements) > MAX_ROWS:
        lines.append(f'  (+{len(snap.elements) - MAX_ROWS} more)')
    lines += ['', f'  {"state":8} {"unit":6} {"e identifier":>13} {"e linear":>13}']
    for state, unit, e, e_lin in snap.errors:
        lines.append(f'  {state:8} {unit:6} {_num(e, ".4e"):>13} {_num(e_lin, ".4e"):>13}')
    lines += ['', 'diagnostics']
    for level, name, message in snap.diagnostics[:MAX_ROWS]:
        lines.append(f'  {level:5} {name:30} {message}')
    if not snap.diagnostics:
        lines.append('  (none yet)')
    return [line[:width] for line in lines[:height]]


def plain_line(snap: Snapshot) -> str:
    """The progress line printed where there is no terminal (a log, a pipe), as before the
    live view: ``'  N/M estimates'`` (scripts and tests read it)."""
    return f'  {snap.done}/{snap.total} estimates'


class LiveView:
    """Shows snapshots: redrawn in place on a terminal, else a plain line now and then.

    :param source: returns the current :class:`Snapshot` (called only when one is shown).
    :param stream: where to write (default ``sys.stdout``).
    :param live: redraw in place (if ``stream`` is a terminal); else plain lines.
    :param period: s between two frames (a terminal).
    :param plain_period: s between two plain lines.
    :param say: how plain lines are printed (default: written to ``stream``).
    """

    def __init__(self, source, stream=None, *, live: bool = True, period: float = 0.25,
                 plain_period: float = 5.0, say=None):
        self.source = source
        self.stream = sys.stdout if stream is None else stream
        isatty = getattr(self.stream, 'isatty', None)
        self.tty = bool(live and isatty and isatty())
        self.period = period if self.tty else plain_period
        self.say = say
        self._last = time.monotonic()    # the first plain line after one period, as before
        self._lines = 0                  # lines of the frame on screen

    def due(self) -> bool:
        """Whether it is time for the next frame or line."""
        return time.monotonic() - self._last >= (0.0 if self.tty and not self._lines
                                                 else self.period)

    def update(self) -> None:
        """Show the source's snapshot if it is time to (call as often as convenient)."""
        if self.due():
            self.show(self.source())

    def show(self, snap: Snapshot) -> None:
        """Draw ``snap`` (call when :meth:`due`)."""
        self._last = time.monotonic()
        try:
            if not self.tty:
                line = plain_line(snap)
                (self.say or (lambda text: print(text, file=self.stream, flush=True)))(line)
                return
            size = shutil.get_terminal_size()
            # one line short of the screen: the cursor must go back up to the first line
            lines = render_frame(snap, max(size.columns - 1, 20), max(size.lines - 1, 5))
            up = f'\x1b[{self._lines}F' if self._lines else '\x1b[?25l'
            self.stream.write(up + ''.join(f'\x1b[2K{line}\n' for line in lines) + '\x1b[J')
            self.stream.flush()
            self._lines = len(lines)
        except OSError:          # the terminal is gone (SIGHUP): nothing more to show
            self.tty, self.say, self.period = False, (lambda text: None), math.inf

    def close(self) -> None:
        """Draw the final frame, leave it on screen and show the cursor again."""
        if self.tty and self._lines:
            self.show(self.source())
            try:
                self.stream.write('\x1b[?25h')
                self.stream.flush()
            except OSError:
                pass
