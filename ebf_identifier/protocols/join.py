"""Join buffer: samples held while a consumer that joins a running stream waits to start."""

from collections import deque

from ebf_identifier.protocols.gate import GO
from ebf_identifier.protocols.gate import TIMEOUT
from ebf_identifier.protocols.gate import WAIT

__all__ = ['JoinBuffer']


class JoinBuffer:
    """Items (samples) held until their consumer may start, bounded, every eviction counted.

    An identifier that joins a running experiment holds the samples it receives until it is
    *ready* (the resume estimate, or the plant's description, has come) and ``settle_ns``
    have passed since it was created; :meth:`poll` then says :data:`GO`. If it is not ready
    ``timeout_ns`` after the first item was held, :meth:`poll` says :data:`TIMEOUT` (start
    without). Either way :meth:`release` hands the items over, oldest first, and frees the
    buffer for good. Times are integer ns of the consumer's one clock.

    At most ``max_count`` items and ``max_bytes`` bytes (as the caller sizes them) are held:
    beyond either the oldest are evicted, and an item larger than ``max_bytes`` is not held
    at all. Every one is counted in :attr:`evicted` (and its bytes in
    :attr:`evicted_bytes`), so no item disappears uncounted: ``held + evicted + released``
    is every item given to :meth:`hold`.

    :param max_count: most items held, >= 1.
    :param max_bytes: most bytes held, >= 1.
    :param timeout_ns: ns from the first item held until :data:`TIMEOUT`, >= 0.
    :param settle_ns: ns from ``created_ns`` before anything is released, >= 0.
    :param created_ns: when the consumer started (ns, on the clock ``now`` is on).
    """

    def __init__(self, *, max_count: int, max_bytes: int, timeout_ns: int, settle_ns: int,
                 created_ns: int):
        if max_count < 1 or max_bytes < 1:
            raise ValueError(f'max_count, max_bytes: expected >= 1, got {max_count!r}, '
                             f'{max_bytes!r}')
        if timeout_ns < 0 or settle_ns < 0:
            raise ValueError(f'timeout_ns, settle_ns: expected >= 0, got {timeout_ns!r}, '
                             f'{settle_ns!r}')
        self.max_count, self.max_bytes = int(max_count), int(max_bytes)
        self.timeout, self.settle, self.created = int(timeout_ns), int(settle_ns), created_ns
        self.evicted = 0
        self.evicted_bytes = 0
        self.released = 0
        #: when the first item was held, ns (None: nothing held yet)
        self.since: int | None = None
        self.closed = False
        self._items: deque = deque()
        self._bytes = 0

    def __len__(self) -> int:
        return len(self._items)

    @property
    def nbytes(self) -> int:
        """Bytes held."""
        return self._bytes

    def peek(self):
        """The oldest item held (None: nothing held)."""
        return self._items[0][0] if self._items else None

    def hold(self, now: int, item, nbytes: int) -> None:
        """Hold ``item`` (of ``nbytes`` bytes) at ``now`` (ns), evicting the oldest beyond
        the bounds.

        :raises RuntimeError: after :meth:`release` (the buffer is closed).
        """
        if self.closed:
            raise RuntimeError('the join buffer is closed: the consumer has started')
        if self.since is None:
            self.since = now
        nbytes = max(int(nbytes), 0)
        if nbytes > self.max_bytes:
            self.evicted += 1
            self.evicted_bytes += nbytes
            return
        self._items.append((item, nbytes))
        self._bytes += nbytes
        while len(self._items) > self.max_count or self._bytes > self.max_bytes:
            _, size = self._items.popleft()
            self._bytes -= size
            self.evicted += 1
            self.evicted_bytes += size

    def poll(self, now: int, ready: bool) -> str:
        """At ``now`` (ns): :data:`WAIT`, :data:`GO` (ready and settled) or :data:`TIMEOUT`
        (settled, not ready ``timeout_ns`` after the first item); WAIT while nothing has
        been held."""
        if self.closed or self.since is None or now - self.created < self.settle:
            return WAIT
        if ready:
            return GO
        return TIMEOUT if now - self.since >= self.timeout else WAIT

    def release(self) -> list:
        """The items held, oldest first; the buffer is then empty and closed."""
        items = [item for item, _ in self._items]
        self.released += len(items)
        self._items.clear()
        self._bytes = 0
        self.closed = True
        return items
