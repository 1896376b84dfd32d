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
