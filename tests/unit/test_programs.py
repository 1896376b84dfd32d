"""Control programs of ebf_identifier.core.programs."""

import numpy as np
import pytest

from ebf_identifier.core.programs import PROGRAMS
from ebf_identifier.core.programs import ControlProgram
from ebf_identifier.core.programs import make_program

U_REF = np.array([0.5399, -3.976, 49.97])   # EBF/STOL reference controls, eq. 47
U_TARGET = np.array([0.2529, -11.331, 45.0])  # the 120 ft/s target (ebf_model_notes.md)


@pytest.mark.parametrize('kind, params, t, expected', [
    ('hold', {}, 3.0, U_REF),
    ('step', {'amplitude': 0.4}, 0.0, U_REF + 0.4),
    ('step', {'amplitude': 0.4, 't0': 2.0}, 1.999, U_REF),
    ('step', {'amplitude': 0.4, 't0': 2.0}, 2.0, U_REF + 0.4),
    ('step', {'amplitude': [0.1, 0.0, -5.0]}, 1.0, U_REF + [0.1, 0.0, -5.0]),
    ('ramp', {'amplitude': 0.4, 'ramp_time': 10.0}, -1.0, U_REF),
    ('ramp', {'amplitude': 0.4, 'ramp_time': 10.0}, 2.5, U_REF + 0.1),
    ('ramp', {'amplitude': 0.4, 'ramp_time': 10.0}, 25.0, U_REF + 0.4),
    ('ramp', {'amplitude': [0.4, 0.0, 2.0], 'ramp_time': 10.0}, 5.0, U_REF + [0.2, 0.0, 1.0]),
    ('sinusoid', {'amplitude': 0.1, 'period': 20.0}, 5.0, U_REF + [0.1, 0.0, 0.0]),
    ('sinusoid', {'amplitude': 0.1, 'period': 20.0}, 15.0, U_REF - [0.1, 0.0, 0.0]),
    ('sinusoid', {'amplitude': 0.1, 'period': 20.0}, 10.0, U_REF),
    ('sinusoid', {'amplitude': 2.0, 'period': 4.0, 'index': 2}, 1.0, U_REF + [0, 0, 2.0]),
    ('sinusoid', {'amplitude': [0.1, 1.0, 0.0], 'period': 20.0}, 5.0, U_REF + [0.1, 1.0, 0]),
    ('sinusoid', {'amplitude': 0.1, 'period': 20.0, 'cycles': 5}, 85.0, U_REF + [0.1, 0, 0]),
    ('sinusoid', {'amplitude': 0.1, 'period': 20.0, 'cycles': 5}, 105.0, U_REF),
    ('transition', {'u_target': U_TARGET, 'ramp_time': 50.0}, 0.0, U_REF),
    ('transition', {'u_target': U_TARGET, 'ramp_time': 50.0}, 25.0, (U_REF + U_TARGET) / 2),
    ('transition', {'u_target': U_TARGET, 'ramp_time': 50.0}, 50.0, U_TARGET),
    ('transition', {'u_target': U_TARGET, 'ramp_time': 50.0}, 80.0, U_TARGET),
], ids=['hold', 'step-at-0', 'step-before-t0', 'step-at-t0', 'step-vector', 'ramp-before',
        'ramp-quarter', 'ramp-after', 'ramp-vector', 'eq48-t5', 'eq48-t15', 'eq48-t10',
        'sinusoid-index', 'sinusoid-vector', 'sinusoid-last-cycle', 'sinusoid-held',
        'transition-start', 'transition-mid',
        'transition-end', 'transition-held'])
def test_program_values(kind, params, t, expected):
    program = make_program(kind, u_ref=U_REF, **params)
    assert isinstance(program, ControlProgram) and program.kind == kind
    u = program.u(t)
    assert u.shape == (3,)
    np.testing.assert_allclose(u, expected, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(program.values(np.array([0.0, t]))[1], u, rtol=0, atol=0)


def test_eq48_values():
    # C_T = 0.5399 + 0.1 sin(pi t / 10)                                           (eq. 48)
    program = make_program('sinusoid', u_ref=U_REF, amplitude=0.1, period=20.0)
    assert program.u(5.0)[0] == pytest.approx(0.6399, abs=1e-12)
    assert program.u(15.0)[0] == pytest.approx(0.4399, abs=1e-12)
    ts = np.linspace(0.0, 100.0, 1001)
    np.testing.assert_allclose(program.values(ts)[:, 0], 0.5399 + 0.1 * np.sin(np.pi * ts / 10),
                               atol=1e-14)
    np.testing.assert_array_equal(program.values(ts)[:, 1:], np.tile(U_REF[1:], (ts.size, 1)))


def test_spring_programs_of_the_thesis():
    # u = 0.4 for t >= 0;  u = 0.4 t / 10 for t < 10, then 0.4
    step = make_program('step', u_ref=[0.0], amplitude=0.4)
    ramp = make_program('ramp', u_ref=[0.0], amplitude=0.4, ramp_time=10.0)
    ts = np.linspace(0.0, 50.0, 2501)
    np.testing.assert_allclose(step.values(ts)[:, 0], 0.4)
    np.testing.assert_allclose(ramp.values(ts)[:, 0], np.where(ts < 10, 0.4 * ts / 10, 0.4),
                               atol=1e-15)


@pytest.mark.parametrize('kind, params', [
    ('ramp', {'amplitude': [0.4, -1.0, 3.0], 'ramp_time': 10.0}),
    ('transition', {'u_target': U_TARGET, 'ramp_time': 50.0}),
], ids=['ramp', 'transition'])
def test_continuity_at_ramp_time(kind, params):
    program = make_program(kind, u_ref=U_REF, **params)
    T = params['ramp_time']
    for h in (1e-3, 1e-6, 1e-9):
        jump = np.max(np.abs(program.u(T + h) - program.u(T - h)))
        slope = np.max(np.abs(program.u(T) - program.u(0.0))) / T
        assert jump <= 2 * h * slope * (1 + 1e-6) + 1e-12
    np.testing.assert_allclose(program.u(T + 1.0), program.u(T), atol=0)


@pytest.mark.parametrize('kind, params, match', [
    ('chirp', {}, r"'chirp'.*step, ramp, sinusoid, transition, hold"),
    ('step', {'amplitude': 0.1, 'width': 1.0}, r"'width'.*amplitude, t0"),
    ('step', {}, r"missing parameter 'amplitude'"),
    ('hold', {'amplitude': 1.0}, r"'amplitude'.*\(none\)"),
    ('ramp', {'amplitude': 0.1, 'ramp_time': 0.0}, r'ramp_time: expected a finite value > 0, '
                                                   r'got 0.0'),
    ('ramp', {'amplitude': [0.1, 0.2], 'ramp_time': 1.0}, r'amplitude: expected 1 or 3 values, '
                                                          r'got 2'),
    ('sinusoid', {'amplitude': 0.1, 'period': -2.0}, r'period'),
    ('sinusoid', {'amplitude': 0.1, 'period': 2.0, 'index': 3}, r'index.*0\.\.2'),
    ('sinusoid', {'amplitude': [0.1, 0, 0], 'period': 2.0, 'index': 0}, r'index.*None'),
    ('sinusoid', {'amplitude': 0.1, 'period': 2.0, 'cycles': -1}, r'cycles.*>= 0, got -1'),
    ('transition', {'u_target': [1.0], 'ramp_time': 50.0}, r'u_target: expected 3 values '
                                                           r'\(one per input\), got 1'),
    ('step', {'amplitude': float('nan')}, r'amplitude.*finite'),
], ids=['unknown-kind', 'unknown-param', 'missing-param', 'hold-param', 'ramp-time',
        'amplitude-shape', 'period', 'index-range', 'index-with-vector', 'cycles',
        'target-shape',
        'nan'])
def test_make_program_rejects(kind, params, match):
    with pytest.raises(ValueError, match=match):
        make_program(kind, u_ref=U_REF, **params)


def test_make_program_rejects_bad_u_ref():
    with pytest.raises(ValueError, match='u_ref'):
        make_program('hold', u_ref=np.zeros((2, 2)))


def test_programs_are_frozen_and_registered():
    assert set(PROGRAMS) == {'step', 'ramp', 'sinusoid', 'transition', 'hold'}
    program = make_program('step', u_ref=U_REF, amplitude=0.1)
    with pytest.raises(AttributeError):
        program.t0 = 3.0
    with pytest.raises(ValueError):
        program.u_ref[0] = 1.0
