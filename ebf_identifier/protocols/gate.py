"""Start gate: wait until enough peers are there, then a settle time; or time out."""

__all__ = ['GO', 'StartGate', 'TIMEOUT', 'WAIT']

WAIT, GO, TIMEOUT = 'wait', 'go', 'timeout'


class StartGate:
    """When a publisher may start: the peers it needs are there and have had time to match.

    :meth:`update` is called periodically with the counts seen now (subscriptions to a topic,
    publishers of another). Once every count reaches its requirement and stays there for
    ``settle_ns``, the answer is :data:`GO`; a count that drops starts the settle time again.
    If the requirements are still unmet ``timeout_ns`` after the first update, it is
    :data:`TIMEOUT`. Both are final. Times are integer ns of the sender's one clock.

    :param required: ``{label: count}``, e.g. ``{'on /ebf/plant/sample': 2}``; the label
        names the count in :attr:`reason` ("1/2 on /ebf/plant/sample").
    :param settle_ns: ns the requirements must hold before GO (DDS endpoint matching), >= 0.
    :param timeout_ns: ns the requirements may stay unmet, >= 0.
    """

    def __init__(self, required: dict, *, settle_ns: int, timeout_ns: int):
        if settle_ns < 0 or timeout_ns < 0:
            raise ValueError(f'settle_ns, timeout_ns: expected >= 0, got {settle_ns!r}, '
                             f'{timeout_ns!r}')
        self.required = {str(k): int(v) for k, v in required.items()}
        self.settle, self.timeout = int(settle_ns), int(timeout_ns)
        self.state = WAIT
        self._counts: dict = {}
        self._since: int | None = None
        self._ready_since: int | None = None

    def update(self, now: int, counts: dict) -> str:
        """The counts seen at ``now`` (ns); returns :data:`WAIT`, :data:`GO` or
        :data:`TIMEOUT`."""
        if self.state != WAIT:
            return self.state
        self._counts = {k: int(counts.get(k, 0)) for k in self.required}
        if self._since is None:
            self._since = now
        if all(self._counts[k] >= n for k, n in self.required.items()):
            if self._ready_since is None:
                self._ready_since = now
            if now - self._ready_since >= self.settle:
                self.state = GO
        else:
            self._ready_since = None
            if now - self._since >= self.timeout:
                self.state = TIMEOUT
        return self.state

    @property
    def reason(self) -> str:
        """The last counts against the requirements: ``'1/2 on /a, 0/1 on /b'``."""
        return ', '.join(f'{self._counts.get(k, 0)}/{n} {k}' for k, n in self.required.items())
