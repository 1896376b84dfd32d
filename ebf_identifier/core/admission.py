"""Sample admission: the checks a sample passes before the identifier uses it.

A bad sample raises :class:`SampleRejected` with a reason code (docs/failure.md). The checks
run cheapest first, so a flood of bad samples costs little: shape (lengths only), then
finiteness, then the envelope, then the timeline.

- ``'shape'``: x or u of the wrong length (also a dimension change mid-run);
- ``'non_finite'``: NaN or infinity in x or u (a stamp is an integer, always finite);
- ``'envelope'``: ``|x_i| > x_max_i`` or ``|u_j| > u_max_j`` (an absurd magnitude);
- ``'stamp_not_increasing'``: a stamp that repeats or goes backwards;
- ``'index_not_increasing'``: a sample index that repeats or goes backwards;
- ``'implausible_jump'``: a sample that is not plausible against the run (below);
- ``'foreign_run'``: a sample of another run than the plant's current one (checked by the
  node, which knows the run ids: ``PlantSample.run_id`` against ``PlantDescription.run_id``).

The timeline rule. Let ``(i0, t0)`` be the last accepted sample and ``(i, t)`` the new one,
``dt_ns`` the sample step (when known). The step ahead is ``k = max(i - i0, (t - t0) / dt_ns)``
samples. The sample is plausible when

- ``k <= max_jump`` (``identifier.limits.max_jump``): a jump far ahead (index 1e9, stamp
  2e7 s) is rejected, and since it is not taken as the last sample, every later good sample
  is still accepted;
- the stamp has advanced with the index: ``t - t0 >= (i - i0 - 1/2) dt_ns`` (an index cannot
  run ahead of the time; a stamp ahead of the index is a gap, counted as missed);
- with the run's length known (``samples_total`` from the plant's description), ``i`` and
  ``t`` lie within the run: ``i < samples_total`` and ``t < samples_total * dt_ns``; this
  also holds for the first sample, so a far-future first sample cannot start a run.

A genuine discontinuity (the plant really jumped, e.g. after a long outage, or a publisher
that starts its indices again without a new run id) must not block identification for
ever: :class:`Timeline` confirms a new timeline when :data:`CONFIRM_SAMPLES` samples *in a
row* are rejected for timeline reasons (stamp or index not increasing, implausible jump) and
are mutually plausible (each against the one before by the rule above). The last of them is
then accepted and the integration starts again there (G, H kept). Any accepted sample in
between clears the candidates, so rogue samples interleaved with a live plant never confirm.
"""

import operator

import numpy as np


__all__ = ['CONFIRM_SAMPLES', 'REJECT_REASONS', 'SampleRejected', 'Timeline', 'beyond_run',
           'check_early', 'check_sample', 'check_stamp', 'step_problem',
           'within']

#: Every reason a sample can be rejected for.
REJECT_REASONS = ('shape', 'non_finite', 'stamp_not_increasing', 'index_not_increasing',
                  'implausible_jump', 'envelope', 'foreign_run')
#: Samples in a row, mutually plausible, that confirm a new timeline.
CONFIRM_SAMPLES = 5


class SampleRejected(ValueError):
    """A sample was not used; the identifier state is exactly as it was before it.

    :ivar reason: a short machine-readable code, one of :data:`REJECT_REASONS`.
    :ivar confirmable: a timeline rejection that a new timeline may confirm (:class:`Timeline`);
        never for a sample beyond the run's length.
    :ivar index, run_id: the rejected sample's index and run id, where the check knew them
        (None: bytes that do not decode, or a caller that did not say); a node acknowledges
        a rejected sample of its run by them.
    """

    def __init__(self, reason: str, message: str, confirmable: bool = False, *,
                 index: int | None = None, run_id: int | None = None):
        super().__init__(message)
        self.reason = reason
        self.confirmable = confirmable
        self.index = index
        self.run_id = run_id


def check_stamp(t_ns) -> int:
    """``t_ns`` as a Python int.

    :raises TypeError: for anything but an integer (a float in seconds is a caller's error).
    """
    if isinstance(t_ns, (int, np.integer)) and not isinstance(t_ns, bool):
        return int(t_ns)
    raise TypeError(f't_ns: expected integer nanoseconds (see core.clock), got {t_ns!r} '
                    f'({type(t_ns).__name__})')


def beyond_run(index: int, t_ns: int, dt_ns: int | None, samples_total: int | None) -> str:
    """Why sample ``(index, t_ns)`` lies outside a run of ``samples_total`` samples ('': it
    does not, or the length is unknown)."""
    if samples_total is None:
        return ''
    end_ns = None if dt_ns is None else samples_total * dt_ns
    if index >= samples_total or (end_ns is not None and t_ns >= end_ns):
        return (f'sample {index}: index or stamp {t_ns} ns beyond the run\'s {samples_total} '
                f'samples' + ('' if end_ns is None else f' ({end_ns} ns)'))
    return ''


def step_problem(last, index: int, t_ns: int, dt_ns: int | None,
                 max_jump: int) -> tuple[str, str] | None:
    """Why sample ``(index, t_ns)`` is not plausible after ``last = (index, t_ns, ...)``
    (None: the first sample), as ``(reason, message)``; None when it is plausible.

    :param dt_ns: the sample step, ns (None: unknown; the stamps are then only ordered).
    :param max_jump: the largest step ahead, samples.
    """
    if last is None:
        return None
    i0, t0 = last[0], last[1]
    if not t_ns > t0:
        return 'stamp_not_increasing', (f'sample {index}: stamp {t_ns} ns is not after the '
                                        f'previous sample\'s {t0} ns')
    if not index > i0:
        return 'index_not_increasing', (f'sample {index}: index is not after the previous '
                                        f'sample\'s {i0}')
    steps = index - i0
    if dt_ns is not None:
        h = t_ns - t0
        # k = max(i - i0, (t - t0) / dt_ns)
        if h > max_jump * dt_ns:
            return 'implausible_jump', (
                f'sample {index}: stamp {h / dt_ns:.6g} samples after the last accepted '
                f'(sample {i0}), more than max_jump = {max_jump}')
        # t - t0 >= (i - i0 - 1/2) dt_ns
        if 2 * h < (2 * steps - 1) * dt_ns:
            return 'implausible_jump', (
                f'sample {index}: index {steps} samples after the last accepted (sample '
                f'{i0}) but its stamp only {h / dt_ns:.6g}')
    if steps > max_jump:
        return 'implausible_jump', (f'sample {index}: {steps} samples after the last accepted '
                                    f'(sample {i0}), more than max_jump = {max_jump}')
    return None


def within(v: np.ndarray, limit: np.ndarray) -> bool:
    """Whether ``|v_i| <= limit_i`` for every i (False for NaN): on Python floats, because for
    a few elements that is several times cheaper than numpy's comparison and reduction."""
    return all(map(operator.le, map(abs, v.tolist()), limit.tolist()))


def check_early(index: int, x: np.ndarray, u: np.ndarray, n: int, m: int, run_id: int = 0,
                current_run: int = 0, x_abs_len: int | None = None,
                u_abs_len: int | None = None, what: str = '') -> None:
    """The cheap checks, before a sample is held or converted: run, lengths, finiteness.

    What the node runs on a message, and :mod:`~ebf_identifier.io.cdr` on its bytes
    (``x``, ``u`` may be views of either, shapes ``(len,)``); :func:`check_sample` repeats the
    length and finiteness checks on the converted arrays.

    :param run_id: the sample's run id; ``current_run``: the current description's (0: none,
        any run id passes).
    :param x_abs_len, u_abs_len: lengths of x_abs, u_abs, which must be those of x, u (None:
        not checked here).
    :param what: said before a wrong length (e.g. that it is a dimension change mid-run).
    :raises SampleRejected: ``'foreign_run'``, ``'shape'``, ``'non_finite'``, in this order.
    """
    if current_run and run_id != current_run:
        raise SampleRejected('foreign_run', f'sample {index}: run id {run_id}, not the current '
                             f'run\'s {current_run} (PlantDescription.run_id)',
                             index=index, run_id=run_id)
    if x.shape != (n,) or u.shape != (m,):
        raise SampleRejected('shape', f'sample {index}: {what}expected x of length {n} and u '
                             f'of length {m}, got {x.size} and {u.size}',
                             index=index, run_id=run_id)
    if not (np.isfinite(x).all() and np.isfinite(u).all()):
        raise SampleRejected('non_finite', f'sample {index}: non-finite x or u',
                             index=index, run_id=run_id)
    for name, got, want in (('x_abs', x_abs_len, n), ('u_abs', u_abs_len, m)):
        if got is not None and got != want:
            raise SampleRejected('shape', f'sample {index}: expected {name} of length {want}, '
                                 f'got {got}', index=index, run_id=run_id)


def check_sample(index: int, t_ns: int, x: np.ndarray, u: np.ndarray, last, config,
                 samples_total: int | None = None) -> None:
    """Admit sample ``(index, t_ns, x, u)`` after ``last = (index, t_ns, ...)`` (or None).

    :param config: the identifier's config (n, m, x_max, u_max, dt, max_jump).
    :param samples_total: samples in the run, from the plant's description (None: unknown).
    :raises SampleRejected: with the reason and the sample named.
    """
    # the common case in one test: the right lengths, and |x| <= x_max, |u| <= u_max, which
    # also fails for NaN and infinity (the limits are finite); otherwise check in order
    fine = (x.shape == (config.n,) and u.shape == (config.m,)
            and within(x, config.x_max) and within(u, config.u_max))
    if not fine:
        check_early(index, x, u, config.n, config.m,
                    what='a dimension change mid-run: ' if last is not None else '')
        bad_x = np.flatnonzero(np.abs(x) > config.x_max)
        if bad_x.size:
            i = int(bad_x[0])
            what = f'|x{i + 1}| = {abs(x[i]):.6g} > x_max {config.x_max[i]:.6g}'
        else:
            j = int(np.flatnonzero(np.abs(u) > config.u_max)[0])
            what = f'|u{j + 1}| = {abs(u[j]):.6g} > u_max {config.u_max[j]:.6g}'
        raise SampleRejected('envelope', f'sample {index}: {what} (outside the sample '
                             'envelope)')
    step = config.dt_ns
    beyond = beyond_run(index, t_ns, step, samples_total)
    if beyond:
        raise SampleRejected('implausible_jump', beyond)
    problem = step_problem(last, index, t_ns, step, config.max_jump)
    if problem is not None:
        raise SampleRejected(*problem, confirmable=True)


class Timeline:
    """Candidates for a new timeline: samples in a row rejected for timeline reasons.

    :param confirm: samples in a row that confirm it, >= 1.
    """

    def __init__(self, confirm: int = CONFIRM_SAMPLES):
        if confirm < 1:
            raise ValueError(f'confirm: expected >= 1, got {confirm!r}')
        self.confirm = int(confirm)
        self._candidates: list[tuple[int, int]] = []

    def __len__(self) -> int:
        return len(self._candidates)

    def clear(self) -> None:
        """A sample was accepted on the current timeline: no new one is under way."""
        self._candidates.clear()

    def offer(self, index: int, t_ns: int, step_ns: int | None, max_jump: int) -> bool:
        """A sample rejected for a timeline reason (:attr:`SampleRejected.confirmable`);
        True when it confirms a new timeline (the candidates are then cleared)."""
        if self._candidates and step_problem(self._candidates[-1], index, t_ns, step_ns,
                                             max_jump) is None:
            self._candidates.append((index, t_ns))
        else:
            self._candidates = [(index, t_ns)]
        if len(self._candidates) >= self.confirm:
            self._candidates.clear()
            return True
        return False
