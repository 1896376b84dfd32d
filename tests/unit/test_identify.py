"""identify on foreign bags (ebf_identifier.offline.identify, bag.foreign), ROS-free.

The bags are written by independent writers (tests/foreign_bags.py: rosbags, mcap +
mcap_ros2) with standard types only; the values are compared with the values written.
"""

import numpy as np
import pytest
from mcap.writer import CompressionType

from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.io.bag.foreign import ForeignBag
from ebf_identifier.io.bag.foreign import schema_fields
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.identifier_file import fit_model
from ebf_identifier.core.identifier_file import identifier_config
from ebf_identifier.core.identifier_file import identifier_file
from ebf_identifier.offline.identify import linear_model_errors
from ebf_identifier.core.identifier_file import Model
from ebf_identifier.offline.identify import run_identifier
from ebf_identifier.offline.identify import samples_from_bag
from ebf_identifier.offline.identify import summary_lines
from ebf_identifier.ros.mapping_file import load_mapping
from ebf_identifier.io.scenario_file import parse_parameter_file
from tests.foreign_bags import cart_data
from tests.foreign_bags import JOINTS
from tests.foreign_bags import write_mcap_zstd
from tests.foreign_bags import write_rosbags
from tests.integration.helpers import REPO

MAPPING = REPO / 'examples' / 'cart_pendulum_mapping.yaml'
CONFIG = REPO / 'examples' / 'cart_pendulum_identifier.yaml'


@pytest.fixture(scope='module')
def data():
    return cart_data(20.0)


def _xu(samples):
    return np.array([s[3] for s in samples]), np.array([s[4] for s in samples])


def test_samples_are_the_values_written(tmp_path, data):
    t_ns, X, U = data
    samples, adapter = samples_from_bag(ForeignBag(write_rosbags(tmp_path / 'b', *data)),
                                        load_mapping(MAPPING))
    x, u = _xu(samples)
    # grid origin: the first grid time after both first stamps (force 1 ms late): sample i
    # is at the states' stamp i + 1; the force (latest, receive time) is the one sent
    # 9 ms before it
    assert adapter.header_topics == {JOINTS}
    np.testing.assert_array_equal(x, X[1:len(x) + 1])
    np.testing.assert_array_equal(u[:, 0], U[:len(u)])
    assert len(x) == len(X) - 1 and not adapter.missed


@pytest.mark.parametrize('files, compression', [
    (1, CompressionType.ZSTD), (3, CompressionType.ZSTD), (2, CompressionType.NONE)],
    ids=['zstd', 'zstd_three_files', 'uncompressed_two_files'])
def test_zstd_and_split_bags_give_the_same_samples(tmp_path, data, files, compression):
    mapping = load_mapping(MAPPING)
    ref, _ = samples_from_bag(ForeignBag(write_rosbags(tmp_path / 'a', *data)), mapping)
    bag = ForeignBag(write_mcap_zstd(tmp_path / 'z', *data, files=files,
                                     compression=compression))
    assert len(bag.files) == files
    got, _ = samples_from_bag(bag, mapping)
    for a, b in zip(_xu(ref), _xu(got)):
        np.testing.assert_array_equal(a, b)


def test_dropped_messages_make_stale_grid_times(tmp_path, data):
    skip = set(range(100, 130))                   # 0.3 s of messages lost, staleness 0.1 s
    bag = ForeignBag(write_rosbags(tmp_path / 'b', *data, skip=skip))
    samples, adapter = samples_from_bag(bag, load_mapping(MAPPING))
    missed = sum(adapter.missed.values())
    assert all(r.startswith('stale: ') for r in adapter.missed)
    assert any('p, theta, v, omega' in r for r in adapter.missed)
    # linear states: the 30 grid times without a value either side within 0.1 s; the force
    # (latest, 1 ms late) one more, the grid time of the first states after the gap
    assert missed == 31 and len(samples) + missed == len(data[0]) - 1


def test_a_bag_without_a_mapped_topic_is_one_line(tmp_path, data):
    bag = ForeignBag(write_mcap_zstd(tmp_path / 'z', *data, topics=(JOINTS,)))
    with pytest.raises(BagError, match=r"no topic /cart/force \(mapping.signal.F.topic\); "
                                       r"its topics: /cart/joint_states$"):
        samples_from_bag(bag, load_mapping(MAPPING))


def test_a_field_the_bags_type_lacks_is_one_line_listing_its_fields(tmp_path, data):
    flat = parse_parameter_file(MAPPING)
    flat['mapping.signal.v.field'] = 'velocities[0]'
    from ebf_identifier.core.mapping import mapping_from_parameters
    with pytest.raises(ConfigError, match=r"schemas: mapping.signal.v.field: field path "
                                          r"'velocities\[0\]': sensor_msgs/msg/JointState has "
                                          r"no field 'velocities'; its fields: header, name, "
                                          r"position, velocity, effort$"):
        samples_from_bag(ForeignBag(write_rosbags(tmp_path / 'b', *data)),
                         mapping_from_parameters(flat))


def test_a_bag_that_is_not_one():
    with pytest.raises(BagError, match='no such bag'):
        ForeignBag(REPO / 'no_such_bag')


def test_schema_fields_in_rosidl_spelling():
    text = ('std_msgs/Header header\nfloat64[] position\nint32[3] idx\nint8 A=1\n'
            'Point p  # a point\nstring<=5 s\n====\nMSG: std_msgs/Header\n'
            'builtin_interfaces/Time stamp\nstring frame_id\n')
    fields = schema_fields('pkg/msg/T', text)
    assert fields['pkg/msg/T'] == {'header': 'std_msgs/Header', 'position': 'sequence<double>',
                                   'idx': 'int32[3]', 'p': 'pkg/Point', 's': 'string'}
    assert fields['std_msgs/msg/Header'] == {'stamp': 'builtin_interfaces/Time',
                                             'frame_id': 'string'}


def test_identified_from_a_bag_the_running_error_is_below_the_fitted_linear_models(
        tmp_path, data):
    mapping = load_mapping(MAPPING)
    samples, adapter = samples_from_bag(ForeignBag(write_rosbags(tmp_path / 'b', *data)),
                                        mapping)
    x, u = _xu(samples)
    model = fit_model(x, u, mapping.dt, 0.5)
    assert model.fitted and 'least squares on samples 0..' in model.description
    config = identifier_config(parse_parameter_file(CONFIG), 4, 1, mapping.dt, model)
    history, accepted, rejected = run_identifier(samples, config, model)
    assert not rejected and len(accepted) == len(samples)
    half = len(x) // 2
    rms = np.sqrt(np.mean(history.e[half:] ** 2, axis=0))
    rms_lin = np.sqrt(np.mean(history.e_linear[half:] ** 2, axis=0))
    assert (rms < rms_lin).all()
    text = '\n'.join(summary_lines(mapping, history, model, 1.0, 0.5, {}))
    assert 'Linear model: least squares on samples' in text and '| theta | rad |' in text
    assert 'A (the linear model):' in text and '      H0: [' in text
    # the report of a bag runs the model beside its samples as the run did (gains 0, rk4):
    # the e_linear this run recorded, every bit; another model differs
    assert linear_model_errors(model, history).tobytes() == history.e_linear.tobytes()
    other = Model(model.A * 1.1, model.B, True, 'another')
    assert not np.array_equal(linear_model_errors(other, history), history.e_linear)


def test_nothing_to_fit_leaves_the_comparison_out_and_says_why():
    x = np.zeros((100, 2))
    model = fit_model(x, np.zeros((100, 1)), 0.01, 0.5)
    assert not model.fitted and 'rank 0 < n + m = 3' in model.description
    assert 'the comparison with a linear model is left out' in model.description
    with pytest.raises(ConfigError, match=r'^identifier.G0: empty, and there is no fitted'):
        identifier_config(parse_parameter_file(CONFIG), 4, 1, 0.01, fit_model(
            np.zeros((100, 4)), np.zeros((100, 1)), 0.01, 0.5))


LIVE = REPO / 'examples' / 'cart_pendulum_identifier_live.yaml'


def test_an_identifier_file_alone_gives_n_m_and_the_initial_model():
    setup = identifier_file(parse_parameter_file(LIVE))
    config = setup.identifier
    assert (config.n, config.m, config.dt, setup.dt) == (4, 1, None, None)
    # the linear model of the live estimates is the initial one: nothing else is known
    np.testing.assert_array_equal(setup.A, config.G0)
    assert setup.A[0, 2] == setup.A[1, 3] == 1.0 and not setup.A[2:].any()
    changed = setup.with_parameters(**{'identifier.Gamma': [1.0] * 16})
    assert changed.identifier.Gamma.max() == 1.0 and changed.name == setup.name


@pytest.mark.parametrize('change, message', [
    ({'identifier.G0': []}, r'^identifier.G0: empty: without a scenario there is no linear '
                            r'model to start from; give the initial G \(16 values'),
    ({'identifier.H0': []}, r'^identifier.H0: empty: .* \(4 values row-major, n = 4, m = 1\)'),
    ({'identifier.C': [-1.0] * 15}, r'^identifier.C: expected n\*n values .*, got 15$'),
    ({'identifier.Lambda': [0.0] * 6}, r'^identifier.Lambda: expected n\*m values \(n = 4 '),
    ({'identifier.H0': [0.0] * 8}, r'^identifier.H0: expected 4 values'),
    ({'identifier.Gama': [1.0]}, r"unknown parameter\(s\) \['identifier.Gama'\]"),
], ids=['no_G0', 'no_H0', 'C_not_square', 'Lambda_not_n_m', 'H0_length', 'unknown'])
def test_an_identifier_file_that_lacks_something_is_one_line(change, message):
    flat = {**parse_parameter_file(LIVE), **change}
    with pytest.raises(ConfigError, match=message) as info:
        identifier_file(flat)
    assert '\n' not in str(info.value)



def _free_run_window_by_window(history, dt, steps, start):
    """The free-run score as it was defined: free_run_error of each whole window in turn."""
    from ebf_identifier.core.fit import free_run_error
    from ebf_identifier.core.fit import whole_window
    X, U = history.x, history.u
    sq, count = np.zeros(X.shape[1]), 0
    for k0 in range(start, len(X) - steps, steps):
        if not whole_window(history.index, k0, steps):
            continue
        e = free_run_error(history.G[k0], history.H[k0], X[k0:k0 + steps + 1],
                           U[k0:k0 + steps + 1], 0.02, steps)
        sq += e ** 2 * steps
        count += steps
    return np.sqrt(sq / count) if count else np.full(X.shape[1], np.nan)


@pytest.mark.parametrize('n, m', [(2, 1), (4, 3)])
def test_the_stacked_free_run_is_the_window_by_window_one_bit_for_bit(n, m):
    """All windows at once give free_run_error's windows exactly: with a gap inside a window
    (left out), a window whose model blows up (inf), or none that fits (NaN)."""
    from types import SimpleNamespace
    from ebf_identifier.offline.identify import free_run_tracked
    rng = np.random.default_rng(n)
    N, steps = 403, 25
    t = np.arange(N) * 0.02
    X = np.sin(np.outer(t, rng.uniform(0.5, 3.0, n)) + rng.uniform(0, 6, n))
    U = np.cos(np.outer(t, rng.uniform(0.5, 3.0, m)))
    G = rng.normal(size=(N, n, n)) - 2.0 * np.eye(n)
    H = rng.normal(size=(N, n, m))
    index = np.arange(N)
    index[130:] += 3                                   # a gap inside the window from 125
    hist = SimpleNamespace(x=X, u=U, G=G, H=H, index=index)
    for start in (0, 7):
        got = free_run_tracked(hist, 0.02, steps, start)
        assert np.array_equal(got, _free_run_window_by_window(hist, 0.02, steps, start))
        assert np.isfinite(got).all() and got.min() > 0
    wild = SimpleNamespace(x=X, u=U, G=G.copy(), H=H, index=index)
    wild.G[200] = 1e4 * np.eye(n)
    assert np.array_equal(free_run_tracked(wild, 0.02, steps, 0),
                          np.full(n, np.inf))
    with np.errstate(over='ignore', invalid='ignore'):
        assert np.array_equal(_free_run_window_by_window(wild, 0.02, steps, 0),
                              np.full(n, np.inf))
    assert np.isnan(free_run_tracked(hist, 0.02, steps, N - 10)).all()
