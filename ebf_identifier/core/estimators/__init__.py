"""Online estimators of G, H behind one protocol: the Lyapunov identifier and three standard
alternatives (RLS with forgetting, a Kalman filter on the parameters, a normalised gradient).

The protocol (:class:`Estimator`) is the :class:`~ebf_identifier.core.identifier.Identifier`'s
public API: samples ``(t_ns, x, u)`` go in through :meth:`update` (one) or :meth:`run`
(arrays), an :class:`~ebf_identifier.core.estimate.Estimate` of G, H and the estimator's
state comes out, with its ``method``; rejected samples raise
:class:`~ebf_identifier.core.admission.SampleRejected` and change nothing. The discrete
estimators (:class:`~.discrete.DiscreteEstimator`) subclass the identifier and replace only
its step between two samples, so admission, gaps, guard and resume are one code path.

:func:`make_estimator` builds one from a configuration and :class:`~.rules.MethodSettings`;
scenarios, the node, ``offline``, ``replay --offline`` and ``identify`` all go through
:func:`ebf_identifier.core.build.build_estimator`, which calls it.
"""

from typing import Protocol
from typing import runtime_checkable

from ebf_identifier.core.estimators.discrete import DiscreteEstimator
from ebf_identifier.core.estimators.rules import METHODS
from ebf_identifier.core.estimators.rules import MethodSettings
from ebf_identifier.core.identifier import Identifier

__all__ = ['DiscreteEstimator', 'Estimator', 'METHODS', 'MethodSettings', 'make_estimator']


@runtime_checkable
class Estimator(Protocol):
    """What every estimator offers (the nodes and commands use nothing else)."""

    method: str
    config: object
    samples_missed: int
    gaps: int
    gap_restarts: int
    divergences: int

    def update(self, t_ns: int, x, u, index: int | None = None): ...

    def run(self, t_ns, X, U, index=None): ...

    def resume_from(self, estimate, u=None) -> None: ...

    def set_config(self, config) -> None: ...

    def state_vector(self): ...


def make_estimator(config, settings: MethodSettings | None = None, *, A=None, B=None,
                   samples_total: int | None = None) -> Estimator:
    """The estimator of ``settings.method`` (default: the Lyapunov identifier)."""
    if settings is None or settings.method == 'lyapunov':
        return Identifier(config, A=A, B=B, samples_total=samples_total)
    return DiscreteEstimator(config, settings, A=A, B=B, samples_total=samples_total)
