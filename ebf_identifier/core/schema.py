"""The scenario parameters: names, ROS types, defaults, descriptions, and which are live.

:data:`PARAMETERS` lists the parameters every scenario has; :data:`PLANT_PARAMETERS` and
:data:`PROGRAM_PARAMETERS` those of one plant model or program kind, and
:func:`schedule_parameters` those of one gain schedule. :func:`parameters_for` is the whole
list for a set of values. The nodes declare exactly these (``ParameterDescriptor`` with
``read_only = not live``), and :func:`typed_values` checks a flat ``{dotted name: value}``
dict against them as rclpy would (:func:`check_type`: a YAML ``5`` is an integer and is
refused where a double is expected), so a file that loads offline also loads in a node.

A parameter is **live** when the identifier node accepts a change of it while it runs (the
gains C, P, Gamma, Lambda, the varying elements, the schedules' bands, the robust laws
``identifier.law.*`` and the monitor's settings ``identifier.monitor.*`` but ``enabled``): the
change is validated by the same builder and applied at the next sample boundary
(:meth:`~ebf_identifier.core.identifier.Identifier.set_config`). Everything else describes
structure (dimensions, the plant, the program, timing) and is read-only.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np

from ebf_identifier.core.errors import ConfigError

__all__ = ['PARAMETERS', 'PLANT_PARAMETERS', 'PROGRAM_PARAMETERS', 'Parameter', 'check_choice',
           'check_type', 'checked_values', 'is_live', 'parameters_for', 'schedule_parameters',
           'typed_values']


@dataclass(frozen=True)
class Parameter:
    """One scenario parameter.

    :param name: dotted name, ``identifier.Gamma``.
    :param type: ROS type: 'string', 'double', 'integer', 'bool', 'double_array' or
        'string_array'.
    :param default: value when the file has none; ``None``: required.
    :param description: what it is, with units.
    :param live: may change while the identifier runs (else read-only).
    """

    name: str
    type: str
    default: Any
    description: str
    live: bool = False

    @property
    def read_only(self) -> bool:
        """``ParameterDescriptor.read_only``: everything that is not live."""
        return not self.live


_P = Parameter
#: The fixed parameters of every scenario (plant- and program-specific ones below).
PARAMETERS: tuple[Parameter, ...] = (
    _P('scenario.name', 'string', None, 'Scenario name (file stem), e.g. ebf_sinusoid'),
    _P('scenario.description', 'string', '', 'What the experiment is'),
    _P('scenario.thesis', 'string', '', 'Where the thesis reports it (section, figures)'),
    _P('plant.model', 'string', None, "Plant model: 'spring' (eq. 36) or 'ebf_stol' "
       '(appendix A)'),
    _P('program.kind', 'string', None, "Control program: 'step', 'ramp', 'sinusoid', "
       "'transition' or 'hold'"),
    _P('simulation.dt', 'double', None, 'Integration and sample step, s'),
    _P('simulation.duration', 'double', None, 'Length of the control program, s'),
    _P('simulation.integrator', 'string', 'rk4', "Plant integrator: 'rk4', 'hamming' or "
       "'hpcg'"),
    _P('identifier.integrator', 'string', 'rk4', "Identifier integrator: 'rk4', 'hamming' or "
       "'hpcg' (Hamming with step-size control, as IBM SSP's HPCG)"),
    _P('identifier.integrator_tolerance', 'double', 1e-8, "Local error tolerance of 'hpcg' "
       "(IBM SSP's PRMT(4)): a sub-step is halved when the weighted mean |predictor - "
       'corrector| (weights 1/N) reaches it; 1e-8 from the convergence study of '
       'docs/reproduction.md (every reported number within 1 % of Radau\'s)'),
    # issue 27 hook: HPCG's IHLF = 11 stops a run unless the user chooses to go on
    _P('identifier.integrator_past_limit', 'bool', False, "'hpcg': at IHLF = 11 (the error "
       'test still failing with the output step bisected 10 times) accept the step and go '
       'on instead of stopping the run with an error'),
    _P('identifier.C', 'double_array', None, 'C, n*n values row-major, negative definite, 1/s',
       live=True),
    _P('identifier.P', 'double_array', None, 'P, n*n values row-major, symmetric positive '
       'definite', live=True),
    _P('identifier.Gamma', 'double_array', None, 'Gamma, n*n gains row-major, >= 0',
       live=True),
    _P('identifier.Lambda', 'double_array', None, 'Lambda, n*m gains row-major, >= 0',
       live=True),
    _P('identifier.G0', 'double_array', [], 'Initial G, n*n row-major; empty: the plant '
       'linearisation A at the reference'),
    _P('identifier.H0', 'double_array', [], 'Initial H, n*m row-major; empty: the plant '
       'linearisation B at the reference'),
    _P('identifier.initial.names', 'string_array', [], 'G/H elements whose initial value is '
       'overridden, e.g. [g21, g22]'),
    _P('identifier.initial.values', 'double_array', [], 'Their initial values'),
    _P('identifier.vary', 'string_array', None, 'Elements allowed to vary, e.g. [g11, h12]; '
       'all others keep their value (changed while running: an element leaving the list '
       'keeps its current value, one joining starts from it)', live=True),
    _P('identifier.error_floor', 'double_array', [], 'Per state, the smallest denominator of '
       'the normalised error (units of the state); empty: 1e-6 each'),
    _P('identifier.schedules', 'string_array', [], 'Scheduled gain elements (Table 2), e.g. '
       '[gamma_11]; each needs identifier.schedule.<name>.{key,lower,values}'),
    # robustness (docs/failure.md)
    _P('identifier.limits.x_max', 'double_array', [], 'Per state, the largest plausible '
       '|x_i| (units of the state); a sample beyond it is rejected (envelope); one value: '
       'every state; empty: 1e6 each'),
    _P('identifier.limits.u_max', 'double_array', [], 'Per input, the largest plausible '
       '|u_j|, as identifier.limits.x_max'),
    _P('identifier.limits.max_gap', 'double', 10.0, 'Longest gap between samples integrated '
       'over, in multiples of simulation.dt; after a longer one y and x_linear restart at '
       'the sample (G, H kept)'),
    _P('identifier.limits.max_jump', 'integer', 1000, 'Largest plausible step ahead between '
       'two accepted samples, in samples (by index or by stamp); a longer one is rejected '
       '(implausible_jump) unless 5 samples in a row confirm the new timeline'),
    _P('identifier.guard.bound', 'double', 1e6, 'Divergence bound on |y|, |G|, |H| elements; '
       'beyond it (or non-finite) the identifier goes back to a good state'),
    _P('identifier.guard.reset', 'string', 'last', "Where the divergence guard goes back to: "
       "'last' (last good checkpoint of G, H) or 'initial' (G0, H0)"),
    _P('identifier.guard.checkpoint_interval', 'integer', 100, 'Samples between checkpoints '
       'of G, H for identifier.guard.reset = last'),
    # robust modifications of the adaptive law (core.laws; Ioannou & Sun, Robust Adaptive
    # Control, ch. 8); all off: the thesis law (eq. 30, 31). Element lists: empty = every
    # varying element.
    _P('identifier.law.leakage.kind', 'string', 'none', "Leakage of the update: 'none', "
       "'sigma' (sigma-modification) or 'e1' (e1-modification, leakage scaled by |e|)",
       live=True),
    _P('identifier.law.leakage.rate', 'double', 0.0, 'Leakage rate: sigma, 1/s, or for e1 '
       'nu0, 1/(s state); > 0 when the leakage is on', live=True),
    _P('identifier.law.leakage.target', 'string', 'initial', "What G, H leak towards: "
       "'initial' (G0, H0) or 'zero'", live=True),
    _P('identifier.law.leakage.elements', 'string_array', [], 'Elements that leak (empty: '
       'every varying element)', live=True),
    _P('identifier.law.dead_zone.threshold', 'double', 0.0, 'No adaptation while e^T P e is '
       'below it, state^2; 0: off, unless identifier.law.dead_zone.noise is given',
       live=True),
    _P('identifier.law.dead_zone.noise', 'double_array', [], 'Per state, the measurement '
       'noise standard deviation (units of the states; one for all); with threshold 0 the '
       'threshold is factor * sum_i P_ii sigma_i^2', live=True),
    _P('identifier.law.dead_zone.factor', 'double', 4.0, 'Factor on the expected noise part '
       'of e^T P e for the derived dead-zone threshold, > 0', live=True),
    _P('identifier.law.dead_zone.elements', 'string_array', [], 'Elements the dead zone '
       'applies to (empty: every varying element)', live=True),
    _P('identifier.law.projection.names', 'string_array', [], 'Elements kept inside a box '
       '[min, max] by parameter projection, e.g. [g21]', live=True),
    _P('identifier.law.projection.min', 'double_array', [], 'Lower bound of each of them '
       '(units of the element)', live=True),
    _P('identifier.law.projection.max', 'double_array', [], 'Upper bound of each of them',
       live=True),
    _P('identifier.law.normalise.enabled', 'bool', False, 'Divide the update by '
       '1 + x^T x + u^T u (the normalised gradient)', live=True),
    _P('identifier.law.normalise.elements', 'string_array', [], 'Elements normalised (empty: '
       'every varying element)', live=True),
    # the identifiability monitor (core.identifiability), published on
    # /ebf/identifier/identifiability
    _P('identifier.monitor.enabled', 'bool', True, 'Run the identifiability monitor'),
    _P('identifier.monitor.window', 'double', 5.0, 'Length of its sliding window, s',
       live=True),
    _P('identifier.monitor.rate', 'double', 2.0, 'Reports per second of sample time, Hz',
       live=True),
    _P('identifier.monitor.floor', 'double_array', [], 'Per regressor [x; u] (n + m values, '
       'or one for all), the RMS at or below which it is unexcited; empty: 1e-6 each',
       live=True),
    _P('identifier.monitor.max_corr', 'double', 0.999, '|corr| of two regressors of one row '
       'at or above which their elements are confounded', live=True),
    _P('identifier.monitor.max_cond', 'double', 1e6, 'Condition number of a row\'s '
       'correlation matrix at or above which its elements are confounded', live=True),
    _P('identifier.monitor.freeze_unexcited', 'bool', False, 'Freeze the adaptation of the '
       'elements the monitor reports unexcited (conditional adaptation)', live=True),
    # the estimator (core.estimators); each method's settings, validated whichever is chosen
    _P('identifier.method', 'string', 'lyapunov', "Estimator: 'lyapunov' (the thesis, eq. 26, "
       "30, 31), 'rls' (recursive least squares with forgetting), 'kalman' (Kalman filter on "
       "random-walk parameters) or 'gradient' (normalised gradient), the last three on the "
       'discrete model x[k+1] = Phi x[k] + Gamma_d u[k]'),
    _P('identifier.rls.forgetting', 'double', 0.995, 'RLS forgetting factor lambda, (0, 1]; '
       'memory 1 / (1 - lambda) samples'),
    _P('identifier.rls.trace_max', 'double', 1e6, 'RLS: bound on trace(P) against wind-up; '
       'P is scaled back to it'),
    _P('identifier.rls.p0', 'double', 1e3, 'RLS: initial covariance P = p0 I, > 0'),
    _P('identifier.kalman.process_noise', 'double', 1e-8, 'Kalman: Q_theta = q I, variance '
       'of the parameters\' random walk per sample, >= 0'),
    _P('identifier.kalman.measurement_noise', 'double', 1e-6, 'Kalman: R, variance of the '
       'one-step target\'s noise, > 0, state^2'),
    _P('identifier.kalman.p0', 'double', 1e3, 'Kalman: initial covariance P = p0 I, > 0'),
    _P('identifier.gradient.gain', 'double', 0.5, 'Normalised gradient: step gain gamma, '
       '(0, 2)'),
    _P('identifier.gradient.alpha', 'double', 1e-6, 'Normalised gradient: alpha > 0 in '
       'gamma phi e / (alpha + |phi|^2), state^2'),
    # realistic sensors of the plant simulator (core.sensors); all off: the true samples
    _P('sensors.x_sigma', 'double_array', [], 'White measurement noise of each published '
       'state, standard deviation (n values, one for all, or none), units of the states'),
    _P('sensors.u_sigma', 'double_array', [], 'White noise of each published input (m values)'),
    _P('sensors.x_bias', 'double_array', [], 'Constant bias of each published state'),
    _P('sensors.u_bias', 'double_array', [], 'Constant bias of each published input'),
    _P('sensors.x_quantum', 'double_array', [], 'Quantisation step of each published state '
       '(0: none)'),
    _P('sensors.u_quantum', 'double_array', [], 'Quantisation step of each published input'),
    _P('sensors.drop_rate', 'double', 0.0, 'Probability that a sample is not published '
       '(never the first or the last)'),
    _P('sensors.jitter', 'double', 0.0, 'Half-width of the uniform stamp jitter, s '
       '(< dt / 2)'),
    _P('sensors.seed', 'integer', 0, 'Seed of the sensor noise'),
)

#: Parameters that depend on the plant model.
PLANT_PARAMETERS: dict[str, tuple[Parameter, ...]] = {
    'spring': (
        _P('plant.eps1', 'double', 0.0, 'Damping nonlinearity eps1 of eq. 33, 0 <= eps1 < 1'),
        _P('plant.eps2', 'double', 0.0, 'Input nonlinearity eps2 of eq. 33, 0 <= eps2 < 1'),
    ),
    'ebf_stol': (
        _P('plant.thrust_input', 'string', 'T', "First input: 'T' (thrust held as V changes, "
           "reproduces Table 1's V column) or 'CT' (C_T itself, the literal reading)"),
        _P('plant.pitch_sign', 'string', 'S', "'S': dqdot/dtheta = -22.9235 (statically "
           "stable); 'U': Table 1's printed +22.9235 (unstable phugoid)"),
    ),
}

#: Parameters that depend on the program kind.
PROGRAM_PARAMETERS: dict[str, tuple[Parameter, ...]] = {
    'step': (
        _P('program.amplitude', 'double_array', None, 'Step of each input from the reference '
           '(m values, or 1 for all)'),
        _P('program.t0', 'double', 0.0, 'Time of the step, s'),
    ),
    'ramp': (
        _P('program.amplitude', 'double_array', None, 'Final change of each input'),
        _P('program.ramp_time', 'double', None, 'Duration of the ramp, s'),
    ),
    'sinusoid': (
        _P('program.input', 'integer', 0, 'Zero-based index of the input that varies'),
        _P('program.amplitude', 'double_array', None, 'Amplitude (one value)'),
        _P('program.period', 'double', None, 'Period, s (eq. 48: 20 s)'),
        _P('program.cycles', 'integer', 0, 'Periods of the sinusoid, then the input is held '
           'at the reference; 0: for ever'),
    ),
    'transition': (
        _P('program.target', 'double_array', None, 'Absolute inputs at the end of the ramp '
           '(m values)'),
        _P('program.ramp_time', 'double', None, 'Duration of the linear ramp, s'),
    ),
    'hold': (),
}

#: The parameters of one schedule, ``identifier.schedule.<element>.<field>``: (field, type,
#: description, live). The bands may change while running; which element is scheduled may not
#: (that is ``identifier.schedules``, which declares these).
_SCHEDULE_FIELDS = (
    ('key', 'string', 'Perturbation keying the bands: x<j> or u<j>, one-based', True),
    ('lower', 'double_array', 'Lower bounds of the bands, from 0.0, increasing', True),
    ('values', 'double_array', 'Gain in each band, >= 0', True),
)
_SCHEDULE_PREFIX = 'identifier.schedule.'
_LIVE = frozenset(p.name for table in (PARAMETERS, *PLANT_PARAMETERS.values(),
                                       *PROGRAM_PARAMETERS.values())
                  for p in table if p.live)
_LIVE_SCHEDULE_FIELDS = frozenset(f for f, _, _, live in _SCHEDULE_FIELDS if live)


def schedule_parameters(name: str) -> tuple[Parameter, ...]:
    """The three parameters describing the schedule of gain element ``name``."""
    return tuple(_P(f'{_SCHEDULE_PREFIX}{name}.{f}', t, None, d, live=live)
                 for f, t, d, live in _SCHEDULE_FIELDS)


def is_live(name: str) -> bool:
    """Tell whether the identifier accepts a change of parameter ``name`` while it runs."""
    if name in _LIVE:
        return True
    if name.startswith(_SCHEDULE_PREFIX):
        element, _, field = name[len(_SCHEDULE_PREFIX):].rpartition('.')
        return bool(element) and field in _LIVE_SCHEDULE_FIELDS
    return False


def parameters_for(flat: dict) -> tuple[Parameter, ...]:
    """Every parameter a scenario with these values has (depends on model, kind, schedules)."""
    params = list(PARAMETERS)
    model = flat.get('plant.model')
    if isinstance(model, str) and model in PLANT_PARAMETERS:
        params += PLANT_PARAMETERS[model]
    kind = flat.get('program.kind')
    if isinstance(kind, str) and kind in PROGRAM_PARAMETERS:
        params += PROGRAM_PARAMETERS[kind]
    names = flat.get('identifier.schedules') or []
    if isinstance(names, (list, tuple)):
        for n in names:
            if isinstance(n, str):
                params += schedule_parameters(n)
    return tuple(params)


# ---------------------------------------------------------------------------- types
def _describe(value) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + '...'


_EXPECTED = {'double_array': 'a list of floats', 'string_array': 'a list of strings',
             'double': 'a float', 'integer': 'an integer', 'string': 'a string',
             'bool': 'true or false'}


def check_type(param: Parameter, value):
    """Check ``value`` as rclpy would for ``param.type``; return it normalised.

    :raises ConfigError: naming the parameter, the expected type and the value.
    """
    t = param.type
    ok = False
    if t == 'string':
        ok = isinstance(value, str)
    elif t == 'double':
        ok = isinstance(value, float)
    elif t == 'integer':
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif t == 'bool':
        ok = isinstance(value, bool)
    elif t == 'double_array':
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, float) for v in value)
        if isinstance(value, np.ndarray) and value.dtype.kind == 'f' and value.ndim == 1:
            value, ok = [float(v) for v in value], True
    elif t == 'string_array':
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)
    if not ok:
        hint = ''
        if t in ('double', 'double_array') and (
                isinstance(value, int) or (isinstance(value, (list, tuple)) and any(
                    isinstance(v, int) and not isinstance(v, bool) for v in value))):
            hint = ' (write integers as floats, e.g. 5.0 not 5: ROS parameters are typed)'
        raise ConfigError(f'expected {_EXPECTED[t]}{hint}, got {_describe(value)}',
                          parameter=param.name)
    if t in ('double_array', 'string_array'):
        return list(value)
    return value


def check_choice(name: str, value, choices) -> None:
    """Refuse ``value`` unless it is one of ``choices`` (strings), naming parameter ``name``."""
    # every choice is a string; anything else (a list, a map) is wrong, not a crash
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f'expected one of {sorted(choices)}, got {value!r}', parameter=name)


def typed_values(flat: dict) -> dict:
    """Every parameter of a scenario, type-checked, defaults filled in.

    :param flat: ``{dotted name: value}``, from a parameter file or a node's parameters.
    :returns: ``{name: value}`` for exactly :func:`parameters_for` ``(flat)``.
    :raises ConfigError: unknown model or kind, unknown or missing parameter, wrong type.
    """
    check_choice('plant.model', flat.get('plant.model'), PLANT_PARAMETERS)
    check_choice('program.kind', flat.get('program.kind'), PROGRAM_PARAMETERS)
    schema = {p.name: p for p in parameters_for(flat)}
    unknown = sorted(set(flat) - set(schema))
    if unknown:
        close = {u: [k for k in schema if k.rsplit('.', 1)[-1] == u.rsplit('.', 1)[-1]]
                 for u in unknown}
        hints = '; '.join(f'did you mean {c[0]}?' for c in close.values() if c)
        raise ConfigError(f'unknown parameter(s) {unknown} for plant.model '
                          f'{flat["plant.model"]!r}, program.kind {flat["program.kind"]!r}'
                          f'{"; " + hints if hints else ""}')
    return checked_values(flat, schema.values())


def checked_values(flat: dict, params) -> dict:
    """``{name: value}`` of each of ``params``: the value of ``flat`` type-checked
    (:func:`check_type`), else the default.

    :raises ConfigError: a required parameter missing, or a wrong type, naming it.
    """
    values = {}
    for param in params:
        if param.name in flat:
            values[param.name] = check_type(param, flat[param.name])
        elif param.default is None:
            raise ConfigError(f'missing (expected {param.type}: {param.description})',
                              parameter=param.name)
        else:
            values[param.name] = param.default
    return values
