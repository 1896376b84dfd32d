"""The one time base (ebf_identifier.core.clock): integer nanoseconds, and the conversions."""

import numpy as np
import pytest

from ebf_identifier.core import clock


@pytest.mark.parametrize('dt, want', [(0.01, 10_000_000), (0.02, 20_000_000),
                                      (1e-9, 1), (0.1, 100_000_000), (1 / 3, 333_333_333)],
                         ids=['10ms', '20ms', '1ns', '100ms', 'third'])
def test_dt_ns_rounds_to_the_nearest_ns_and_back_to_the_same_float(dt, want):
    assert clock.dt_ns(dt) == want
    # the float of the integer step is the float the user wrote (every shipped dt is)
    assert clock.dt_ns(clock.seconds(want)) == want
    if dt != 1 / 3:
        assert clock.seconds(want) == dt


@pytest.mark.parametrize('dt', [0.0, -0.01, 4e-10, float('nan'), float('inf'), 'x', None],
                         ids=['zero', 'negative', 'below-1ns', 'nan', 'inf', 'text', 'none'])
def test_dt_ns_refuses_a_step_below_1ns_or_not_a_number(dt):
    with pytest.raises(ValueError, match='dt: expected'):
        clock.dt_ns(dt)


def test_ns_takes_any_sign_and_refuses_non_finite():
    assert clock.ns(0.0) == 0 and clock.ns(-0.5) == -500_000_000 and clock.ns(2.5) == 2_500_000_000
    with pytest.raises(ValueError, match='finite'):
        clock.ns(float('inf'))


@pytest.mark.parametrize('span, step, want', [(100.0, 0.01, 10_000), (10.0, 0.02, 500),
                                              (0.015, 0.01, 2), (0.0149, 0.01, 1), (0.0, 0.01, 0)],
                         ids=['100s', '10s', 'half-up', 'below-half', 'none'])
def test_steps_rounds_to_the_nearest_whole_step(span, step, want):
    assert clock.steps(clock.ns(span), clock.dt_ns(step)) == want


def test_stamps_split_and_join_exactly_beyond_float_precision():
    t = 1_700_000_000_123_456_789           # 2023, in ns: beyond a float's 2**53
    sec, nanosec = clock.split_ns(t)
    assert (sec, nanosec) == (1_700_000_000, 123_456_789)
    assert clock.join_ns(sec, nanosec) == t
    assert clock.split_ns(-1) == (-1, 999_999_999)


def test_sample_times_seconds_and_ms_of_ints_and_arrays():
    step = clock.dt_ns(0.01)
    assert clock.sample_time_ns(3, step) == 30_000_000
    k = np.arange(5)
    assert clock.sample_time_ns(k, step).dtype == np.int64
    assert np.array_equal(clock.seconds(clock.sample_time_ns(k, step)), k / 100)
    assert clock.ms(1_500_000) == 1.5
    assert np.array_equal(clock.ms(np.array([1_000_000, 2_500_000])), [1.0, 2.5])


# ------------------------------------------------------------------ the step, held once as ns
def _config(**kw):
    from ebf_identifier.core.config import IdentifierConfig
    return IdentifierConfig(C=-np.eye(1), P=np.eye(1), Gamma=np.ones((1, 1)),
                            Lambda=np.ones((1, 1)), G0=np.zeros((1, 1)), H0=np.zeros((1, 1)),
                            **kw)


def test_the_scenario_and_its_identifier_hold_the_users_dt_as_whole_ns():
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('spring_stiffness_step')
    assert sc.parameters['simulation.dt'] == 0.02               # the user's float, in the file
    assert sc.dt_ns == sc.identifier.dt_ns == 20_000_000
    assert sc.dt == sc.identifier.dt == 0.02                    # seconds of the ns, for readers
    assert sc.samples_total == clock.steps(clock.ns(sc.duration), sc.dt_ns) + 1
    odd = sc.with_parameters(**{'simulation.dt': 0.0123456789012})
    assert odd.dt_ns == 12_345_679 and odd.identifier.dt_ns == odd.dt_ns


@pytest.mark.parametrize('dt, message', [
    (4e-10, r'^simulation.dt: expected at least 1 ns, got 4e-10 s$'),
    (-0.01, r'^simulation.dt: expected a finite value > 0, got -0.01$')], ids=['below-1ns', 'neg'])
def test_a_step_below_1ns_is_refused_naming_simulation_dt(dt, message):
    from ebf_identifier.core.config import ConfigError
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('spring_stiffness_step')
    with pytest.raises(ConfigError, match=message):
        sc.with_parameters(**{'simulation.dt': dt, 'simulation.duration': 1e-9})


@pytest.mark.parametrize('value', [0.01, 10_000_000.0, True, 0, -1, 2 ** 63, '10'],
                         ids=['seconds', 'float-ns', 'bool', 'zero', 'negative', 'beyond-int64',
                              'text'])
def test_identifier_config_takes_a_whole_number_of_ns_only(value):
    from ebf_identifier.core.config import ConfigError
    with pytest.raises(ConfigError, match=r'^dt_ns: expected a whole number of ns in 1\.\.'):
        _config(dt_ns=value)


def test_identifier_config_dt_is_its_ns_in_seconds_and_replace_keeps_it():
    cfg = _config(dt_ns=np.int64(20_000_000))
    assert cfg.dt_ns == 20_000_000 and type(cfg.dt_ns) is int and cfg.dt == 0.02
    assert _config().dt_ns is None and _config().dt is None
    assert cfg.replace(max_gap=3.0).dt_ns == 20_000_000
    assert cfg.replace(dt_ns=None).dt is None


def test_the_mapping_holds_its_grid_step_as_whole_ns():
    from ebf_identifier.core.config import ConfigError
    from ebf_identifier.core.mapping import mapping_from_parameters
    flat = {'mapping.name': 'rig', 'mapping.dt': 0.005, 'mapping.states': ['v'],
            'mapping.inputs': ['F'],
            'mapping.signal.v.topic': '/odom', 'mapping.signal.v.type': 'nav_msgs/msg/Odometry',
            'mapping.signal.v.field': 'twist.twist.linear.x',
            'mapping.signal.F.topic': '/u', 'mapping.signal.F.type': 'std_msgs/Float64MultiArray',
            'mapping.signal.F.field': 'data[0]'}
    m = mapping_from_parameters(flat)
    assert m.dt_ns == 5_000_000 and m.dt == 0.005
    with pytest.raises(ConfigError, match=r'^mapping.dt: expected at least 1 ns, got 1e-10 s$'):
        mapping_from_parameters(dict(flat, **{'mapping.dt': 1e-10}))
