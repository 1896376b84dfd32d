"""Integrators picked by name, as scipy's ``METHODS``: ``rk4``, ``hamming``, ``hpcg``."""

from ebf_identifier.core.hpcg import HPCG
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.integrators import RK4

__all__ = ['CONTROLLED', 'METHODS', 'make_integrator']

METHODS = {'rk4': RK4, 'hamming': Hamming, 'hpcg': HPCG}


#: The methods that control their step and take a tolerance.
CONTROLLED = ('hpcg',)


def make_integrator(name: str, tolerance: float | None = None):
    """Return a new integrator object for ``name`` (one of :data:`METHODS`).

    :param tolerance: the local error tolerance of a controlled method (:data:`CONTROLLED`;
        None: its default); ignored by the others.
    """
    try:
        cls = METHODS[name]
    except KeyError:
        raise ValueError(
            f'integrator: expected one of {sorted(METHODS)}, got {name!r}') from None
    if name in CONTROLLED and tolerance is not None:
        return cls(tolerance=tolerance)
    return cls()
