"""Integrators picked by name, as scipy's ``METHODS``: ``rk4``, ``hamming``, ``hpcg``."""

from ebf_identifier.core.hpcg import HPCG
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.integrators import RK4

__all__ = ['CONTROLLED', 'METHODS', 'make_integrator']

METHODS = {'rk4': RK4, 'hamming': Hamming, 'hpcg': HPCG}


#: The methods that control their step and take a tolerance.
CONTROLLED = ('hpcg',)


def make_integrator(name: str, tolerance: float | None = None, past_limit: bool = False):
    """Return a new integrator object for ``name`` (one of :data:`METHODS`).

    :param tolerance: the local error tolerance of a controlled method (:data:`CONTROLLED`;
        None: its default); ignored by the others.
    :param past_limit: a controlled method goes on past its halving limit (HPCG's IHLF = 11)
        instead of raising; ignored by the others.
    """
    try:
        cls = METHODS[name]
    except KeyError:
        raise ValueError(
            f'integrator: expected one of {sorted(METHODS)}, got {name!r}') from None
    if name in CONTROLLED:
        return cls(**({} if tolerance is None else {'tolerance': tolerance}),
                   past_limit=past_limit)
    return cls()
