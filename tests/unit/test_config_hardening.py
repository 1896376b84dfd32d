"""Every invalid scenario is one ConfigError naming the key, the expected and the actual value;
never another exception. Plus the security defaults (domain, discovery, recorder paths).

Property-based over mutated scenario dicts and mutated YAML files; explicit cases for each
kind of mistake (type, shape, range, definiteness, unknown key, missing key).
"""

import inspect
import os
import pathlib
import subprocess

import numpy as np
import pytest
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st

from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.scenario import from_parameters
from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario

REPO = pathlib.Path(__file__).resolve().parents[2]
FAST = settings(max_examples=80, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

SPRING = load_scenario('spring_stiffness_step').parameters
EBF = load_scenario('ebf_sinusoid').parameters


@pytest.mark.parametrize('name', list_scenarios())
def test_every_shipped_scenario_loads(name):
    sc = load_scenario(name)
    assert sc.identifier.dt == sc.dt and sc.identifier.bound == 1e6


# ------------------------------------------------------------------ explicit cases
CASES = {
    # type
    'dt_integer': ({'simulation.dt': 1}, r'simulation.dt: expected a float \(write integers '
                                          r'as floats.*got 1'),
    'C_strings': ({'identifier.C': ['a', 'b']}, r"identifier.C: expected a list of floats, "
                                               r"got \['a', 'b'\]"),
    'integrator_number': ({'identifier.integrator': 4.0}, r'identifier.integrator: expected a '
                                                          r'string, got 4.0'),
    'reset_choice': ({'identifier.guard.reset': 'never'}, r"identifier.guard.reset: expected "
                                                          r"'last' or 'initial', got 'never'"),
    # shape
    'C_length': ({'identifier.C': [-1.0, 0.0, -1.0]}, r'identifier.C: expected 4 values '
                                                      r'\(2 x 2 row-major.*got 3'),
    'x_max_length': ({'identifier.limits.x_max': [1.0, 2.0, 3.0]},
                     r'identifier.limits.x_max: expected a number or 2 numbers, got '
                     r'\[1.0, 2.0, 3.0\]'),
    'amplitude_length': ({'program.amplitude': [1.0, 2.0]},
                         r'program.amplitude: expected 1 or 1 values, got 2'),
    # range
    'dt_negative': ({'simulation.dt': -0.01}, r'simulation.dt: expected a finite value > 0, '
                                              r'got -0.01'),
    'dt_nan': ({'simulation.dt': float('nan')}, r'simulation.dt: expected a finite value > 0, '
                                                r'got nan'),
    'too_many_samples': ({'simulation.dt': 1e-9}, r'simulation.duration: expected at most 1e\+08'
                                                  r' samples'),
    'gamma_negative': ({'identifier.Gamma': [0.0, 0.0, -1.0, 0.0]},
                       r'identifier.Gamma: expected every gain >= 0, got Gamma\[1\]\[0\] = -1.0'),
    'gamma_inf': ({'identifier.Gamma': [0.0, 0.0, float('inf'), 0.0]},
                  r'identifier.Gamma: expected finite values, got \[\[0.0, 0.0\], \[inf, 0.0\]\]'),
    'max_gap_small': ({'identifier.limits.max_gap': 0.5},
                      r'identifier.limits.max_gap: expected a finite number in \[1, 1e\+100\], '
                      r'got 0.5'),
    'bound_below_G0': ({'identifier.guard.bound': 0.5}, r'identifier.guard.bound: expected at '
                                                        r'least max \|G0\|, \|H0\| = 5'),
    'checkpoint_zero': ({'identifier.guard.checkpoint_interval': 0},
                        r'identifier.guard.checkpoint_interval: expected an integer in 1..1e9, '
                        r'got 0'),
    'eps_range': ({'plant.eps1': 2.0}, r'plant.eps1: expected 0 <= eps1 < 1 \(eq. 33\), got 2.0'),
    'period_negative': ({'program.kind': 'sinusoid', 'program.input': 0, 'program.amplitude':
                         [1.0], 'program.period': -2.0, 'program.t0': None},
                        r'program.period: expected a finite value > 0, got -2.0'),
    'schedule_nan': ({'identifier.schedules': ['gamma_21'],
                      'identifier.schedule.gamma_21.key': 'x1',
                      'identifier.schedule.gamma_21.lower': [0.0, float('nan')],
                      'identifier.schedule.gamma_21.values': [1.0, 2.0]},
                     r'identifier.schedule.gamma_21.lower: expected finite bounds'),
    # definiteness
    'P_indefinite': ({'identifier.P': [1.0, 0.0, 0.0, -1.0]}, r'identifier.P: expected positive '
                                                             r'definite.*got eigenvalues'),
    'P_asymmetric': ({'identifier.P': [1.0, 0.5, 0.0, 1.0]}, r'identifier.P: expected a '
                                                            r'symmetric matrix, got'),
    'C_positive': ({'identifier.C': [1.0, 0.0, 0.0, 1.0]}, r'identifier.C: expected negative '
                                                          r'definite.*got eigenvalues'),
    # unknown / missing
    'unknown_key': ({'identifier.Gama': [1.0]}, r"unknown parameter\(s\) \['identifier.Gama'\]"),
    'unknown_section': ({'plant.colour': 'red'}, r"unknown parameter\(s\) \['plant.colour'\]"),
    'missing_key': ({'identifier.P': None}, r'identifier.P: missing \(expected double_array'),
    'missing_model': ({'plant.model': None}, r"plant.model: expected one of \['ebf_stol', "
                                             r"'spring'\], got None"),
}


@pytest.mark.parametrize('case', sorted(CASES))
def test_invalid_parameter_is_one_error_naming_key_expected_and_actual(case):
    changes, message = CASES[case]
    flat = dict(SPRING)
    for k, v in changes.items():
        if v is None:
            flat.pop(k, None)
        else:
            flat[k] = v
    with pytest.raises(ConfigError, match=message) as info:
        from_parameters(flat)
    assert '\n' not in str(info.value)


# ------------------------------------------------------------------ generated mutations
NASTY = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=20),
    st.lists(st.integers(-5, 5), max_size=20), st.lists(st.text(max_size=6), max_size=5),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
    st.lists(st.lists(st.floats(-10, 10), max_size=3), max_size=3),
)


def _mutate(base, data):
    flat = dict(base)
    keys = sorted(flat)
    touched = []
    for _ in range(data.draw(st.integers(1, 3))):
        op = data.draw(st.sampled_from(['set', 'set', 'delete', 'add', 'scale']))
        key = data.draw(st.sampled_from(keys))
        if op == 'set':
            flat[key] = data.draw(NASTY)
        elif op == 'delete':
            flat.pop(key, None)
        elif op == 'add':
            key = data.draw(st.sampled_from(['identifier', 'plant', 'program', 'simulation',
                                             'scenario'])) + '.' + data.draw(
                st.text('abcxyz_', min_size=1, max_size=6))
            flat[key] = data.draw(NASTY)
        else:
            v = flat.get(key)
            factor = data.draw(st.sampled_from([-1.0, 0.0, 1e-300, 1e300, float('nan')]))
            if isinstance(v, float):
                flat[key] = v * factor
            elif isinstance(v, list) and v and all(isinstance(x, float) for x in v):
                i = data.draw(st.integers(0, len(v) - 1))
                flat[key] = v[:i] + [v[i] * factor] + v[i + 1:]
        touched.append(key)
    return flat, touched


@FAST
@given(data=st.data(), base=st.sampled_from([SPRING, EBF]))
def test_mutated_scenarios_raise_only_config_errors_naming_a_key(data, base):
    import warnings
    flat, touched = _mutate(base, data)
    with warnings.catch_warnings():
        warnings.simplefilter('error')          # no RuntimeWarning either
        try:
            sc = from_parameters(flat)
        except ConfigError as exc:
            text = str(exc)
            assert text and '\n' not in text
            # the message names a parameter (a dotted scenario key)
            assert any(section in text for section in (
                'scenario.', 'plant', 'program', 'simulation.', 'identifier.', 'sensors.')), text
            return
    # accepted: the result is valid and usable
    assert sc.samples_total >= 1
    sc.make_identifier()


@FAST
@given(data=st.data())
def test_mutated_yaml_files_raise_only_config_errors(data, tmp_path_factory):
    text = (REPO / 'config' / 'spring_stiffness_step.yaml').read_text()
    op = data.draw(st.sampled_from(['truncate', 'replace', 'insert', 'nest']))
    pos = data.draw(st.integers(0, len(text)))
    if op == 'truncate':
        text = text[:pos]
    elif op == 'replace':
        text = text[:pos] + data.draw(st.sampled_from(
            [':', '- ', '[', '{', '}', '\t', '&a', '*a', '!!python/object ', '"', '\x00',
             '5', ' 1e999', '\n  x: 1\n'])) + text[pos + 1:]
    elif op == 'insert':
        text = text[:pos] + data.draw(st.text(max_size=10)) + text[pos:]
    else:
        text = data.draw(st.sampled_from([
            '', '5', '[1, 2]', '/**: 5', '/**: {ros__parameters: 5}',
            '/**: {ros__parameters: {identifier: {C: {a: 1}}}}', '/**: {x: 1}',
            '/**: {ros__parameters: {}}\nother: 1']))
    path = tmp_path_factory.mktemp('yaml') / 'mutated.yaml'
    path.write_bytes(text.encode('utf-8', errors='surrogatepass')
                     if data.draw(st.booleans()) else text.encode('utf-8', 'replace'))
    try:
        load_scenario(path)
    except ConfigError as exc:
        assert str(exc).startswith(str(path)) and '\n' not in str(exc)


@FAST
@given(field=st.sampled_from(['C', 'P', 'Gamma', 'Lambda', 'G0', 'H0', 'error_floor', 'vary',
                              'integrator', 'dt_ns', 'max_gap', 'x_max', 'u_max', 'bound',
                              'on_divergence', 'checkpoint_interval', 'schedules']),
       value=NASTY)
def test_identifier_config_raises_only_config_errors(field, value):
    base = dict(C=-np.eye(2), P=np.eye(2), Gamma=np.ones((2, 2)), Lambda=np.ones((2, 1)),
                G0=np.zeros((2, 2)), H0=np.zeros((2, 1)))
    base[field] = value
    try:
        IdentifierConfig(**base)
    except ConfigError as exc:
        assert field.split('_')[0].lower() in str(exc).lower() or 'element' in str(exc), exc


# ------------------------------------------------------------------ security defaults
def test_env_sh_defaults_to_localhost_discovery_and_domain_47():
    env = {k: v for k, v in os.environ.items()
           if k not in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    out = subprocess.run(['bash', '-c', f'source {REPO}/tools/env.sh && echo '
                          '"$ROS_DOMAIN_ID $ROS_AUTOMATIC_DISCOVERY_RANGE"'],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.stdout.split() == ['47', 'LOCALHOST'], out.stderr
    # and what is set is kept
    env.update(ROS_DOMAIN_ID='12', ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET')
    out = subprocess.run(['bash', '-c', f'source {REPO}/tools/env.sh && echo '
                          '"$ROS_DOMAIN_ID $ROS_AUTOMATIC_DISCOVERY_RANGE"'],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.stdout.split() == ['12', 'SUBNET']


def test_orchestrator_defaults_to_localhost_and_domain_47():
    from ebf_identifier.graph import orchestrate
    assert orchestrate.DEFAULT_DOMAIN_ID == 47
    sig = inspect.signature(orchestrate.run_scenario)
    assert sig.parameters['localhost_only'].default is True
    assert sig.parameters['domain_id'].default is None       # -> DEFAULT_DOMAIN_ID


@pytest.mark.parametrize('output, link, ok', [
    ('run1', None, True),
    ('sub/run1', None, True),
    ('../run1', None, False),
    ('sub/../../run1', None, False),
    ('/etc/run1', None, False),
    ('', None, False),
    ('.', None, False),
    ('link/run1', 'outside', False),
    ('link/run1', 'inside', True),
], ids=['plain', 'nested', 'dotdot', 'dotdot_nested', 'absolute_outside', 'empty', 'root',
        'symlink_out', 'symlink_in'])
def test_recorder_output_stays_inside_its_root(tmp_path, output, link, ok):
    from ebf_identifier.core.errors import UserError
    from ebf_identifier.nodes.recorder import resolve_output
    root = tmp_path / 'root'
    (root / 'inner').mkdir(parents=True)
    (tmp_path / 'outside').mkdir()
    if link == 'outside':
        (root / 'link').symlink_to(tmp_path / 'outside')
    elif link == 'inside':
        (root / 'link').symlink_to(root / 'inner')
    if ok:
        assert resolve_output(output, str(root)).is_relative_to(root.resolve())
    else:
        with pytest.raises(UserError):
            resolve_output(output, str(root))
