"""One record, one clock: the estimate's fields derive from :class:`Estimate`, and every
path computes from the same integer-nanosecond stamps.

The message classes are used without rclpy (no init, no serialization): building and
reading messages is all the conversions do.
"""

import dataclasses

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantSample
import numpy as np
import pytest

from ebf_identifier.ros.conversions import estimate_from_msg
from ebf_identifier.ros.conversions import estimate_msg
from ebf_identifier.ros.conversions import MessageError
from ebf_identifier.ros.conversions import ns_from_stamp
from ebf_identifier.ros.conversions import sample_from_msg
from ebf_identifier.ros.conversions import sample_msg
from ebf_identifier.ros.conversions import stamp_from_ns
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.estimate import Estimate
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.estimate import History
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.integrators import RK4
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.core.simulate import PlantSimulation
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.results import csv_columns
from ebf_identifier.io.results import from_history
from ebf_identifier.io.results import KEYS
from ebf_identifier.io.results import load_results
from ebf_identifier.io.results import save_csv
from ebf_identifier.io.results import save_results


@pytest.fixture(scope='module')
def short():
    """A short spring run (2.5 s, 251 samples: the size the issue measured)."""
    return load_scenario('spring_stiffness_input_step').with_parameters(
        **{'simulation.duration': 2.5})


def assert_same(a, b, names=None):
    """Every record field bit for bit (NaN where NaN)."""
    for spec in FIELDS:
        x, y = np.asarray(getattr(a, spec.name)), np.asarray(getattr(b, spec.name))
        assert x.dtype == y.dtype and x.shape == y.shape, spec.name
        assert np.array_equal(x, y, equal_nan=spec.dtype is float), spec.name


# ---------------------------------------------------------------------------- one clock
def test_clock_is_integer_nanoseconds():
    assert dt_ns(0.01) == 10_000_000 and dt_ns(1e-3) == 1_000_000
    assert sample_time_ns(250, dt_ns(0.01)) == 2_500_000_000
    assert seconds(2_500_000_000) == 2.5
    assert np.array_equal(sample_time_ns(np.arange(3), 7), [0, 7, 14])
    with pytest.raises(ValueError, match=r'dt: expected at least 1 ns, got 1e-10'):
        dt_ns(1e-10)


@pytest.mark.parametrize('t_ns', [0, 1, 999_999_999, 1_000_000_000, 10**18 + 123_456_789],
                         ids=['zero', 'one', 'below_1s', 'one_s', 'far'])
def test_stamps_convert_exactly(t_ns):
    stamp = stamp_from_ns(t_ns)
    assert 0 <= stamp.nanosec < 10**9 and ns_from_stamp(stamp) == t_ns


def test_offline_core_and_messages_compute_from_identical_stamps(short):
    """The sampled core, and samples sent as messages and read back as the nodes do, give
    the same stamps and the same estimates, bit for bit -- also through estimate messages."""
    offline = run_sampled(short)
    step = dt_ns(short.dt)
    assert np.array_equal(offline.t_ns, np.arange(len(offline.t_ns)) * step)
    assert np.array_equal(offline.t, seconds(offline.t_ns))
    core = short.make_identifier()
    live = []
    for s in PlantSimulation(short):
        msg = sample_msg(s, short.name)
        got = sample_from_msg(msg, core.config.n, core.config.m)
        assert got.t_ns == s.t_ns == ns_from_stamp(msg.header.stamp)
        est = core.update(got.t_ns, got.x, got.u, index=got.index)
        out = estimate_msg(est, short.name)
        assert out.header.stamp == msg.header.stamp
        live.append(estimate_from_msg(out))
    assert_same(history_from_estimates(live, offline.x, offline.u), offline)


def test_the_old_float_times_differed_in_the_last_bit(short):
    """Why one clock: k * dt and the stamps' seconds are not the same doubles."""
    k = np.arange(short.samples_total)
    t_ns = sample_time_ns(k, dt_ns(short.dt))
    assert np.count_nonzero(k * short.dt != seconds(t_ns)) > 0
    assert np.array_equal(simulate_plant(short)['t_ns'], t_ns)


# ---------------------------------------------------------------------------- one record
def test_every_field_reaches_history_results_message_and_csv(short, tmp_path):
    names = [spec.name for spec in FIELDS]
    # every field is a column, but the estimator's name, constant over a run: a message field
    assert names + ['method'] == [f.name for f in dataclasses.fields(Estimate)]
    hist = run_sampled(short)
    history_fields = {f.name for f in dataclasses.fields(History)}
    msg_fields = set(IdentifierEstimate.get_fields_and_field_types())
    assert 'method' in msg_fields
    plant = short.make_plant()
    data = from_history(hist, plant.x_ref, plant.u_ref)
    csv = save_csv(tmp_path / 'run.csv', data)
    header = csv.read_text().splitlines()[0].split(',')
    assert header == [name for name, _ in csv_columns(data)]
    n, m = plant.n, plant.m
    for spec in FIELDS:
        assert spec.name in history_fields and spec.name in KEYS, spec.name
        assert getattr(hist, spec.name).shape == (len(hist.t_ns),) + spec.dims(n, m)
        assert spec.msg == 'header.stamp' or spec.msg in msg_fields, spec.name
        if spec.shape == 'scalar':
            assert spec.name in header, spec.name
        else:
            count = int(np.prod(spec.dims(n, m)))
            assert sum(h.startswith(spec.msg) and h[len(spec.msg):].isdigit()
                       for h in header) == count, spec.name
    # and a results file keeps every field
    path = save_results(tmp_path / 'run.npz', data, scenario_yaml(short), 'offline-sampled')
    back, _, _ = load_results(path)
    assert set(back) == set(KEYS)
    for spec in FIELDS:
        assert np.array_equal(back[spec.name], getattr(hist, spec.name),
                              equal_nan=spec.dtype is float), spec.name


def test_empty_history_has_the_shapes():
    hist = history_from_estimates([], np.empty((0, 2)), np.empty((0, 1)))
    assert hist.G.shape == (0, 2, 2) and hist.lam.shape == (0, 2, 1) and hist.t.shape == (0,)


def _estimate_message(n=2, m=1):
    core = load_scenario('spring_stiffness_step').make_identifier()
    return estimate_msg(core.update(0, np.zeros(n), np.zeros(m)), 'test')


@pytest.mark.parametrize('field, values', [
    ('g', [1.0, 2.0, 3.0]), ('h', []), ('y', [0.0] * 5), ('lambda_gains', [1.0] * 3)],
    ids=['g_short', 'h_empty', 'y_long', 'lambda_long'])
def test_estimate_message_with_wrong_lengths_is_refused_naming_the_field(field, values):
    msg = _estimate_message()
    setattr(msg, field, values)
    with pytest.raises(MessageError, match=rf'^estimate 0: {field} has {len(values)} values; '
                                           rf'n = 2, m = 1 need \d+$'):
        estimate_from_msg(msg)


def test_estimate_message_with_wrong_n_is_refused():
    msg = _estimate_message()
    msg.n = 3
    with pytest.raises(MessageError, match=r'estimate 0: g has 4 values; n = 3, m = 1 need 9'):
        estimate_from_msg(msg)


def test_sample_message_lengths_are_checked_before_conversion():
    msg = PlantSample(index=4, x=[0.0] * 100_000, u=[0.0], x_abs=[0.0, 0.0], u_abs=[0.0])
    with pytest.raises(SampleRejected, match=r'sample 4: expected x of length 2 and u of '
                                             r'length 1, got 100000 and 1') as info:
        sample_from_msg(msg, 2, 1)
    assert info.value.reason == 'shape'
    msg = PlantSample(index=5, x=[0.0, 0.0], u=[0.0], x_abs=[0.0], u_abs=[0.0])
    with pytest.raises(SampleRejected, match=r'sample 5: expected x_abs of length 2, got 1'):
        sample_from_msg(msg)


# ---------------------------------------------------------------------------- public seams
def test_resume_from_an_estimate_message_continues_as_the_original(short):
    """resume_from(estimate_from_msg(...)) with u known continues bit for bit (RK4)."""
    s = simulate_plant(short)
    full = run_sampled(short, s)
    first = short.make_identifier()
    for k in range(100):
        last = first.update(s['t_ns'][k], s['x'][k], s['u'][k], index=k)
    again = short.make_identifier()
    again.resume_from(estimate_from_msg(estimate_msg(last, short.name)), u=s['u'][99])
    rest = again.run(s['t_ns'][100:], s['x'][100:], s['u'][100:], index=s['index'][100:])
    assert np.array_equal(rest.G, full.G[100:]) and np.array_equal(rest.y, full.y[100:])


def test_integrator_history_is_read_through_a_method():
    h = Hamming()
    assert h.history() == [] and RK4().history() is None
    y = np.array([1.0])
    for k in range(5):
        y = h.step(lambda t, yy: -yy, 0.1 * k, y, 0.1)
    hist = h.history()
    assert len(hist) == 4 and np.array_equal(hist[-1], y)
    hist[-1][0] = 99.0                               # a copy: the integrator is unchanged
    assert h.history()[-1][0] == y[0]


# ---------------------------------------------------------------------------- bags
def _bag(path, short, mutate=None, count=40):
    """A bag of the first ``count`` samples of ``short`` and their estimates."""
    from rclpy.serialization import serialize_message
    from ebf_identifier.io import topics
    from ebf_identifier.io.bag import BagWriter
    offer = [{'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
              'durability': 'volatile'}]
    core = short.make_identifier()
    with BagWriter(path, custom_data={'scenario_yaml': scenario_yaml(short)}) as w:
        w.add_topic(topics.SAMPLE, 'ebf_identifier_msgs/msg/PlantSample', offer)
        w.add_topic(topics.ESTIMATE, 'ebf_identifier_msgs/msg/IdentifierEstimate', offer)
        for s in PlantSimulation(short):
            if s.index >= count:
                break
            est = estimate_msg(core.update(s.t_ns, s.x, s.u, index=s.index), short.name)
            if mutate is not None:
                mutate(s.index, est)
            w.write(topics.SAMPLE, serialize_message(sample_msg(s, short.name)), s.t_ns, s.t_ns)
            w.write(topics.ESTIMATE, serialize_message(est), s.t_ns + 1, s.t_ns + 1)
    return path


def test_history_from_bag_is_the_offline_history(short, tmp_path):
    from ebf_identifier.ros.history import history_from_bag
    run = history_from_bag(_bag(tmp_path / 'bag', short))
    s = simulate_plant(short)
    offline = run_sampled(short, s)
    assert run.scenario_yaml == scenario_yaml(short)
    for spec in FIELDS:
        assert np.array_equal(getattr(run.history, spec.name), getattr(offline, spec.name)[:40],
                              equal_nan=spec.dtype is float), spec.name
    assert np.array_equal(run.x_abs, s['x_abs'][:40])
    assert set(run.results()) == set(KEYS)


def test_crafted_bag_is_refused_in_one_line_naming_the_field(short, tmp_path):
    from ebf_identifier.io.bag import BagError
    from ebf_identifier.ros.history import history_from_bag

    def shorten(index, est):
        if index == 17:
            est.gamma_gains = est.gamma_gains[:1]
    bag = _bag(tmp_path / 'bag', short, shorten)
    with pytest.raises(BagError, match=r'bag: estimate 17: gamma_gains has 1 values; '
                                       r'n = 2, m = 1 need 4$'):
        history_from_bag(bag)


def test_an_estimate_filled_into_a_used_message_is_the_fresh_message_byte_for_byte():
    """The identifier fills one message for every estimate: nothing of the one before stays,
    and the float64 arrays keep every bit (including -0.0 and a NaN's payload). Fields, not
    serialized bytes: Fast CDR leaves its alignment padding as the buffer had it."""
    from tests.integration.helpers import message_fields    # arrays as their bytes
    scenario = load_scenario('ebf_sinusoid')
    core = scenario.make_identifier()
    s = simulate_plant(scenario.with_parameters(**{'simulation.duration': 0.05}))
    ests = [core.update(s['t_ns'][k], s['x'][k], s['u'][k], index=k) for k in range(6)]
    G, e = ests[5].G.copy(), ests[5].e.copy()
    G[0, 0], e[1] = -0.0, np.frombuffer(np.uint64(0x7ff8dead00000001).tobytes())[0]
    ests[5] = odd = dataclasses.replace(ests[5], G=G, e=e)
    used = estimate_msg(ests[0], 'other frame')
    for est in ests[1:]:
        fresh = estimate_msg(est, 'frame')
        assert estimate_msg(est, 'frame', used) is used
        assert message_fields(used) == message_fields(fresh)
    assert np.frombuffer(used.g)[0].tobytes() == np.float64(-0.0).tobytes()
    assert np.frombuffer(used.e)[1].tobytes() == odd.e[1].tobytes()
