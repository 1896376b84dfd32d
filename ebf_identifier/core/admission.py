"""Sample admission: the checks a sample passes before the identifier uses it.

A bad sample raises :class:`SampleRejected` with a reason code (docs/failure.md):

- ``'shape'``: x or u of the wrong length (also a dimension change mid-run);
- ``'non_finite'``: NaN or infinity in x or u (a stamp is an integer, always finite);
- ``'stamp_not_increasing'``: a stamp that repeats or goes backwards;
- ``'index_not_increasing'``: a sample index that repeats or goes backwards;
- ``'envelope'``: ``|x_i| > x_max_i`` or ``|u_j| > u_max_j`` (an absurd magnitude).
"""

import numpy as np

__all__ = ['REJECT_REASONS', 'SampleRejected', 'check_sample', 'check_stamp']

#: Every reason a sample can be rejected for.
REJECT_REASONS = ('shape', 'non_finite', 'stamp_not_increasing', 'index_not_increasing',
                  'envelope')


class SampleRejected(ValueError):
    """A sample was not used; the identifier state is exactly as it was before it.

    :ivar reason: a short machine-readable code, one of :data:`REJECT_REASONS`.
    """

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def check_stamp(t_ns) -> int:
    """``t_ns`` as a Python int.

    :raises TypeError: for anything but an integer (a float in seconds is a caller's error).
    """
    if isinstance(t_ns, (int, np.integer)) and not isinstance(t_ns, bool):
        return int(t_ns)
    raise TypeError(f't_ns: expected integer nanoseconds (see core.clock), got {t_ns!r} '
                    f'({type(t_ns).__name__})')


def check_sample(index: int, t_ns: int, x: np.ndarray, u: np.ndarray, last, config) -> None:
    """Admit sample ``(index, t_ns, x, u)`` after ``last = (index, t_ns, ...)`` (or None).

    :param config: the identifier's config (n, m, x_max, u_max).
    :raises SampleRejected: with the reason and the sample named.
    """
    n, m = config.n, config.m
    if x.shape != (n,) or u.shape != (m,):
        what = 'a dimension change mid-run: ' if last is not None else ''
        raise SampleRejected(
            'shape', f'sample {index}: {what}expected x of length {n} and u of length {m}, '
            f'got {x.size} and {u.size}')
    if not (np.isfinite(x).all() and np.isfinite(u).all()):
        raise SampleRejected('non_finite', f'sample {index}: non-finite x or u')
    if last is not None:
        if not t_ns > last[1]:
            raise SampleRejected(
                'stamp_not_increasing', f'sample {index}: stamp {t_ns} ns is not after the '
                f'previous sample\'s {last[1]} ns')
        if not index > last[0]:
            raise SampleRejected(
                'index_not_increasing', f'sample {index}: index is not after the previous '
                f'sample\'s {last[0]}')
    if not ((np.abs(x) <= config.x_max).all() and (np.abs(u) <= config.u_max).all()):
        bad_x = np.flatnonzero(np.abs(x) > config.x_max)
        if bad_x.size:
            i = int(bad_x[0])
            what = f'|x{i + 1}| = {abs(x[i]):.6g} > x_max {config.x_max[i]:.6g}'
        else:
            j = int(np.flatnonzero(np.abs(u) > config.u_max)[0])
            what = f'|u{j + 1}| = {abs(u[j]):.6g} > u_max {config.u_max[j]:.6g}'
        raise SampleRejected('envelope', f'sample {index}: {what} (outside the sample '
                             'envelope)')
