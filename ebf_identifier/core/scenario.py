"""Scenarios: one experiment of the thesis, as a ROS 2 parameter file.

A scenario file is an ordinary ``--params-file`` for every node of the graph: all its
parameters sit under the wildcard section ``/**: ros__parameters:``, so the plant simulator,
the identifier and the recorder read the same file. Nested maps become dotted names, as
rcl's YAML parser makes them (``identifier: {C: ...}`` is ``identifier.C``)::

    /**:
      ros__parameters:
        scenario: {name: ebf_sinusoid, description: ..., thesis: ...}
        plant: {model: ebf_stol, thrust_input: T, pitch_sign: S}
        program: {kind: sinusoid, input: 0, amplitude: [0.1], period: 20.0}
        simulation: {dt: 0.01, duration: 100.0, integrator: hamming}
        identifier:
          integrator: hamming
          C: [...]              # n*n values, row-major
          P: [...]
          Gamma: [...]
          Lambda: [...]         # n*m values
          G0: []                # empty: the plant's linearisation at the reference
          H0: []
          initial: {names: [g11], values: [0.0]}   # overrides of single G0/H0 elements
          vary: [g11, g22, g32]
          error_floor: [...]    # n values, units of the states
          schedules: [gamma_11] # names; each one's bands below (the nav2 plugin pattern)
          schedule:
            gamma_11: {key: x1, lower: [0.0, 5.0], values: [0.1, 0.01]}

:data:`PARAMETERS` lists every parameter with its type, default and description; the
nodes declare exactly these (with ``ParameterDescriptor``), and :func:`from_parameters`
turns the flat ``{dotted name: value}`` dict -- from a node or from a file -- into a
validated :class:`Scenario`. Types are checked as rclpy checks them (a YAML ``5`` is an
integer and is refused where a double is expected: write ``5.0``), so a file that loads
here also loads in a node. Every error is a :class:`ConfigError` naming the parameter, the
expected and the actual value.
"""

from dataclasses import dataclass
from dataclasses import field
import math
import pathlib
import re
from typing import Any

import numpy as np
import yaml

from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.config import element_index
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.config import Schedule

__all__ = ['PARAMETERS', 'Parameter', 'Scenario', 'config_dir', 'find_scenario',
           'from_parameters', 'list_scenarios', 'load_scenario', 'parse_parameter_file']


@dataclass(frozen=True)
class Parameter:
    """One scenario parameter: ROS type name, default (``None``: required), description."""

    name: str
    type: str      # 'string' | 'double' | 'integer' | 'bool' | 'double_array' | 'string_array'
    default: Any
    description: str
    read_only: bool = True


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
    _P('simulation.integrator', 'string', 'rk4', "Plant integrator: 'rk4' or 'hamming'"),
    _P('identifier.integrator', 'string', 'rk4', "Identifier integrator: 'rk4' or 'hamming'"),
    _P('identifier.C', 'double_array', None, 'C, n*n values row-major, negative definite, 1/s',
       False),
    _P('identifier.P', 'double_array', None, 'P, n*n values row-major, symmetric positive '
       'definite', False),
    _P('identifier.Gamma', 'double_array', None, 'Gamma, n*n gains row-major, >= 0', False),
    _P('identifier.Lambda', 'double_array', None, 'Lambda, n*m gains row-major, >= 0', False),
    _P('identifier.G0', 'double_array', [], 'Initial G, n*n row-major; empty: the plant '
       'linearisation A at the reference'),
    _P('identifier.H0', 'double_array', [], 'Initial H, n*m row-major; empty: the plant '
       'linearisation B at the reference'),
    _P('identifier.initial.names', 'string_array', [], 'G/H elements whose initial value is '
       'overridden, e.g. [g21, g22]'),
    _P('identifier.initial.values', 'double_array', [], 'Their initial values'),
    _P('identifier.vary', 'string_array', None, 'Elements allowed to vary, e.g. [g11, h12]; '
       'all others keep their initial value'),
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
    _P('identifier.guard.bound', 'double', 1e6, 'Divergence bound on |y|, |G|, |H| elements; '
       'beyond it (or non-finite) the identifier goes back to a good state'),
    _P('identifier.guard.reset', 'string', 'last', "Where the divergence guard goes back to: "
       "'last' (last good checkpoint of G, H) or 'initial' (G0, H0)"),
    _P('identifier.guard.checkpoint_interval', 'integer', 100, 'Samples between checkpoints '
       'of G, H for identifier.guard.reset = last'),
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
    ),
    'transition': (
        _P('program.target', 'double_array', None, 'Absolute inputs at the end of the ramp '
           '(m values)'),
        _P('program.ramp_time', 'double', None, 'Duration of the linear ramp, s'),
    ),
    'hold': (),
}

_SCHEDULE_FIELDS = (
    ('key', 'string', 'Perturbation keying the bands: x<j> or u<j>, one-based'),
    ('lower', 'double_array', 'Lower bounds of the bands, from 0.0, increasing'),
    ('values', 'double_array', 'Gain in each band, >= 0'),
)


def schedule_parameters(name: str) -> tuple[Parameter, ...]:
    """The three parameters describing the schedule of gain element ``name``."""
    return tuple(_P(f'identifier.schedule.{name}.{f}', t, None, d, False)
                 for f, t, d in _SCHEDULE_FIELDS)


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
        expected = {'double_array': 'a list of floats', 'string_array': 'a list of strings',
                    'double': 'a float', 'integer': 'an integer', 'string': 'a string',
                    'bool': 'true or false'}[t]
        raise ConfigError(f'{param.name}: expected {expected}{hint}, got {_describe(value)}')
    if t in ('double_array', 'string_array'):
        return list(value)
    return value


# ---------------------------------------------------------------------------- files
def flatten(tree: dict, prefix: str = '') -> dict:
    """``{'a': {'b': 1}}`` -> ``{'a.b': 1}`` (rcl's YAML parser does the same)."""
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def parse_parameter_file(path) -> dict:
    """Read a ROS 2 parameter file; return the flat parameters of its ``/**`` section.

    :raises ConfigError: unreadable file, invalid YAML, or not a parameter file.
    """
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read the scenario file ({exc.strerror})') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{path}: not a text (UTF-8) file: byte {exc.start} is '
                          f'{exc.object[exc.start:exc.start + 1]!r}') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark else ''
        problem = ' '.join(str(getattr(exc, 'problem', None) or exc).split())
        raise ConfigError(f'{path}: invalid YAML{where}: {problem}') from None
    if not isinstance(doc, dict) or '/**' not in doc:
        raise ConfigError(f"{path}: expected a ROS 2 parameter file with a '/**:' section "
                          f"holding 'ros__parameters:', got top-level keys "
                          f'{list(doc) if isinstance(doc, dict) else type(doc).__name__}')
    extra = [k for k in doc if k != '/**']
    if extra:
        raise ConfigError(f"{path}: unknown top-level key(s) {extra}: a scenario keeps all its "
                          f"parameters under '/**'")
    section = doc['/**']
    if not isinstance(section, dict) or set(section) != {'ros__parameters'}:
        raise ConfigError(f"{path}: expected '/**:' to hold exactly 'ros__parameters:', got "
                          f'{list(section) if isinstance(section, dict) else section!r}')
    params = section['ros__parameters']
    if not isinstance(params, dict):
        raise ConfigError(f'{path}: ros__parameters: expected a map, got {params!r}')
    return flatten(params)


# ---------------------------------------------------------------------------- scenario
@dataclass(frozen=True, kw_only=True)
class Scenario:
    """One validated experiment: plant, program, timing and identifier configuration.

    Build it with :func:`load_scenario` or :func:`from_parameters`; ``parameters`` keeps the
    flat parameter dict it came from (to write it back, e.g. into a bag).
    """

    name: str
    description: str
    thesis: str
    plant_model: str
    plant_params: dict
    program_kind: str
    program_params: dict
    dt: float
    duration: float
    plant_integrator: str
    identifier: IdentifierConfig
    A: np.ndarray
    B: np.ndarray
    parameters: dict = field(repr=False)

    @property
    def samples_total(self) -> int:
        """Samples of the program, k = 0 .. duration/dt."""
        return int(round(self.duration / self.dt)) + 1

    def make_plant(self):
        """A new plant object of this scenario."""
        from ebf_identifier.core.plants import make_plant
        return make_plant(self.plant_model, **self.plant_params)

    def make_program(self, plant=None):
        """A new control program object of this scenario."""
        from ebf_identifier.core.programs import make_program
        plant = plant or self.make_plant()
        return make_program(self.program_kind, u_ref=plant.u_ref, **self.program_params)

    def make_identifier(self):
        """A new sampled identifier with this scenario's configuration and linear model."""
        from ebf_identifier.core.identifier import Identifier
        return Identifier(self.identifier, A=self.A, B=self.B)

    def to_yaml(self) -> str:
        """The scenario as a ROS 2 parameter file (what :func:`load_scenario` reads)."""
        return to_yaml(self.parameters)

    def with_parameters(self, **changes) -> 'Scenario':
        """A copy with dotted-name parameters changed (``**{'identifier.Gamma': [...]}``)."""
        flat = dict(self.parameters)
        flat.update(changes)
        return from_parameters(flat)


def _unflatten(flat: dict) -> dict:
    tree: dict = {}
    for name, value in flat.items():
        node = tree
        parts = name.split('.')
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return tree


class _FlowListDumper(yaml.SafeDumper):
    pass


def _represent_list(dumper, data):
    return dumper.represent_sequence('tag:yaml.org,2002:seq', data, flow_style=True)


_FlowListDumper.add_representer(list, _represent_list)


def to_yaml(flat: dict) -> str:
    """Write flat parameters as a ``/**`` ROS 2 parameter file."""
    return yaml.dump({'/**': {'ros__parameters': _unflatten(flat)}}, Dumper=_FlowListDumper,
                     sort_keys=False, width=100)


def _require_choice(name, value, choices):
    # every choice is a string; anything else (a list, a map) is wrong, not a crash
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f'{name}: expected one of {sorted(choices)}, got {value!r}')


#: IdentifierConfig fields whose parameter is not ``identifier.<field>``
_CONFIG_FIELD_PARAMS = {
    'x_max': 'identifier.limits.x_max', 'u_max': 'identifier.limits.u_max',
    'max_gap': 'identifier.limits.max_gap', 'bound': 'identifier.guard.bound',
    'on_divergence': 'identifier.guard.reset',
    'checkpoint_interval': 'identifier.guard.checkpoint_interval',
    'dt': 'simulation.dt',
}

#: Most samples a scenario may have (duration / dt), so that a typo cannot ask for years.
MAX_SAMPLES = 10**8


def _choice_param(name, value, choices):
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f'{name}: expected one of {list(choices)}, got {value!r}')


def _program_error(exc: Exception) -> str:
    """A program's ValueError with its field named as the scenario parameter."""
    names = {'index': 'input', 'u_target': 'target'}
    return re.sub(r'\b(?:\w+Program\.)?(\w+): ',
                  lambda mt: f'program.{names.get(mt.group(1), mt.group(1))}: ', str(exc),
                  count=1)


def _positive(name, value):
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f'{name}: expected a finite value > 0, got {value!r}')


def from_parameters(flat: dict) -> Scenario:
    """Validate flat scenario parameters and build the :class:`Scenario`.

    :param flat: ``{dotted name: value}``, from a parameter file or a node's parameters.
    :raises ConfigError: unknown or missing key, wrong type, shape, range or definiteness.
    """
    flat = dict(flat)
    _require_choice('plant.model', flat.get('plant.model'), PLANT_PARAMETERS)
    _require_choice('program.kind', flat.get('program.kind'), PROGRAM_PARAMETERS)
    schema = {p.name: p for p in parameters_for(flat)}
    unknown = sorted(set(flat) - set(schema))
    if unknown:
        close = {u: [k for k in schema if k.rsplit('.', 1)[-1] == u.rsplit('.', 1)[-1]]
                 for u in unknown}
        hints = '; '.join(f'did you mean {c[0]}?' for c in close.values() if c)
        raise ConfigError(f'unknown parameter(s) {unknown} for plant.model '
                          f'{flat["plant.model"]!r}, program.kind {flat["program.kind"]!r}'
                          f'{"; " + hints if hints else ""}')
    values = {}
    for name, param in schema.items():
        if name in flat:
            values[name] = check_type(param, flat[name])
        elif param.default is None:
            raise ConfigError(f'{name}: missing (expected {param.type}: {param.description})')
        else:
            values[name] = param.default
    # ---- scalars
    _positive('simulation.dt', values['simulation.dt'])
    _positive('simulation.duration', values['simulation.duration'])
    if values['simulation.duration'] < values['simulation.dt']:
        raise ConfigError(f'simulation.duration: expected >= simulation.dt '
                          f'({values["simulation.dt"]}), got {values["simulation.duration"]}')
    if values['simulation.duration'] / values['simulation.dt'] > MAX_SAMPLES:
        raise ConfigError(f'simulation.duration: expected at most {MAX_SAMPLES:g} samples '
                          f'(duration / dt), got {values["simulation.duration"]} / '
                          f'{values["simulation.dt"]} = '
                          f'{values["simulation.duration"] / values["simulation.dt"]:.6g}')
    for name in ('simulation.integrator', 'identifier.integrator'):
        _require_choice(name, values[name], ('rk4', 'hamming'))
    if not re.match(r'^[A-Za-z0-9_.-]+$', values['scenario.name']):
        raise ConfigError(f'scenario.name: expected letters, digits, _ . -, got '
                          f'{values["scenario.name"]!r}')
    # ---- plant
    model = values['plant.model']
    plant_params = {p.name.split('.', 1)[1]: values[p.name] for p in PLANT_PARAMETERS[model]}
    if model == 'spring':
        for key in ('eps1', 'eps2'):
            v = plant_params[key]
            if not (math.isfinite(v) and 0.0 <= v < 1.0):
                raise ConfigError(f'plant.{key}: expected 0 <= {key} < 1 (eq. 33), got {v!r}')
    for key in ('thrust_input', 'pitch_sign'):
        if key in plant_params:
            _choice_param(f'plant.{key}', plant_params[key],
                          ('T', 'CT') if key == 'thrust_input' else ('S', 'U'))
    from ebf_identifier.core.linearize import jacobians
    from ebf_identifier.core.plants import make_plant
    try:
        plant = make_plant(model, **plant_params)
    except ValueError as exc:
        raise ConfigError(f'plant: {exc}') from None
    n, m = plant.n, plant.m
    A, B = jacobians(plant, plant.x_ref, plant.u_ref)
    # ---- program
    kind = values['program.kind']
    program_params = {p.name.split('.', 1)[1]: values[p.name]
                      for p in PROGRAM_PARAMETERS[kind]}
    for key in ('amplitude', 'target'):
        if key in program_params:
            arr = program_params[key]
            if key == 'target' and len(arr) != m:
                raise ConfigError(f'program.target: expected {m} values (one per input), got '
                                  f'{len(arr)}')
            if len(arr) not in (1, m) and kind != 'sinusoid':
                raise ConfigError(f'program.amplitude: expected 1 or {m} values, got {len(arr)}')
            if kind == 'sinusoid' and len(arr) != 1:
                raise ConfigError(f'program.amplitude: expected 1 value, got {len(arr)}')
            program_params[key] = arr[0] if (key == 'amplitude' and len(arr) == 1) else arr
    for key in ('ramp_time', 'period'):
        if key in program_params:
            _positive(f'program.{key}', program_params[key])
    if kind == 'sinusoid' and not 0 <= program_params['input'] < m:
        raise ConfigError(f'program.input: expected 0..{m - 1}, got {program_params["input"]}')
    # parameter names of the file -> keyword names of make_program
    renames = {'input': 'index', 'target': 'u_target'}
    program_params = {renames.get(k, k): v for k, v in program_params.items()}
    from ebf_identifier.core.programs import make_program
    try:
        make_program(kind, u_ref=plant.u_ref, **program_params)
    except ValueError as exc:
        raise ConfigError(_program_error(exc)) from None
    # ---- identifier
    def mat(name, shape, default):
        vals = values[name]
        if len(vals) == 0 and default is not None:
            return default.copy()
        if len(vals) != shape[0] * shape[1]:
            raise ConfigError(f'{name}: expected {shape[0] * shape[1]} values ({shape[0]} x '
                              f'{shape[1]} row-major, n = {n}, m = {m}), got {len(vals)}')
        return np.array(vals, dtype=float).reshape(shape)

    G0 = mat('identifier.G0', (n, n), A)
    H0 = mat('identifier.H0', (n, m), B)
    names, inits = values['identifier.initial.names'], values['identifier.initial.values']
    if len(names) != len(inits):
        raise ConfigError(f'identifier.initial.values: expected {len(names)} values (one per '
                          f'identifier.initial.names), got {len(inits)}')
    for name, v in zip(names, inits):
        try:
            which, r, c = element_index(name, n, m)
        except ConfigError as exc:
            raise ConfigError(f'identifier.initial.names: {exc}') from None
        (G0 if which == 'G' else H0)[r, c] = v
    schedules = []
    for sname in values['identifier.schedules']:
        pre = f'identifier.schedule.{sname}'
        try:
            schedules.append(Schedule(element=sname, key=values[f'{pre}.key'],
                                      lower=values[f'{pre}.lower'],
                                      values=values[f'{pre}.values']))
        except ConfigError as exc:
            raise ConfigError(f'identifier.{exc}') from None
    floor = values['identifier.error_floor'] or None
    _choice_param('identifier.guard.reset', values['identifier.guard.reset'],
                  ('last', 'initial'))
    limits = {}
    for key, size in (('x_max', n), ('u_max', m)):
        vals = values[f'identifier.limits.{key}']
        if len(vals) not in (0, 1, size):
            raise ConfigError(f'identifier.limits.{key}: expected 0, 1 or {size} values, got '
                              f'{len(vals)}')
        limits[key] = (vals[0] if len(vals) == 1 else vals) if vals else None
    try:
        config = IdentifierConfig(
            C=mat('identifier.C', (n, n), None), P=mat('identifier.P', (n, n), None),
            Gamma=mat('identifier.Gamma', (n, n), None),
            Lambda=mat('identifier.Lambda', (n, m), None), G0=G0, H0=H0,
            vary=tuple(values['identifier.vary']), schedules=tuple(schedules),
            integrator=values['identifier.integrator'], error_floor=floor,
            dt=values['simulation.dt'], max_gap=values['identifier.limits.max_gap'],
            bound=values['identifier.guard.bound'],
            on_divergence=values['identifier.guard.reset'],
            checkpoint_interval=values['identifier.guard.checkpoint_interval'], **limits)
    except ConfigError as exc:
        msg = str(exc)
        for field_name, param in _CONFIG_FIELD_PARAMS.items():
            if msg.startswith(field_name + ':'):
                msg = param + msg[len(field_name):]
                break
        raise ConfigError(msg if msg.startswith('identifier.') else f'identifier.{msg}') from None
    return Scenario(
        name=values['scenario.name'], description=values['scenario.description'],
        thesis=values['scenario.thesis'], plant_model=model, plant_params=plant_params,
        program_kind=kind, program_params=program_params, dt=values['simulation.dt'],
        duration=values['simulation.duration'],
        plant_integrator=values['simulation.integrator'], identifier=config, A=A, B=B,
        parameters={k: values[k] for k in schema})


def config_dir() -> pathlib.Path:
    """The folder of the shipped scenario files.

    The installed ``share/ebf_identifier/config`` when ament_index finds the package (via
    AMENT_PREFIX_PATH, read here directly so the core needs no ROS import), else the
    source tree's ``config/``.
    """
    import os
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if not prefix:
            continue
        marker = pathlib.Path(prefix, 'share/ament_index/resource_index/packages/ebf_identifier')
        cfg = pathlib.Path(prefix, 'share/ebf_identifier/config')
        if marker.exists() and cfg.is_dir():
            return cfg
    return pathlib.Path(__file__).resolve().parents[2] / 'config'


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in config_dir().glob('*.yaml'))


def find_scenario(name_or_path) -> pathlib.Path:
    """A scenario file from a name (``ebf_sinusoid``) or a path.

    :raises ConfigError: if there is no such file; the message lists the shipped names.
    """
    p = pathlib.Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or p.exists():
        if not p.is_file():
            raise ConfigError(f'scenario {str(name_or_path)!r}: no such file')
        return p
    cand = config_dir() / f'{name_or_path}.yaml'
    if cand.is_file():
        return cand
    raise ConfigError(f'scenario {str(name_or_path)!r}: not a file and not one of the shipped '
                      f'scenarios {list_scenarios()}')


def load_scenario(name_or_path) -> Scenario:
    """Load and validate a scenario file (a name of a shipped one, or a path)."""
    path = find_scenario(name_or_path)
    flat = parse_parameter_file(path)
    try:
        return from_parameters(flat)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
