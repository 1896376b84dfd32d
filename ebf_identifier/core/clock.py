"""The one time base: integer nanoseconds, as rosbag2 and MCAP stamp messages.

Sample ``k`` of a run with step ``dt`` is at ``t_ns = k * dt_ns`` with
``dt_ns = round(dt * 1e9)``: the user writes ``simulation.dt`` (or ``mapping.dt``) in
seconds, :func:`dt_ns` turns it into whole nanoseconds once, and from there the step travels
as that integer -- the scenario, the mapping, the identifier's configuration and the
``PlantDescription`` message (``dt_ns``) hold it, the plant simulator paces by it. Every
path -- the offline sampled core, the plant simulator node, a live graph and a replay of its
bag -- computes from these integer stamps, and seconds come from them through
:func:`seconds` only, so all of them see bit-identical times.

Every conversion between seconds and nanoseconds in the package goes through this module:
:func:`dt_ns` (a sample step, at least 1 ns), :func:`ns` (any span or offset, e.g. a
timeout), :func:`period_ns` (of a rate), :func:`steps`, :func:`seconds`, :func:`ms`, and
:func:`join_ns` / :func:`split_ns` for the ``sec, nanosec`` pairs of message stamps.
"""

import math

import numpy as np

__all__ = ['NS_PER_S', 'dt_ns', 'join_ns', 'ms', 'ns', 'period_ns', 'sample_time_ns', 'seconds',
           'split_ns', 'steps']

#: nanoseconds per second
NS_PER_S = 1_000_000_000
#: nanoseconds per millisecond
NS_PER_MS = 1_000_000


def dt_ns(dt: float) -> int:
    """The sample step in whole nanoseconds, ``round(dt * 1e9)``.

    :raises ValueError: a step that rounds to less than 1 ns (or is not finite).
    """
    try:
        step = round(float(dt) * NS_PER_S)
    except (OverflowError, ValueError, TypeError):
        raise ValueError(f'dt: expected a finite step in s, got {dt!r}') from None
    if step < 1:
        raise ValueError(f'dt: expected at least 1 ns, got {dt!r} s')
    return step


def ns(span: float) -> int:
    """A span or offset of ``span`` s in whole nanoseconds, ``round(span * 1e9)`` (any sign).

    :raises ValueError: ``span`` is not finite.
    """
    value = float(span)
    if not math.isfinite(value):
        raise ValueError(f'expected a finite time in s, got {span!r}')
    return round(value * NS_PER_S)


def steps(span_ns: int, step_ns: int) -> int:
    """Whole steps of ``step_ns`` in ``span_ns`` (both ns), rounded to the nearest (half up):
    a run of ``duration`` at ``dt`` has ``steps(ns(duration), dt_ns) + 1`` samples."""
    span_ns, step_ns = int(span_ns), int(step_ns)
    return (2 * span_ns + step_ns) // (2 * step_ns)


def sample_time_ns(index, step_ns: int):
    """``index * step_ns``: the stamp of sample ``index`` in ns (int, or an int64 array)."""
    if isinstance(index, (int, np.integer)):
        return int(index) * int(step_ns)
    return np.asarray(index, dtype=np.int64) * np.int64(step_ns)


def seconds(t_ns):
    """Nanoseconds -> seconds, correctly rounded (``t_ns / 1e9``); int -> float, array (of
    integer ns) -> array; a float (a mean of stamps) -> float."""
    if isinstance(t_ns, (int, np.integer)):
        return int(t_ns) / NS_PER_S
    if isinstance(t_ns, (float, np.floating)):
        return float(t_ns) / NS_PER_S
    return np.asarray(t_ns, dtype=np.int64) / NS_PER_S


def ms(t_ns):
    """Nanoseconds -> milliseconds (float; an array of integer ns -> an array)."""
    if isinstance(t_ns, (int, np.integer)):
        return int(t_ns) / NS_PER_MS
    if isinstance(t_ns, (float, np.floating)):
        return float(t_ns) / NS_PER_MS
    return np.asarray(t_ns, dtype=np.int64) / NS_PER_MS


def period_ns(rate: float) -> int:
    """The period of ``rate`` Hz in whole ns, ``round(1e9 / rate)``, at least 1."""
    return max(round(NS_PER_S / float(rate)), 1)


def join_ns(sec: int, nanosec: int) -> int:
    """A stamp's ``sec, nanosec`` (``builtin_interfaces/Time``) -> integer ns, exactly."""
    return int(sec) * NS_PER_S + int(nanosec)


def split_ns(t_ns: int) -> tuple[int, int]:
    """Integer ns -> a stamp's ``(sec, nanosec)``, ``0 <= nanosec < 1e9``, exactly."""
    return divmod(int(t_ns), NS_PER_S)
