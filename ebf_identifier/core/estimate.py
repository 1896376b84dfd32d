"""The estimate record: one definition of what the identifier reports for each sample.

:class:`Estimate` is the record. Each of its fields carries its metadata (shape kind,
dtype, unit, the ``IdentifierEstimate`` message field and a description); :data:`FIELDS`
lists them in order as :class:`FieldSpec` objects, and everything else derives from it:
:class:`History` (the record of a whole run, N samples first, plus ``x`` and ``u``), the
message conversion (:mod:`ebf_identifier.ros.conversions`), the keys of a results file and the
CSV columns (:mod:`ebf_identifier.io.results`). A new field is added here (and in the
``.msg``); its conversion to and from messages, histories and files follows.

Shape kinds, for a plant of n states and m inputs: ``'scalar'`` (), ``'n'`` (n,),
``'nn'`` (n, n), ``'nm'`` (n, m); matrices are row-major in messages.

Time: ``t_ns`` is the sample's stamp in integer nanoseconds (:mod:`.clock`); ``t`` in
seconds is derived from it by :func:`.clock.seconds`, never stored beside it.
"""

from dataclasses import dataclass
from dataclasses import field
from dataclasses import fields
from dataclasses import make_dataclass

import numpy as np

from ebf_identifier.core.clock import seconds

__all__ = ['Estimate', 'FIELDS', 'FieldSpec', 'History', 'SHAPES', 'history_from_estimates',
           'percent_error']

#: The shape kinds of a field.
SHAPES = ('scalar', 'n', 'nn', 'nm')


@dataclass(frozen=True)
class FieldSpec:
    """What one field of the record is.

    :ivar name: attribute of :class:`Estimate` and :class:`History`, key of a results file.
    :ivar shape: one of :data:`SHAPES`.
    :ivar dtype: ``int`` or ``float``.
    :ivar msg: the ``IdentifierEstimate`` field (``'header.stamp'`` for the stamp); also
        the stem of the CSV columns (``g11``, ``y1``).
    :ivar unit: unit of the values.
    :ivar description: one line.
    """

    name: str
    shape: str
    dtype: type
    msg: str
    unit: str
    description: str

    def dims(self, n: int, m: int) -> tuple[int, ...]:
        """The array shape of one value for n states and m inputs (``()`` for a scalar)."""
        return {'scalar': (), 'n': (n,), 'nn': (n, n), 'nm': (n, m)}[self.shape]


def percent_error(err: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Eq. 49: ``100 e_i / x_i`` in percent; NaN where ``x_i == 0`` (undefined there).

    Also NaN where the quotient overflows (``x_i`` subnormal): never infinite.
    """
    with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
        out = 100.0 * err / x
    # x_i = 0 gives inf or nan (0/0), an overflow inf: all undefined
    out[~np.isfinite(out)] = np.nan
    return out


def _f(shape: str, dtype: type, msg: str, unit: str, description: str):
    if shape not in SHAPES or dtype not in (int, float):
        raise ValueError(f'field spec: shape {shape!r}, dtype {dtype!r}')
    return field(metadata={'spec': (shape, dtype, msg, unit, description)})


@dataclass(frozen=True)
class Estimate:
    """The identifier's output for one sample (the IdentifierEstimate message, as arrays).

    Matrices are (n, n) / (n, m) arrays; errors in the units of the states; percent errors
    in percent. ``t`` (s) is derived from ``t_ns``.
    """

    index: int = _f('scalar', int, 'index', '1', 'index of the sample this estimate answers')
    t_ns: int = _f('scalar', int, 'header.stamp', 'ns', 'stamp of that sample')
    G: np.ndarray = _f('nn', float, 'g', '1/s', 'estimated state coefficients G')
    H: np.ndarray = _f('nm', float, 'h', 'state/(input s)', 'estimated input coefficients H')
    y: np.ndarray = _f('n', float, 'y', 'state', 'identifier state y')
    e: np.ndarray = _f('n', float, 'e', 'state', 'identification error e = y - x')
    x_linear: np.ndarray = _f('n', float, 'x_linear', 'state', 'linear model state')
    e_linear: np.ndarray = _f('n', float, 'e_linear', 'state', 'linear model error x_linear - x')
    percent_error: np.ndarray = _f('n', float, 'percent_error', '%',
                                   'eq. 49: 100 e_i / x_i (NaN where x_i = 0)')
    percent_error_linear: np.ndarray = _f('n', float, 'percent_error_linear', '%',
                                          'eq. 49 of the linear model')
    normalized_error: np.ndarray = _f('n', float, 'normalized_error', '%',
                                      'e_i in percent of the peak |x_i| so far')
    normalized_error_linear: np.ndarray = _f('n', float, 'normalized_error_linear', '%',
                                             'the same for the linear model')
    lyapunov: float = _f('scalar', float, 'lyapunov', 'state^2', 'e^T P e (eq. 9)')
    gamma: np.ndarray = _f('nn', float, 'gamma_gains', '1', 'gains Gamma in force')
    lam: np.ndarray = _f('nm', float, 'lambda_gains', '1', 'gains Lambda in force')
    gains_revision: int = _f('scalar', int, 'gains_revision', '1',
                             'accepted run-time gain changes so far')
    samples_missed: int = _f('scalar', int, 'samples_missed', '1',
                             'samples not processed before this one')
    step_halvings: int = _f('scalar', int, 'step_halvings', '1',
                            "sub-step halvings of the 'hpcg' integrator so far")
    step_doublings: int = _f('scalar', int, 'step_doublings', '1',
                             "sub-step doublings of the 'hpcg' integrator so far")
    frozen_g: np.ndarray = _f('nn', float, 'frozen_g', '1', '1.0 where adaptation of G is '
                              'frozen (identifier.monitor.freeze_unexcited), else 0.0')
    frozen_h: np.ndarray = _f('nm', float, 'frozen_h', '1', 'the same for H')
    #: the estimator that made it (``identifier.method``); constant over a run, so not a
    #: column of :data:`FIELDS` (the message's ``method``)
    method: str = 'lyapunov'

    @property
    def t(self) -> float:
        """Sample time, s (from :attr:`t_ns`)."""
        return seconds(self.t_ns)

    @classmethod
    def trusted(cls, **values) -> 'Estimate':
        """The estimate of ``values`` (every field, by name), for the identifier's hot path:
        the same object as ``Estimate(**values)`` without the generated ``__init__``'s
        frozen per-field assignments (about 20 of them, a few microseconds per sample)."""
        est = object.__new__(cls)
        est.__dict__.update(values)
        return est

    #: numbers of states and of inputs, from the shape of H (n, m)
    n = property(lambda self: self.H.shape[0], doc='Number of states.')
    m = property(lambda self: self.H.shape[1], doc='Number of inputs.')


#: The fields of :class:`Estimate`, in order.
FIELDS: tuple[FieldSpec, ...] = tuple(FieldSpec(f.name, *f.metadata['spec'])
                                      for f in fields(Estimate) if 'spec' in f.metadata)


def _history_t(self) -> np.ndarray:
    """Sample times, s, shape (N,) (from ``t_ns``)."""
    return seconds(self.t_ns)


#: Estimates of a whole run, stacked along the first axis (N samples): every field of
#: :data:`FIELDS` with shape (N, ...), plus ``x`` (N, n) and ``u`` (N, m), the samples'
#: state and input perturbations, and ``t`` (N,) s derived from ``t_ns``.
History = make_dataclass(
    'History', [('x', np.ndarray), ('u', np.ndarray)] + [(s.name, np.ndarray) for s in FIELDS],
    frozen=True, namespace={'t': property(_history_t)})
History.__module__ = __name__
History.__doc__ = """Estimates of a whole run, stacked along the first axis (N samples).

Every field of the record (:data:`FIELDS`) with shape (N, ...); ``x`` (N, n) and ``u``
(N, m), the samples' perturbations; ``t`` (N,) s derived from ``t_ns``.
"""


def history_from_estimates(estimates, X, U) -> History:
    """Stack estimates of N samples and their samples' ``X`` (N, n), ``U`` (N, m).

    The one way a :class:`History` is made (batch run, joint integration, a bag).
    """
    estimates = list(estimates)
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float)
    N = len(estimates)
    if X.ndim != 2 or U.ndim != 2 or len(X) != N or len(U) != N:
        raise ValueError(f'history: expected X (N, n) and U (N, m) for N = {N} estimates, '
                         f'got {X.shape} and {U.shape}')
    n, m = X.shape[1], U.shape[1]
    cols = {}
    for spec in FIELDS:
        shape = (N,) + spec.dims(n, m)
        cols[spec.name] = np.array([getattr(e, spec.name) for e in estimates],
                                   dtype=np.int64 if spec.dtype is int else float
                                   ).reshape(shape)
    return History(x=X, u=U, **cols)
