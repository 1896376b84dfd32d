"""The one time base: integer nanoseconds, as rosbag2 and MCAP stamp messages.

Sample ``k`` of a run with step ``dt`` is at ``t_ns = k * dt_ns`` with
``dt_ns = round(dt * 1e9)``. Every path -- the offline sampled core, the plant simulator
node, a live graph and a replay of its bag -- computes from these integer stamps, and seconds
come from them through :func:`seconds` only, so all of them see bit-identical times.
"""

import numpy as np

__all__ = ['NS_PER_S', 'dt_ns', 'sample_time_ns', 'seconds']

#: nanoseconds per second
NS_PER_S = 1_000_000_000


def dt_ns(dt: float) -> int:
    """The sample step in whole nanoseconds, ``round(dt * 1e9)``.

    :raises ValueError: a step that rounds to less than 1 ns (or is not finite).
    """
    try:
        step = round(float(dt) * NS_PER_S)
    except (OverflowError, ValueError):
        raise ValueError(f'dt: expected a finite step in s, got {dt!r}') from None
    if step < 1:
        raise ValueError(f'dt: expected at least 1 ns, got {dt!r} s')
    return step


def sample_time_ns(index, step_ns: int):
    """``index * step_ns``: the stamp of sample ``index`` in ns (int, or an int64 array)."""
    if isinstance(index, (int, np.integer)):
        return int(index) * int(step_ns)
    return np.asarray(index, dtype=np.int64) * np.int64(step_ns)


def seconds(t_ns):
    """Nanoseconds -> seconds, correctly rounded (``t_ns / 1e9``); int -> float, array -> array."""
    if isinstance(t_ns, (int, np.integer)):
        return int(t_ns) / NS_PER_S
    return np.asarray(t_ns, dtype=np.int64) / NS_PER_S
