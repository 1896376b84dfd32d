"""Builders of a scenario's sections from its typed parameters: simulation, plant, program,
identifier.

Each builder takes the ``{dotted name: value}`` dict of
:func:`~ebf_identifier.core.schema.typed_values` and returns the section's core object (or
its arguments). The rules live in the constructors of those objects (the spring's
``0 <= eps < 1`` in :class:`~ebf_identifier.core.plants.SpringPlant`, a program's durations in
the program, definiteness and gains in :class:`~ebf_identifier.core.config.IdentifierConfig`),
so a Python caller cannot bypass them. A constructor's
:class:`~ebf_identifier.core.errors.ConfigError` names the argument (``field``); the builder maps
it to the scenario parameter through an explicit table (:data:`IDENTIFIER_FIELDS`, ...) and
re-raises it naming the parameter. What only the parameter form has -- flat row-major lists
whose length follows the plant, ``[]`` for a default, overrides of single elements -- is
checked here, with the parameter name directly.
"""

import math
import re

import numpy as np

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimators import make_estimator
from ebf_identifier.core.estimators import MethodSettings
from ebf_identifier.core.identifiability import MonitorConfig
from ebf_identifier.core.integration import METHODS
from ebf_identifier.core.laws import LawConfig
from ebf_identifier.core.plants import make_plant
from ebf_identifier.core.plants import Plant
from ebf_identifier.core.programs import make_program
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.schedule import Schedule
from ebf_identifier.core.schema import check_choice
from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.schema import PLANT_PARAMETERS
from ebf_identifier.core.schema import PROGRAM_PARAMETERS
from ebf_identifier.core.errors import ConfigError

__all__ = ['IDENTIFIER_FIELDS', 'LAW_FIELDS', 'MAX_SAMPLES', 'METHOD_FIELDS', 'MONITOR_FIELDS',
           'PROGRAM_FIELDS', 'build_estimator', 'build_identifier', 'build_method',
           'build_plant', 'build_program', 'build_simulation', 'sample_step_ns']

#: Most samples a scenario may have (duration / dt), so that a typo cannot ask for years.
MAX_SAMPLES = 10**8

#: Arguments of the programs -> scenario parameters (the other way round: the keywords).
PROGRAM_FIELDS = {'amplitude': 'program.amplitude', 't0': 'program.t0',
                  'ramp_time': 'program.ramp_time', 'period': 'program.period',
                  'index': 'program.input', 'u_target': 'program.target',
                  'cycles': 'program.cycles'}

#: Fields of IdentifierConfig -> scenario parameters (schedules: :func:`_schedule_fields`).
IDENTIFIER_FIELDS = {
    'C': 'identifier.C', 'P': 'identifier.P', 'C, P': 'identifier.C, identifier.P',
    'Gamma': 'identifier.Gamma', 'Lambda': 'identifier.Lambda', 'G0': 'identifier.G0',
    'H0': 'identifier.H0', 'vary': 'identifier.vary', 'schedules': 'identifier.schedules',
    'integrator': 'identifier.integrator',
    'integrator_tolerance': 'identifier.integrator_tolerance',
    'integrator_past_limit': 'identifier.integrator_past_limit',
    'error_floor': 'identifier.error_floor',
    'dt_ns': 'simulation.dt', 'max_gap': 'identifier.limits.max_gap',
    'x_max': 'identifier.limits.x_max', 'u_max': 'identifier.limits.u_max',
    'max_jump': 'identifier.limits.max_jump',
    'bound': 'identifier.guard.bound', 'on_divergence': 'identifier.guard.reset',
    'checkpoint_interval': 'identifier.guard.checkpoint_interval',
    # the law's and the monitor's fields are named after their parameters: law.leakage.kind
    **{p.name[len('identifier.'):]: p.name for p in PARAMETERS
       if p.name.startswith(('identifier.law.', 'identifier.monitor.'))},
    **{group: ', '.join(p.name for p in PARAMETERS if p.name.startswith(f'identifier.{group}.'))
       for group in ('law', 'monitor')},
}

#: Arguments of LawConfig -> their keys under ``identifier.law.``.
LAW_FIELDS = {'leakage': 'leakage.kind', 'leakage_rate': 'leakage.rate',
              'leakage_target': 'leakage.target', 'leakage_elements': 'leakage.elements',
              'dead_zone': 'dead_zone.threshold', 'dead_zone_noise': 'dead_zone.noise',
              'dead_zone_factor': 'dead_zone.factor', 'dead_zone_elements': 'dead_zone.elements',
              'projection_names': 'projection.names', 'projection_min': 'projection.min',
              'projection_max': 'projection.max', 'normalise': 'normalise.enabled',
              'normalise_elements': 'normalise.elements'}
#: Arguments of MonitorConfig, the same as their keys under ``identifier.monitor.``.
MONITOR_FIELDS = ('enabled', 'window', 'rate', 'floor', 'max_corr', 'max_cond',
                  'freeze_unexcited')
#: Fields of MethodSettings -> scenario parameters.
METHOD_FIELDS = {
    'method': 'identifier.method', 'forgetting': 'identifier.rls.forgetting',
    'trace_max': 'identifier.rls.trace_max', 'rls_p0': 'identifier.rls.p0',
    'process_noise': 'identifier.kalman.process_noise',
    'measurement_noise': 'identifier.kalman.measurement_noise',
    'kalman_p0': 'identifier.kalman.p0', 'gain': 'identifier.gradient.gain',
    'alpha': 'identifier.gradient.alpha',
}


def _named(exc: ConfigError, table: dict) -> ConfigError:
    """``exc`` naming the parameter of its field (a field not in the table stays as is)."""
    return exc.named(table[exc.field]) if exc.field in table else exc


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f'expected a finite value > 0, got {value!r}', parameter=name)


# ---------------------------------------------------------------------------- simulation
def build_simulation(values: dict) -> dict:
    """``name``, ``dt_ns`` (the step ``simulation.dt`` in whole ns), ``duration`` (s) and
    ``plant_integrator`` of the scenario.

    :raises ConfigError: a bad name, dt or duration not finite and > 0 (dt at least 1 ns),
        duration < dt or more than :data:`MAX_SAMPLES` samples, an unknown integrator.
    """
    dt, duration = values['simulation.dt'], values['simulation.duration']
    step = sample_step_ns(dt)
    _positive('simulation.duration', duration)
    if duration < dt:
        raise ConfigError(f'expected >= simulation.dt ({dt}), got {duration}',
                          parameter='simulation.duration')
    if duration / dt > MAX_SAMPLES:
        raise ConfigError(f'expected at most {MAX_SAMPLES:g} samples (duration / dt), got '
                          f'{duration} / {dt} = {duration / dt:.6g}',
                          parameter='simulation.duration')
    check_choice('simulation.integrator', values['simulation.integrator'], METHODS)
    name = values['scenario.name']
    if not re.match(r'^[A-Za-z0-9_.-]+$', name):
        raise ConfigError(f'expected letters, digits, _ . -, got {name!r}',
                          parameter='scenario.name')
    return {'name': name, 'dt_ns': step, 'duration': duration,
            'plant_integrator': values['simulation.integrator']}


def sample_step_ns(dt) -> int | None:
    """``simulation.dt`` (s; None: unknown) as the step in whole ns
    (:func:`~ebf_identifier.core.clock.dt_ns`), the one conversion of the user's float.

    :raises ConfigError: not finite and > 0, or below 1 ns, naming ``simulation.dt``.
    """
    if dt is None:
        return None
    _positive('simulation.dt', dt)
    try:
        return dt_ns(dt)
    except ValueError:
        raise ConfigError(f'expected at least 1 ns, got {dt!r} s',
                          parameter='simulation.dt') from None


# ---------------------------------------------------------------------------- plant
def build_plant(values: dict) -> tuple[dict, Plant]:
    """The plant's keyword arguments (``plant.<key>`` -> ``<key>``) and the plant.

    :raises ConfigError: naming the ``plant.*`` parameter its constructor refused.
    """
    model = values['plant.model']
    # plant.<key> is the constructor's argument <key>: that is the table, both ways
    table = {p.name.split('.', 1)[1]: p.name for p in PLANT_PARAMETERS[model]}
    params = {key: values[name] for key, name in table.items()}
    try:
        return params, make_plant(model, **params)
    except ConfigError as exc:
        raise _named(exc, table) from None


# ---------------------------------------------------------------------------- program
def build_program(values: dict, plant: Plant) -> dict:
    """The program's keyword arguments for :func:`~ebf_identifier.core.programs.make_program`.

    The program is built once here, so that its constructor checks them.

    :raises ConfigError: naming the ``program.*`` parameter that is refused.
    """
    kind = values['program.kind']
    keyword = {name: key for key, name in PROGRAM_FIELDS.items()}
    params = {keyword[p.name]: values[p.name] for p in PROGRAM_PARAMETERS[kind]}
    if kind == 'sinusoid':
        # the parameter form has one amplitude for input program.input
        if len(params['amplitude']) != 1:
            raise ConfigError(f'expected 1 value, got {len(params["amplitude"])}',
                              parameter='program.amplitude')
        params['amplitude'] = params['amplitude'][0]
    try:
        make_program(kind, u_ref=plant.u_ref, **params)
    except ConfigError as exc:
        raise _named(exc, PROGRAM_FIELDS) from None
    return params


# ---------------------------------------------------------------------------- identifier
def _schedule_fields(name: str) -> dict:
    """The fields of schedule ``name`` (:class:`Schedule`) -> its parameters."""
    return {f'schedules.{name}{part}': f'identifier.schedule.{name}{part}'
            for part in ('', '.key', '.lower', '.values')}


def build_identifier(values: dict, A: np.ndarray, B: np.ndarray) -> IdentifierConfig:
    """The identifier's configuration; ``A`` (n, n), ``B`` (n, m) are the plant's
    linearisation, the initial G, H where ``identifier.G0`` / ``H0`` are empty.

    :raises ConfigError: naming the ``identifier.*`` (or ``simulation.dt``) parameter.
    """
    n, m = B.shape

    def matrix(name, shape, default):
        # the parameter form: n*n (or n*m) values row-major; [] for the default
        vals = values[name]
        if len(vals) == 0 and default is not None:
            return default.copy()
        if len(vals) != shape[0] * shape[1]:
            raise ConfigError(f'expected {shape[0] * shape[1]} values ({shape[0]} x '
                              f'{shape[1]} row-major, n = {n}, m = {m}), got {len(vals)}',
                              parameter=name)
        return np.array(vals, dtype=float).reshape(shape)

    G0 = matrix('identifier.G0', (n, n), A)
    H0 = matrix('identifier.H0', (n, m), B)
    names, inits = values['identifier.initial.names'], values['identifier.initial.values']
    if len(names) != len(inits):
        raise ConfigError(f'expected {len(names)} values (one per identifier.initial.names), '
                          f'got {len(inits)}', parameter='identifier.initial.values')
    for name, v in zip(names, inits):
        try:
            which, r, c = element_index(name, n, m)
        except ConfigError as exc:
            raise exc.named('identifier.initial.names') from None
        (G0 if which == 'G' else H0)[r, c] = v
    table = dict(IDENTIFIER_FIELDS)
    schedules = []
    for sname in values['identifier.schedules']:
        pre = f'identifier.schedule.{sname}'
        table.update(_schedule_fields(sname))
        try:
            schedules.append(Schedule(element=sname, key=values[f'{pre}.key'],
                                      lower=values[f'{pre}.lower'],
                                      values=values[f'{pre}.values']))
        except ConfigError as exc:
            raise _named(exc, table) from None
    limits = {key: values[f'identifier.limits.{key}'] or None for key in ('x_max', 'u_max')}
    try:
        law = LawConfig(**{arg: values[f'identifier.law.{key}']
                           for arg, key in LAW_FIELDS.items()})
        monitor = MonitorConfig(**{key: values[f'identifier.monitor.{key}']
                                   for key in MONITOR_FIELDS})
        monitor.floors(n, m)            # n + m values, or one, or none
        return IdentifierConfig(
            C=matrix('identifier.C', (n, n), None), P=matrix('identifier.P', (n, n), None),
            Gamma=matrix('identifier.Gamma', (n, n), None),
            Lambda=matrix('identifier.Lambda', (n, m), None), G0=G0, H0=H0,
            vary=tuple(values['identifier.vary']), schedules=tuple(schedules),
            integrator=values['identifier.integrator'],
            integrator_tolerance=values['identifier.integrator_tolerance'],
            integrator_past_limit=values['identifier.integrator_past_limit'],
            error_floor=values['identifier.error_floor'] or None,
            dt_ns=sample_step_ns(values['simulation.dt']),
            max_gap=values['identifier.limits.max_gap'],
            max_jump=values['identifier.limits.max_jump'],
            bound=values['identifier.guard.bound'],
            on_divergence=values['identifier.guard.reset'],
            checkpoint_interval=values['identifier.guard.checkpoint_interval'], law=law,
            monitor=monitor, **limits)
    except ConfigError as exc:
        raise _named(exc, table) from None


# ---------------------------------------------------------------------------- estimator
def build_method(values: dict) -> MethodSettings:
    """The estimator and its settings (``identifier.method``, ``identifier.rls.*``, ...).

    A value missing from ``values`` (a flat dict from before these parameters) takes its
    default.

    :raises ConfigError: naming the parameter.
    """
    defaults = MethodSettings()
    kwargs = {key: values.get(name, getattr(defaults, key)) for key, name in
              METHOD_FIELDS.items()}
    try:
        return MethodSettings(**kwargs)
    except ConfigError as exc:
        raise _named(exc, METHOD_FIELDS) from None


def build_estimator(values: dict, config: IdentifierConfig, *, A=None, B=None,
                    samples_total: int | None = None):
    """The one factory of the online estimator (:mod:`.estimators`): the Lyapunov
    identifier or the method ``identifier.method`` names, with ``config`` (n, m, masks,
    limits), the linear model ``A`` (n, n), ``B`` (n, m) and the run's length.

    :raises ConfigError: naming the parameter.
    """
    return make_estimator(config, build_method(values), A=A, B=B, samples_total=samples_total)
