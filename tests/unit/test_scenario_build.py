"""The scenario schema, its builders and the rules in the constructors they protect.

A constructor refuses a bad value itself (a Python caller cannot bypass the rule) with a
ConfigError whose ``field`` is its argument; the scenario builder names the parameter
(``.parameter``) through an explicit table, so every table entry is checked against the
schema and the constructors' signatures.
"""

import dataclasses
import math
import pickle

import numpy as np
import pytest

from ebf_identifier.core import build
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.plants import EbfStolPlant
from ebf_identifier.core.plants import SpringPlant
from ebf_identifier.core.programs import PROGRAMS
from ebf_identifier.core.programs import RampProgram
from ebf_identifier.core.programs import SinusoidProgram
from ebf_identifier.core.programs import StepProgram
from ebf_identifier.core.programs import TransitionProgram
from ebf_identifier.core.schedule import Schedule
from ebf_identifier.core.scenario import from_parameters
from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.schema import PLANT_PARAMETERS
from ebf_identifier.core.schema import PROGRAM_PARAMETERS
from ebf_identifier.core.schema import is_live
from ebf_identifier.core.schema import parameters_for
from ebf_identifier.core.schema import schedule_parameters
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.scenario_file import load_scenario

SPRING = load_scenario('spring_stiffness_step').parameters
EBF = load_scenario('ebf_transition_rows').parameters      # has schedules
GAINS = dict(C=-np.eye(2), P=np.eye(2), Gamma=np.ones((2, 2)), Lambda=np.ones((2, 1)),
             G0=np.zeros((2, 2)), H0=np.zeros((2, 1)))


# ------------------------------------------------------------------ ConfigError
def test_config_error_is_a_user_error_and_a_value_error_carrying_its_parts():
    exc = ConfigError('expected a float, got 1', field='dt')
    assert isinstance(exc, UserError) and isinstance(exc, ValueError)
    assert str(exc) == 'dt: expected a float, got 1'
    named = exc.named('simulation.dt').at('a.yaml')
    assert (named.field, named.parameter, named.source) == ('dt', 'simulation.dt', 'a.yaml')
    assert str(named) == 'a.yaml: simulation.dt: expected a float, got 1'
    again = pickle.loads(pickle.dumps(named))
    assert str(again) == str(named) and again.parameter == 'simulation.dt'


# ------------------------------------------------------------------ constructors
BAD_CONSTRUCTIONS = {
    'spring_eps1_one': (SpringPlant, {'eps1': 1.0}, 'eps1',
                        r'^eps1: expected 0 <= eps1 < 1 \(eq. 33\), got 1.0$'),
    'spring_eps2_negative': (SpringPlant, {'eps2': -0.1}, 'eps2',
                             r'^eps2: expected 0 <= eps2 < 1 \(eq. 33\), got -0.1$'),
    'spring_eps_nan': (SpringPlant, {'eps1': math.nan}, 'eps1', r'^eps1: expected 0 <= eps1'),
    'ebf_thrust_input': (EbfStolPlant, {'thrust_input': 'X'}, 'thrust_input',
                         r"^thrust_input: expected one of \['T', 'CT'\], got 'X'$"),
    'ebf_pitch_sign_list': (EbfStolPlant, {'pitch_sign': ['S']}, 'pitch_sign',
                            r"^pitch_sign: expected one of \['S', 'U'\], got \['S'\]$"),
    'ebf_pitch_sign_array': (EbfStolPlant, {'pitch_sign': np.array(['S', 'U'])}, 'pitch_sign',
                             r'^pitch_sign: expected one of'),
    'step_amplitude_size': (StepProgram, {'u_ref': np.zeros(3), 'amplitude': [1.0, 2.0]},
                            'amplitude', r'^amplitude: expected 1 or 3 values, got 2$'),
    'step_t0_inf': (StepProgram, {'u_ref': np.zeros(1), 'amplitude': 1.0, 't0': math.inf},
                    't0', r'^t0: expected a finite number, got inf$'),
    'ramp_time_zero': (RampProgram, {'u_ref': np.zeros(1), 'amplitude': 1.0, 'ramp_time': 0.0},
                       'ramp_time', r'^ramp_time: expected a finite value > 0, got 0.0$'),
    'sinusoid_index': (SinusoidProgram, {'u_ref': np.zeros(2), 'amplitude': 1.0,
                                         'period': 2.0, 'index': 2},
                       'index', r'^index: expected an integer in 0..1, got 2$'),
    'transition_target': (TransitionProgram, {'u_ref': np.zeros(2), 'u_target': [1.0],
                                              'ramp_time': 1.0},
                          'u_target', r'^u_target: expected 2 values \(one per input\), got 1$'),
    'schedule_band': (Schedule, {'element': 'gamma_11', 'key': 'x1', 'lower': (0.0, 0.0),
                                 'values': (1.0, 2.0)},
                      'schedules.gamma_11.lower', r'^schedules.gamma_11.lower: expected strictly'),
    'config_gamma': (IdentifierConfig, dict(GAINS, Gamma=-np.ones((2, 2))), 'Gamma',
                     r'^Gamma: expected every gain >= 0'),
    'config_reset': (IdentifierConfig, dict(GAINS, on_divergence='never'), 'on_divergence',
                     r"^on_divergence: expected 'last' or 'initial', got 'never'$"),
    'config_x_max': (IdentifierConfig, dict(GAINS, x_max=[1.0, 2.0, 3.0]), 'x_max',
                     r'^x_max: expected a number or 2 numbers, got \[1.0, 2.0, 3.0\]$'),
    'config_vary_outside': (IdentifierConfig, dict(GAINS, vary=('g31',)), 'vary',
                            r"^vary: element 'g31': outside G \(2 x 2\)"),
}


@pytest.mark.parametrize('case', sorted(BAD_CONSTRUCTIONS))
def test_direct_construction_refuses_bad_values_naming_the_field(case):
    cls, kwargs, field, message = BAD_CONSTRUCTIONS[case]
    with pytest.raises(ConfigError, match=message) as info:
        cls(**kwargs)
    assert info.value.field == field and info.value.parameter is None


def test_one_amplitude_is_a_scalar_for_every_input():
    program = StepProgram(u_ref=np.array([1.0, 2.0, 3.0]), amplitude=[0.5])
    np.testing.assert_array_equal(program.u(1.0), [1.5, 2.5, 3.5])


# ------------------------------------------------------------------ builders name parameters
def _with(base, changes):
    flat = dict(base)
    flat.update(changes)
    return flat


BAD_PARAMETERS = {
    'eps': (SPRING, {'plant.eps1': 1.5}, 'plant.eps1'),
    'thrust_input': (EBF, {'plant.thrust_input': 'X'}, 'plant.thrust_input'),
    'pitch_sign': (EBF, {'plant.pitch_sign': 'u'}, 'plant.pitch_sign'),
    't0': (SPRING, {'program.t0': math.inf}, 'program.t0'),
    'amplitude': (SPRING, {'program.amplitude': [0.1, 0.2]}, 'program.amplitude'),
    'ramp_time': (EBF, {'program.ramp_time': 0.0}, 'program.ramp_time'),
    'target': (EBF, {'program.target': [1.0]}, 'program.target'),
    'dt': (SPRING, {'simulation.dt': -1.0}, 'simulation.dt'),
    'integrator': (SPRING, {'identifier.integrator': 'euler'}, 'identifier.integrator'),
    'gamma': (SPRING, {'identifier.Gamma': [0.0, 0.0, -1.0, 0.0]}, 'identifier.Gamma'),
    'q': (SPRING, {'identifier.C': [-1.0, 0.0, 9.0, -1.0], 'identifier.P': [1.0, 0.0, 0.0, 30.0]},
          'identifier.C, identifier.P'),
    'vary_zero_gain': (SPRING, {'identifier.vary': ['g11']}, 'identifier.vary'),
    'vary_outside': (SPRING, {'identifier.vary': ['g31']}, 'identifier.vary'),
    'initial_name': (SPRING, {'identifier.initial.names': ['q11'],
                              'identifier.initial.values': [0.0]}, 'identifier.initial.names'),
    'reset': (SPRING, {'identifier.guard.reset': 'never'}, 'identifier.guard.reset'),
    'x_max': (SPRING, {'identifier.limits.x_max': [1.0, 2.0, 3.0]}, 'identifier.limits.x_max'),
    'checkpoint': (SPRING, {'identifier.guard.checkpoint_interval': 0},
                   'identifier.guard.checkpoint_interval'),
    'schedule_values': (EBF, {'identifier.schedule.gamma_11.values': [0.1, -1.0, 0.001, 0.0001]},
                        'identifier.schedule.gamma_11.values'),
    'schedule_key': (EBF, {'identifier.schedule.gamma_11.key': 'x9'},
                     'identifier.schedule.gamma_11.key'),
    'type': (SPRING, {'simulation.duration': 50}, 'simulation.duration'),
}


@pytest.mark.parametrize('case', sorted(BAD_PARAMETERS))
def test_builder_error_carries_the_parameter_name(case):
    base, changes, parameter = BAD_PARAMETERS[case]
    with pytest.raises(ConfigError) as info:
        from_parameters(_with(base, changes))
    assert info.value.parameter == parameter
    assert str(info.value).startswith(f'{parameter}: ') and '\n' not in str(info.value)


def _schema_names(flat) -> set:
    return {p.name for p in parameters_for(flat)}


def test_identifier_field_table_covers_every_config_field_with_a_real_parameter():
    fields = {f.name for f in dataclasses.fields(IdentifierConfig) if f.init}
    assert fields <= set(build.IDENTIFIER_FIELDS)
    names = _schema_names(SPRING)
    for field, parameters in build.IDENTIFIER_FIELDS.items():
        assert set(parameters.split(', ')) <= names, field


def test_program_field_table_is_every_program_argument_and_parameter():
    arguments = {f.name for cls in PROGRAMS.values() for f in dataclasses.fields(cls)
                 if f.init and f.name != 'u_ref'}
    assert arguments == set(build.PROGRAM_FIELDS)
    parameters = {p.name for table in PROGRAM_PARAMETERS.values() for p in table}
    assert parameters == set(build.PROGRAM_FIELDS.values())


def test_plant_parameters_are_the_plants_arguments():
    from ebf_identifier.core.plants import PLANTS
    for model, table in PLANT_PARAMETERS.items():
        arguments = {f.name for f in dataclasses.fields(PLANTS[model]) if f.init}
        assert {p.name.split('.', 1)[1] for p in table} <= arguments, model


# ------------------------------------------------------------------ live and read-only
def test_live_parameters_are_the_gains_vary_and_schedule_bands():
    every = parameters_for(EBF)
    live = sorted(p.name for p in every if p.live)
    bands = [p.name for s in EBF['identifier.schedules'] for p in schedule_parameters(s)]
    # the robust laws and the monitor's settings too (issue 13), but not whether it runs
    robust = [p.name for p in PARAMETERS if p.name.startswith('identifier.law.')] + [
        f'identifier.monitor.{k}' for k in ('window', 'rate', 'floor', 'max_corr', 'max_cond',
                                            'freeze_unexcited')]
    assert live == sorted(['identifier.C', 'identifier.P', 'identifier.Gamma',
                           'identifier.Lambda', 'identifier.vary', *bands, *robust])
    for p in every:
        assert p.read_only is (not p.live) and is_live(p.name) is p.live, p.name


@pytest.mark.parametrize('name, live', [
    ('identifier.vary', True), ('identifier.Gamma', True),
    ('identifier.schedule.gamma_11.values', True), ('identifier.schedule.lambda_12.key', True),
    ('identifier.Cx', False), ('identifier.G0', False), ('identifier.schedules', False),
    ('identifier.schedule.values', False), ('identifier.schedule.gamma_11.colour', False),
    ('simulation.dt', False), ('plant.eps1', False), ('diagnostics_period', False),
])
def test_is_live(name, live):
    assert is_live(name) is live


def test_every_fixed_parameter_is_declared_once():
    names = [p.name for p in PARAMETERS]
    assert len(names) == len(set(names))


def test_vary_change_is_a_valid_new_config_with_other_masks():
    """What a live vary change hands to Identifier.set_config: same n, m, other masks."""
    sc = load_scenario('spring_stiffness_step')
    assert sc.identifier.varying() == ['g21']
    changed = sc.with_parameters(**{'identifier.vary': ['g21', 'g22']})
    assert changed.identifier.varying() == ['g21', 'g22']
    assert (changed.identifier.n, changed.identifier.m) == (sc.identifier.n, sc.identifier.m)
    np.testing.assert_array_equal(changed.identifier.gamma_base, [[0.0, 0.0], [100.0, 100.0]])
    np.testing.assert_array_equal(changed.identifier.G0, sc.identifier.G0)
