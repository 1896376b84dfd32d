"""The identifier of a system without a scenario, from a file of ``identifier.*`` parameters.

A user's own (mapped) system has no plant model: n and m come from the file's C and Lambda,
dt from the plant's description (live) or the mapping (a bag), and the linear model that
the errors are compared with is fitted by least squares (:func:`fit_model`) or absent.
:func:`identifier_file` is what the live identifier node reads
(``--params-file identifier.yaml``); ``identify`` (:mod:`ebf_identifier.offline.identify`)
builds the same configuration with a fitted model (:func:`identifier_config`).
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from ebf_identifier.core.build import build_estimator
from ebf_identifier.core.build import build_identifier
from ebf_identifier.core.build import build_method
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.fit import FitError
from ebf_identifier.core.fit import fit_linear
from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.schema import checked_values
from ebf_identifier.core.schema import schedule_parameters

__all__ = ['IdentifierFile', 'Model', 'fit_model', 'identifier_config', 'identifier_file']


@dataclass(frozen=True)
class Model:
    """The linear model the errors are compared against: A, B and what it is, or why none."""

    A: np.ndarray
    B: np.ndarray
    fitted: bool
    description: str


def fit_model(X, U, dt: float, train_fraction: float, index=None) -> Model:
    """Fit A, B on the first ``train_fraction`` of the samples; zeros and the reason if not.

    ``index`` (N,): the samples' grid indices; pairs across a gap are not fitted.
    """
    n, m = X.shape[1], U.shape[1]
    train = slice(0, max(2, int(round(train_fraction * len(X)))))
    try:
        fit = fit_linear(X, U, dt, train, index)
    except FitError as exc:
        return Model(np.zeros((n, n)), np.zeros((n, m)), False,
                     f'none: no linear model could be fitted ({exc}); the comparison with '
                     'a linear model is left out')
    return Model(fit.A, fit.B, True, fit.description)


def _identifier_values(flat: dict) -> dict:
    """The ``identifier.*`` parameters of ``flat``, type-checked, defaults filled in.

    :raises ConfigError: an unknown ``identifier.*`` parameter, a missing or mistyped one.
    """
    params = [p for p in PARAMETERS if p.name.startswith('identifier.')]
    for name in flat.get('identifier.schedules') or []:
        params += schedule_parameters(name)
    schema = {p.name: p for p in params}
    unknown = sorted(k for k in flat if k.startswith('identifier.') and k not in schema)
    if unknown:
        raise ConfigError(f'unknown parameter(s) {unknown}')
    return checked_values(flat, schema.values())


def identifier_config(flat: dict, n: int, m: int, dt: float | None, model: Model):
    """The identifier's configuration from the ``identifier.*`` parameters of a file.

    ``identifier.G0`` / ``H0`` empty start from the fitted model (an error if none was fitted).
    ``dt`` (s) None: not known yet (the live node takes the plant's).

    :raises ConfigError: naming the parameter.
    """
    values = {'simulation.dt': dt, **_identifier_values(flat)}
    build_method(values)                                   # validates identifier.method
    if not model.fitted:
        for key in ('identifier.G0', 'identifier.H0'):
            if not values[key]:
                raise ConfigError(f'empty, and there is no fitted model to start from '
                                  f'({model.description})', parameter=key)
    return build_identifier(values, np.zeros((n, n)) + model.A, np.zeros((n, m)) + model.B)


@dataclass(frozen=True)
class IdentifierFile:
    """The identifier of a system without a scenario (a mapped one), from its ``identifier.*``
    file: what the identifier node needs of a :class:`~ebf_identifier.core.scenario.Scenario`.

    :ivar name: what the node calls the system (the plant description's scenario, once known).
    :ivar dt: None: the sample period is the plant description's.
    :ivar identifier: the configuration (``dt`` None).
    :ivar A: (n, n) and ``B`` (n, m): the linear model of the estimates' ``x_linear``; the
        initial G0, H0, the only linear model a live identifier has (its report fits one).
    :ivar parameters: the typed ``identifier.*`` values it was built from.
    """

    name: str
    dt: float | None
    identifier: IdentifierConfig
    A: np.ndarray
    B: np.ndarray
    parameters: dict = field(repr=False)

    def with_parameters(self, **changes) -> 'IdentifierFile':
        """A copy with dotted-name parameters changed, validated as the file was."""
        return identifier_file({**self.parameters, **changes}, self.name)

    def make_identifier(self, config=None, samples_total: int | None = None):
        """A new estimator (``identifier.method``), as :meth:`Scenario.make_identifier
        <ebf_identifier.core.scenario.Scenario.make_identifier>`: the one factory."""
        return build_estimator(self.parameters, config or self.identifier, A=self.A, B=self.B,
                               samples_total=samples_total)


def _dimensions(values: dict) -> tuple[int, int]:
    """n from the n*n values of ``identifier.C``, m from the n*m of ``identifier.Lambda``."""
    c, lam = len(values['identifier.C']), len(values['identifier.Lambda'])
    n = math.isqrt(c)
    if n == 0 or n * n != c:
        raise ConfigError(f'expected n*n values (C of the n states, row-major), got {c}',
                          parameter='identifier.C')
    if lam == 0 or lam % n:
        raise ConfigError(f'expected n*m values (n = {n} from identifier.C, m inputs, '
                          f'row-major), got {lam}', parameter='identifier.Lambda')
    return n, lam // n


def identifier_file(flat: dict, name: str = 'mapped') -> IdentifierFile:
    """The identifier of a file with ``identifier.*`` parameters only (no plant, no program).

    n and m are those of C (n*n values) and Lambda (n*m); the node checks them against the
    plant description. G0 and H0 must be given: there is no linearisation to default to,
    and live no fitted model either.

    :raises ConfigError: naming the parameter (``identifier.G0: empty: ...``).
    """
    values = _identifier_values(flat)
    n, m = _dimensions(values)
    for key, size in (('identifier.G0', n * n), ('identifier.H0', n * m)):
        if not values[key]:
            raise ConfigError(f'empty: without a scenario there is no linear model to start '
                              f'from; give the initial {key[-2]} ({size} values row-major, '
                              f'n = {n}, m = {m}), e.g. the A, B that identify fitted',
                              parameter=key)
    model = Model(np.zeros((n, n)), np.zeros((n, m)), False, 'none')
    config = identifier_config(values, n, m, None, model)
    return IdentifierFile(name=name, dt=None, identifier=config, A=config.G0.copy(),
                          B=config.H0.copy(), parameters=values)
