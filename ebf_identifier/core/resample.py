"""Resampling mapped signals onto the fixed grid of ``dt``, with staleness and a reference.

Signals arrive at their own rates and times; the identifier needs one sample ``(x, u)`` every
``dt``. :class:`Resampler` takes stamped values (:meth:`Resampler.add`) and returns the grid
points it can decide (:meth:`Resampler.ready`), each either a sample or a miss with its
reason. The same object runs in the ``topic_adapter`` node and in ``ebf_identifier identify``
on a bag, so both make the same samples from the same messages.

The grid. Its origin ``t0`` is the first multiple of ``dt_ns`` at or after the time every
signal has had a value (the latest of their first stamps); grid point ``k`` is at
``t0 + k dt_ns`` and becomes sample ``k`` stamped ``k dt_ns`` (:mod:`.clock`).

The rules, per signal, at grid time ``t`` (``s`` = the staleness limit):

- ``latest``: the value of the newest stamp ``tb <= t``; stale if ``t - tb > s``.
- ``linear``: ``v(t) = vb + (va - vb) (t - tb) / (ta - tb)`` between the newest stamp
  ``tb <= t`` and the oldest ``ta >= t`` (``vb`` if ``ta == tb``); stale if ``t - tb > s``
  or no ``ta <= t + s`` arrives.

A grid time is decided once every signal either has a stamp at or after it, or the newest
stamp of any signal is beyond ``t + s`` (a signal that stopped cannot hold the others up).
A grid time with a stale signal makes no sample: it is a miss whose reason names the
signals. Stamps of one signal that do not increase are dropped and counted.

The reference. Given, or the mean of the first ``T`` seconds of samples
(:class:`Reference`): those samples are held until it is known, then come out as
perturbations ``x - x_ref``, ``u - u_ref`` like every later one.
"""

from collections import Counter
from collections import deque
from dataclasses import dataclass

import numpy as np

from ebf_identifier.core.clock import join_ns
from ebf_identifier.core.clock import ns
from ebf_identifier.core.clock import sample_time_ns

__all__ = ['GridPoint', 'Reference', 'Resampler']


@dataclass(frozen=True)
class GridPoint:
    """One decided grid time: a sample (``values``) or a miss (``reason``).

    :ivar index: sample index k.
    :ivar t_ns: its stamp, ``k dt_ns``.
    :ivar source_ns: the grid time on the signals' clock, ``t0 + k dt_ns``.
    :ivar values: (n + m,) the signals' values (states then inputs), or None for a miss.
    :ivar reason: why there is no sample (``'stale: theta, F'``), or ``''``.
    """

    index: int
    t_ns: int
    source_ns: int
    values: np.ndarray | None
    reason: str = ''


class Resampler:
    """Resample named signals onto a grid of ``dt_ns`` (see the module for the rules).

    :param names: the signals, in the order of the values (states then inputs).
    :param rules: the rule of each, ``'latest'`` or ``'linear'``.
    :param dt_ns: grid step, ns (>= 1).
    :param staleness: the staleness limit, s.
    """

    def __init__(self, names, rules, dt_ns: int, staleness: float):
        self.names = tuple(names)
        self.rules = tuple(rules)
        if len(self.rules) != len(self.names) or set(self.rules) - {'latest', 'linear'}:
            raise ValueError(f'rules: expected latest or linear for each of {self.names}, '
                             f'got {self.rules}')
        if int(dt_ns) < 1:
            raise ValueError(f'dt_ns: expected >= 1, got {dt_ns!r}')
        self.dt_ns = int(dt_ns)
        self.stale_ns = ns(staleness)
        self._buf = {n: deque() for n in self.names}
        self._first = {}
        self._newest = None
        self.t0_ns = None
        self._k = 0
        #: values dropped because their stamp did not increase, by signal
        self.dropped = Counter()
        #: grid times that made no sample, by signal that was stale
        self.missed = Counter()
        self.samples = 0

    def add(self, name: str, t_ns: int, value: float) -> None:
        """Add one value of signal ``name`` at ``t_ns`` (ns on the signals' clock)."""
        buf = self._buf[name]
        t_ns = int(t_ns)
        if buf and t_ns <= buf[-1][0]:
            self.dropped[name] += 1
            return
        buf.append((t_ns, float(value)))
        self._first.setdefault(name, t_ns)
        if self._newest is None or t_ns > self._newest:
            self._newest = t_ns
        if self.t0_ns is None and len(self._first) == len(self.names):
            start = max(self._first.values())
            self.t0_ns = -(-start // self.dt_ns) * self.dt_ns

    def ready(self, now_ns: int | None = None) -> list[GridPoint]:
        """Every grid point that can be decided now, in order.

        :param now_ns: the present time on the signals' clock, if known (a node's receive
            clock): a grid time is also decided once it is older than ``now - staleness``.
        """
        out = []
        if self.t0_ns is None:
            return out
        newest = self._newest if now_ns is None else max(self._newest, int(now_ns))
        while True:
            t = self.t0_ns + sample_time_ns(self._k, self.dt_ns)
            past = newest > t + self.stale_ns
            if not past and any(buf[-1][0] < t for buf in self._buf.values()):
                return out
            out.append(self._decide(t))
            self._k += 1
            self._trim(t + self.dt_ns)

    def _decide(self, t: int) -> GridPoint:
        values, stale = [], []
        for name, rule in zip(self.names, self.rules):
            v = self._value(self._buf[name], rule, t)
            if v is None:
                stale.append(name)
            values.append(v)
        k = self._k
        if stale:
            self.missed.update(stale)
            return GridPoint(k, sample_time_ns(k, self.dt_ns), t, None,
                             f'stale: {", ".join(stale)}')
        self.samples += 1
        return GridPoint(k, sample_time_ns(k, self.dt_ns), t, np.array(values))

    def _value(self, buf, rule: str, t: int):
        before = after = None
        for stamp, v in buf:
            if stamp <= t:
                before = (stamp, v)
            if stamp >= t:
                after = (stamp, v)
                break
        if before is None or t - before[0] > self.stale_ns:
            return None
        if rule == 'latest':
            return before[1]
        if after is None or after[0] - t > self.stale_ns:
            return None
        (tb, vb), (ta, va) = before, after
        if ta == tb:
            return vb
        # linear interpolation between the values either side of t
        return vb + (va - vb) * ((t - tb) / (ta - tb))

    def _trim(self, t_next: int) -> None:
        # keep the newest value before the next grid time and everything after it
        for buf in self._buf.values():
            while len(buf) > 1 and buf[1][0] <= t_next:
                buf.popleft()


class Reference:
    """The reference point: given, or the mean of the first ``seconds`` of samples.

    Feed it the resampler's grid points (:meth:`push`); it returns the samples it can hand
    on -- ``(point, x_abs, u_abs, x, u)`` -- holding those of the window until the mean is
    known.

    :param n: number of states (the first n values).
    :param x_ref: (n,) given reference state, or None to estimate it.
    :param u_ref: (m,) given reference input, or None.
    :param seconds: length of the window, s (for an estimate).
    """

    def __init__(self, n: int, x_ref=None, u_ref=None, seconds: float = 1.0):
        self.n = n
        self.given = x_ref is not None
        self.x_ref = None if x_ref is None else np.asarray(x_ref, dtype=float)
        self.u_ref = None if u_ref is None else np.asarray(u_ref, dtype=float)
        self.window_ns = ns(seconds)
        self._held = []

    @property
    def known(self) -> bool:
        """Whether x_ref, u_ref are known."""
        return self.x_ref is not None

    def push(self, point: GridPoint) -> list[tuple]:
        """Take one decided sample (not a miss); return the samples ready to go out."""
        if self.known:
            return [self._split(point)]
        self._held.append(point)
        if point.t_ns < self.window_ns:
            return []
        return self.finish()

    def finish(self) -> list[tuple]:
        """Fix the reference from what is held (end of data) and release it; [] if nothing."""
        if not self._held:
            return []
        if not self.known:
            window = [p.values for p in self._held if p.t_ns < self.window_ns]
            # reference = the mean of the samples of the first T seconds
            mean = np.mean(window or [p.values for p in self._held], axis=0)
            self.x_ref, self.u_ref = mean[:self.n], mean[self.n:]
        held, self._held = self._held, []
        return [self._split(p) for p in held]

    def _split(self, point: GridPoint) -> tuple:
        x_abs, u_abs = point.values[:self.n], point.values[self.n:]
        return point, x_abs, u_abs, x_abs - self.x_ref, u_abs - self.u_ref


class Adapter:
    """A mapping applied to a stream of messages: values -> grid -> reference -> samples.

    The one path of the ``topic_adapter`` node and of ``identify`` on a bag. Messages may be
    any objects with the mapped fields (rclpy messages, decoded bag messages).

    :param mapping: a :class:`~ebf_identifier.core.mapping.Mapping`.
    :param header_topics: the topics whose signals take their time from ``header.stamp``
        (the others from the receive time passed to :meth:`message`).
    """

    def __init__(self, mapping, header_topics=()):
        self.mapping = mapping
        self.header_topics = frozenset(header_topics)
        self.resampler = Resampler([s.name for s in mapping.signals],
                                   [s.rule for s in mapping.signals], mapping.dt_ns,
                                   mapping.staleness)
        self.reference = Reference(mapping.n, mapping.x_ref, mapping.u_ref,
                                   mapping.reference_seconds)
        self._by_topic = {}
        for s in mapping.signals:
            self._by_topic.setdefault(s.topic, []).append(s)
        #: messages whose mapped field could not be read, by signal; and the last reason
        self.bad_field = Counter()
        self.last_bad_field = ''
        #: grid times that made no sample, by reason (``'stale: theta'``)
        self.missed = Counter()

    def message(self, topic: str, msg, receive_ns: int) -> list[tuple]:
        """Take one message of ``topic``; return the samples that are ready.

        :param receive_ns: its receive time, ns (a node's clock, a bag's log time).
        :returns: ``[(point, x_abs, u_abs, x, u), ...]`` (:class:`Reference.push`).
        """
        if topic in self.header_topics:
            stamp = msg.header.stamp
            t_ns = join_ns(stamp.sec, stamp.nanosec)
        else:
            t_ns = int(receive_ns)
        for s in self._by_topic.get(topic, ()):
            try:
                value = s.value(msg)
            except (LookupError, TypeError, ValueError) as exc:
                self.bad_field[s.name] += 1
                self.last_bad_field = f'{s.topic} {s.field} ({s.name}): {exc}'
                continue
            self.resampler.add(s.name, t_ns, value)
        return self._release(self.resampler.ready())

    def tick(self, now_ns: int) -> list[tuple]:
        """Decide the grid times older than ``now - staleness`` (signals that went silent)."""
        return self._release(self.resampler.ready(now_ns))

    def finish(self) -> list[tuple]:
        """End of data: the samples still held for the reference estimate."""
        return self.reference.finish()

    def _release(self, points) -> list[tuple]:
        out = []
        for p in points:
            if p.values is None:
                self.missed[p.reason] += 1
            else:
                out += self.reference.push(p)
        return out
