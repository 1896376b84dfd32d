"""A mapping applied to a bag recorded elsewhere: samples, a fitted linear model, estimates.

``ebf_identifier identify BAG --map mapping.yaml --config identifier.yaml`` runs this. The
steps are the live graph's, in one process:

1. :func:`samples_from_bag`: the bag's mapped topics, decoded with the bag's own schemas
   (:class:`~ebf_identifier.bag.foreign.ForeignBag`), through the same core
   :class:`~ebf_identifier.core.resample.Adapter` as the ``topic_adapter`` node: the same
   samples from the same messages. The receive time is the bag's log time.
2. :func:`fit_model`: no A, B are known, so the linear model is fitted by least squares on
   the training window (:func:`~ebf_identifier.core.fit.fit_linear`); when that fails the
   comparison is left out and the reason kept.
3. :func:`identifier_config` + :func:`run_identifier`: the core identifier over the samples,
   with the ``identifier.*`` parameters of a scenario file (without plant or program).
4. :func:`summary_lines`: the report's text (which linear model, errors, free-run errors).

The same ``identifier.*`` file runs the live identifier node of a mapped system
(:func:`identifier_file`: n, m from the file's C and Lambda, dt from the plant's description),
and the report of its bag fits the linear model as step 2 does (:func:`linear_model_errors`).
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from ebf_identifier.bag.errors import BagError
from ebf_identifier.core.build import build_estimator
from ebf_identifier.core.build import build_identifier
from ebf_identifier.core.build import build_method
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.core.fit import FitError
from ebf_identifier.core.fit import fit_linear
from ebf_identifier.core.fit import free_run_error
from ebf_identifier.core.fit import whole_window
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier import SampleRejected
from ebf_identifier.core.resample import Adapter
from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.schema import checked_values
from ebf_identifier.core.schema import schedule_parameters
from ebf_identifier.errors import ConfigError

__all__ = ['IdentifierFile', 'Model', 'fit_model', 'free_run_tracked', 'identifier_config',
           'identifier_file', 'linear_model_errors', 'run_identifier', 'samples_from_bag',
           'summary_lines']


def samples_from_bag(bag, mapping) -> tuple[list, Adapter]:
    """The mapped samples of a :class:`~ebf_identifier.bag.foreign.ForeignBag`.

    :returns: ``([(point, x_abs, u_abs, x, u), ...], adapter)`` (the adapter has the counts).
    :raises BagError: a mapped topic missing from the bag or of another type (one line).
    :raises ConfigError: a field path the bag's schema of the type does not have.
    """
    for s in mapping.signals:
        topic = bag.topics.get(s.topic)
        if topic is None:
            raise BagError(f'{bag.path}: no topic {s.topic} (mapping.signal.{s.name}.topic); '
                           f'its topics: {", ".join(sorted(bag.topics)) or "none"}')
        if topic.type != s.type:
            raise BagError(f'{bag.path}: topic {s.topic} is {topic.type or "untyped"}, the '
                           f'mapping says {s.type} (mapping.signal.{s.name}.type)')
    try:
        mapping.check_fields(bag.fields_of)
    except ConfigError as exc:
        raise exc.at(f'{bag.path} schemas') from None
    header = {s.topic for s in mapping.signals if mapping.time == 'auto' and
              bag.fields_of(s.type).get('header') in ('std_msgs/Header', 'std_msgs/msg/Header')}
    adapter = Adapter(mapping, header)
    out = []
    for topic, msg, log_ns in bag.messages(mapping.topics):
        out += adapter.message(topic, msg, log_ns)
    out += adapter.finish()
    if not out:
        raise BagError(f'{bag.path}: the mapping made no sample (missed: '
                       f'{dict(adapter.missed) or "none"}; unreadable fields: '
                       f'{adapter.last_bad_field or "none"})')
    return out, adapter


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


def linear_model_errors(model: Model, history) -> np.ndarray:
    """(N, n) ``x_linear - x`` of ``model`` beside the samples of ``history``, units of the states.

    The core identifier's own ``x_linear`` (eq. of the linear model, integrated by RK4 across
    the same sample intervals and restarted at the same gaps), with every gain 0 and G0, H0 =
    A, B, so that nothing else changes it: what a run with this linear model records.
    """
    n, m = model.B.shape
    config = IdentifierConfig(C=-np.eye(n), P=np.eye(n), Gamma=np.zeros((n, n)),
                              Lambda=np.zeros((n, m)), G0=model.A, H0=model.B, vary=())
    core = Identifier(config, A=model.A, B=model.B)
    return core.run(history.t_ns, history.x, history.u, history.index).e_linear


def run_identifier(samples, config, model: Model, flat: dict | None = None):
    """The core estimator (``identifier.method`` of ``flat``, checked by
    :func:`identifier_config`; default the Lyapunov identifier) over the samples; returns
    ``(history, accepted, rejected)``."""
    core = build_estimator(flat or {}, config, A=model.A, B=model.B)
    estimates, accepted, rejected = [], [], {}
    for point, x_abs, u_abs, x, u in samples:
        try:
            estimates.append(core.update(point.t_ns, x, u, index=point.index))
        except SampleRejected as exc:
            rejected[exc.reason] = rejected.get(exc.reason, 0) + 1
            continue
        accepted.append((point, x_abs, u_abs, x, u))
    history = history_from_estimates(estimates, [a[3] for a in accepted],
                                     [a[4] for a in accepted])
    return history, accepted, rejected


def free_run_tracked(history, dt: float, steps: int, start: int) -> np.ndarray:
    """Rms free-run error of xdot = G x + H u with G, H of each window's first sample.

    The windows of ``steps`` samples from ``start`` on (those with a gap inside left out)
    each run :func:`~ebf_identifier.core.fit.free_run_error`'s RK4 from their first sample;
    here all windows are integrated at once, as a stack, with the same operations in the
    same order (``np.matmul`` on a stack rounds as on one matrix; the sums over a window's
    steps and over the windows are sequential, as ``np.cumsum`` sums), so the result is
    :func:`~ebf_identifier.core.fit.free_run_error`'s window by window, bit for bit
    (``tests/unit/test_identify.py``), at the cost of one window.
    """
    X, U = np.asarray(history.x, dtype=float), np.asarray(history.u, dtype=float)
    n = X.shape[1]
    k0s = np.array([k0 for k0 in range(start, len(X) - steps, steps)
                    if whole_window(history.index, k0, steps)], dtype=int)
    if not k0s.size:
        return np.full(n, np.nan)
    A = np.asarray(history.G, dtype=float)[k0s]
    B = np.asarray(history.H, dtype=float)[k0s]
    rows = k0s[:, None] + np.arange(steps + 1)
    Xw, Uw = X[rows], U[rows]                   # (W, steps + 1, n), (W, steps + 1, m)
    h = dt / 4

    def rhs(x, u):
        return np.matmul(A, x[:, :, None])[:, :, 0] + np.matmul(B, u[:, :, None])[:, :, 0]

    x = Xw[:, 0].copy()
    sq = np.empty((steps, len(k0s), n))
    blown = np.zeros(len(k0s), dtype=bool)
    with np.errstate(over='ignore', invalid='ignore'):
        for k in range(steps):
            u = Uw[:, k]
            for _ in range(4):
                k1 = rhs(x, u)
                k2 = rhs(x + 0.5 * h * k1, u)
                k3 = rhs(x + 0.5 * h * k2, u)
                k4 = rhs(x + h * k3, u)
                x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            # free_run_error gives inf for a window whose state is not finite
            blown |= ~np.isfinite(x).all(axis=1)
            sq[k] = (x - Xw[:, k + 1]) ** 2
        e = np.sqrt(np.cumsum(sq, axis=0)[-1] / steps)      # (W, n): each window's rms
        e[blown] = np.inf
        total = np.cumsum(e ** 2 * steps, axis=0)[-1]
    return np.sqrt(total / (steps * len(k0s)))


def summary_lines(mapping, history, model: Model, horizon_s: float, train_fraction: float,
                  missed: dict, title: str = 'identified from a bag') -> list[str]:
    """The report's markdown: the linear model used, rms errors, free-run errors.

    ``history.e_linear`` must be the error of ``model`` (the run's, or
    :func:`linear_model_errors`); ``missed``: grid times missed by reason.
    """
    X, U, N = history.x, history.u, len(history.x)
    test0 = int(round(train_fraction * N))
    steps = max(1, int(round(horizon_s / mapping.dt)))
    lines = [f'# {mapping.name}: {title}', '',
             f'{N} samples at dt = {mapping.dt} s ({seconds(int(history.t_ns[-1])):.2f} s); '
             f'grid times missed: {sum(missed.values())} {dict(missed) or ""}', '',
             f'Linear model: {model.description}.', '']
    names = [s.name for s in mapping.states]
    units = [s.unit for s in mapping.states]
    rms = np.sqrt(np.mean(history.e[test0:] ** 2, axis=0))
    G, H = history.G[-1], history.H[-1]
    free_id = free_run_tracked(history, mapping.dt, steps, test0)
    lines += [f'Errors over the test window (samples {test0}..{N - 1}, after the training '
              f'window). Free run: the model alone from each {horizon_s:g} s window\'s first '
              'sample, with the recorded inputs and no correction from the states; the '
              'identified model is G, H as estimated at the start of each window.', '']
    if model.fitted:
        rms_lin = np.sqrt(np.mean(history.e_linear[test0:] ** 2, axis=0))
        free_lin = free_run_error(model.A, model.B, X, U, mapping.dt, steps, start=test0,
                                  index=history.index)
        lines += ['| state | unit | rms e | rms e_linear | free run identified | '
                  'free run linear |', '|---|---|---|---|---|---|']
        lines += [f'| {n} | {u} | {a:.3e} | {b:.3e} | {c:.3e} | {d:.3e} |'
                  for n, u, a, b, c, d in zip(names, units, rms, rms_lin, free_id, free_lin)]
        worse = [n for n, c, d in zip(names, free_id, free_lin) if not c < d]
        if worse:
            lines += ['', f'The identified model\'s free run is not below the fitted linear '
                      f'model\'s for {", ".join(worse)}: G, H follow the recent motion (the '
                      'identifier corrects y towards x at every sample, through C), so as a '
                      'model frozen for a whole window they are a local estimate, while the '
                      'least-squares fit is the best linear one-step predictor over its '
                      'window; a system that is nearly linear over its excursions leaves '
                      'the identifier little to gain.']
    else:
        lines += ['| state | unit | rms e | free run identified |', '|---|---|---|---|']
        lines += [f'| {n} | {u} | {a:.3e} | {c:.3e} |'
                  for n, u, a, c in zip(names, units, rms, free_id)]
    lines += _matrix_lines('G (last)', G) + _matrix_lines('H (last)', H)
    if model.fitted:
        lines += _matrix_lines('A (the linear model)', model.A) + _matrix_lines(
            'B (the linear model)', model.B)
        lines += ['The linear model as the initial G, H of a live identifier file '
                  '(docs/own_system.md):', '', '    identifier:',
                  f'      G0: [{", ".join(_yaml_float(v) for v in model.A.ravel())}]',
                  f'      H0: [{", ".join(_yaml_float(v) for v in model.B.ravel())}]', '']
    return lines


def _matrix_lines(title: str, M: np.ndarray) -> list[str]:
    return [title + ':', '', '    ' + np.array2string(M, precision=4).replace(
        '\n', '\n    '), '']


def _yaml_float(v: float) -> str:
    """A float that YAML and ROS parameters read as a double (``0.0``, ``-1.234560e+00``)."""
    return '0.0' if v == 0 else f'{v:.6e}'
