"""Where batches run: in this process (the default) or on a Dask cluster.

A task is one whole batch: :func:`~.batch.evaluate_batch` of a problem and a list of
members. Both runners return the results in the order the batches were given, and each
batch is computed by the same function on the same data, so the results do not depend on
where they ran (on one machine, bit for bit; across machines as far as their numpy builds
agree, see docs/tuning.md).

- :class:`InProcess`: one batch after the other, here.
- :class:`DaskRunner`: ``distributed.Client(address)``; each problem is scattered to the
  workers once, each batch submitted as one task, the results gathered in order. The
  workers need this package importable (the same environment, e.g. ``source tools/env.sh``).
"""

from ebf_identifier.core.errors import UserError
from ebf_identifier.studies.tuning.batch import evaluate_batch

__all__ = ['DaskRunner', 'InProcess', 'make_runner']


class InProcess:
    """Evaluate batches one after the other in this process."""

    where = 'in-process'

    def map(self, problems, batches, metrics=None) -> list:
        """``[evaluate_batch(p, b) for p, b in zip(problems, batches)]``."""
        return [evaluate_batch(p, b, metrics) for p, b in zip(problems, batches)]

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DaskRunner:
    """Evaluate batches as tasks on the Dask cluster of the scheduler at ``address``.

    :param address: ``tcp://HOST:PORT`` of a running ``dask scheduler``.
    :param timeout: s to wait for the scheduler to answer.
    :raises UserError: the scheduler cannot be reached (one line).
    """

    def __init__(self, address: str, timeout: float = 30.0):
        from distributed import Client
        if '://' not in address:
            raise UserError(f'--scheduler {address}: expected tcp://HOST:PORT, '
                            'e.g. tcp://hosta:8786')
        try:
            self.client = Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            why = str(exc).splitlines()[0] if str(exc) else ''
            raise UserError(f'--scheduler {address}: no Dask scheduler answered '
                            f'({type(exc).__name__}: {why})') from None
        self.where = f'Dask at {address}'
        self._scattered = {}

    def _remote(self, problem):
        key = id(problem)
        if key not in self._scattered:
            # one copy of the samples per worker, not one per task
            self._scattered[key] = (problem, self.client.scatter(problem, broadcast=True,
                                                                 hash=False))
        return self._scattered[key][1]

    def map(self, problems, batches, metrics=None) -> list:
        """Submit one task per batch; the results in the order of ``batches``."""
        futures = [self.client.submit(evaluate_batch, self._remote(p), list(b), metrics,
                                      pure=False)
                   for p, b in zip(problems, batches)]
        return self.client.gather(futures)

    def close(self) -> None:
        """Close the client (the cluster keeps running)."""
        self._scattered.clear()
        self.client.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def make_runner(scheduler: str | None):
    """:class:`InProcess` without a scheduler, else a :class:`DaskRunner` on it."""
    return InProcess() if not scheduler else DaskRunner(scheduler)
