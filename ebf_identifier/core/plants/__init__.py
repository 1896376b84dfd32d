"""Plant models: the nonlinear spring (section III) and the EBF/STOL aircraft (appendix A).

Every plant follows :class:`~ebf_identifier.core.plants.base.Plant`: ``f(t, x, u) -> xdot``
with 1-D absolute arrays, a reference point ``x_ref``, ``u_ref``, named parameters, a
validity envelope and the reference values of the identifier's varying elements.

    plant = make_plant('ebf_stol', thrust_input='T', pitch_sign='S')
"""

import dataclasses

from ebf_identifier.core.plants.base import Plant
from ebf_identifier.core.plants.ebf_stol import EbfStolPlant
from ebf_identifier.core.plants.ebf_stol import transition_target
from ebf_identifier.core.plants.spring import SpringPlant

__all__ = ['PLANTS', 'EbfStolPlant', 'Plant', 'SpringPlant', 'make_plant',
           'transition_target']

PLANTS = {'spring': SpringPlant, 'ebf_stol': EbfStolPlant}


def make_plant(name: str, **params) -> Plant:
    """Build a plant by name.

    :param name: a key of :data:`PLANTS` ('spring' or 'ebf_stol').
    :param params: the plant's keyword parameters (spring: eps1, eps2; ebf_stol:
        thrust_input, pitch_sign, coefficients).
    :raises ValueError: unknown name or parameter (the message names it and lists the valid
        ones), or an invalid parameter value.
    """
    if name not in PLANTS:
        raise ValueError(f'unknown plant {name!r}; valid plants: {", ".join(PLANTS)}')
    cls = PLANTS[name]
    valid = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = [key for key in params if key not in valid]
    if unknown:
        raise ValueError(f'unknown parameter {unknown[0]!r} for plant {name!r}; valid '
                         f'parameters: {", ".join(valid)}')
    return cls(**params)
