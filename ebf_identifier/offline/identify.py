"""A mapping applied to a bag recorded elsewhere: samples, a fitted linear model, estimates.

``ebf_identifier identify BAG --map mapping.yaml --config identifier.yaml`` runs this. The
steps are the live graph's, in one process:

1. :func:`samples_from_bag`: the bag's mapped topics, decoded with the bag's own schemas
   (:class:`~ebf_identifier.io.bag.foreign.ForeignBag`), through the same core
   :class:`~ebf_identifier.core.resample.Adapter` as the ``topic_adapter`` node: the same
   samples from the same messages. The receive time is the bag's log time.
2. :func:`fit_model`: no A, B are known, so the linear model is fitted by least squares on
   the training window (:func:`~ebf_identifier.core.fit.fit_linear`); when that fails the
   comparison is left out and the reason kept.
3. :func:`identifier_config` + :func:`run_identifier`: the core identifier over the samples,
   with the ``identifier.*`` parameters of a scenario file (without plant or program).
4. :func:`summary_lines`: the report's text (which linear model, errors, free-run errors).

The same ``identifier.*`` file runs the live identifier node of a mapped system
(:func:`~ebf_identifier.core.identifier_file.identifier_file`: n, m from the file's C and Lambda, dt from the plant's description),
and the report of its bag fits the linear model as step 2 does (:func:`linear_model_errors`).
"""


import numpy as np

from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.core.build import build_estimator
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.core.fit import free_run_error
from ebf_identifier.core.fit import whole_window
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier_file import Model
from ebf_identifier.core.identifier import SampleRejected
from ebf_identifier.core.resample import Adapter
from ebf_identifier.core.errors import ConfigError

__all__ = ['free_run_tracked', 'linear_model_errors', 'run_identifier', 'samples_from_bag',
           'summary_lines']


def samples_from_bag(bag, mapping) -> tuple[list, Adapter]:
    """The mapped samples of a :class:`~ebf_identifier.io.bag.foreign.ForeignBag`.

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
