"""Offline re-identification of a recorded bag (``ebf_identifier.offline.replay.reidentify``).

The bag comes from one real recorded run of ``spring_stiffness_step`` per module (a graph on
a domain of its own, so those tests are marked integration); the error cases run the command
line in a subprocess, as a user does.
"""

import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.results import load_results
from tests.integration.helpers import message_fields
from tests.integration.helpers import recorded_run

pytestmark = pytest.mark.integration


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, module_domain):
    """A real recorded run (RunResult)."""
    return recorded_run(tmp_path_factory.mktemp('runs'), module_domain)


def _estimates(bag) -> list:
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from rclpy.serialization import deserialize_message
    return [deserialize_message(m.data, IdentifierEstimate)
            for m in BagReader(bag).messages(topics=[topics.ESTIMATE])]


@pytest.mark.integration
def test_recorded_configuration_reproduces_the_recorded_estimates(recorded, tmp_path):
    from ebf_identifier.offline.replay import reidentify
    data, bag = reidentify(recorded.bag, out=tmp_path)
    assert bag.parent == tmp_path.resolve()
    live, again = _estimates(recorded.bag), _estimates(bag)
    assert len(again) == len(live) > 0
    for old, new in zip(live, again):   # every field, bit for bit
        assert message_fields(new) == message_fields(old), f'estimate {old.index} differs'
    # the returned arrays are what the live run's monitor collected, exactly (on a loaded
    # machine the monitor may miss a few estimates: compare the ones it has)
    monitor, _, _ = load_results(recorded.results)
    rows = np.searchsorted(data['index'], monitor['index'])
    assert np.array_equal(data['index'][rows], monitor['index'])
    for key in ('t', 'x', 'u', 'x_abs', 'G', 'H', 'y', 'e', 'lyapunov', 'gamma'):
        assert np.array_equal(data[key][rows], monitor[key], equal_nan=True), key
    assert data['rejected'] == {}
    # the new bag: the recorded samples as they were, the scenario it ran
    reader = BagReader(bag)
    assert [m.data for m in reader.messages(topics=[topics.SAMPLE])] == [
        m.data for m in BagReader(recorded.bag).messages(topics=[topics.SAMPLE])]
    assert reader.custom_data()['scenario_yaml'] == \
        BagReader(recorded.bag).custom_data()['scenario_yaml']


@pytest.mark.integration
def test_doubled_gains_give_other_finite_estimates(recorded, tmp_path):
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.offline.replay import reidentify
    params = load_scenario(recorded.run_dir / 'scenario.yaml').parameters
    doubled = {name: [2.0 * v for v in params[name]]
               for name in ('identifier.Gamma', 'identifier.Lambda')}
    data, bag = reidentify(recorded.bag, overrides=doubled, out=tmp_path)
    live, again = _estimates(recorded.bag), _estimates(bag)
    assert len(again) == len(live)
    assert np.array_equal(again[-1].gamma_gains, 2.0 * np.array(live[-1].gamma_gains))
    assert np.array_equal(again[-1].lambda_gains, 2.0 * np.array(live[-1].lambda_gains))
    g_live = np.array([e.g for e in live])
    g_again = np.array([e.g for e in again])
    assert np.all(np.isfinite(g_again)) and np.all(np.isfinite(data['e']))
    # g21 (the varying element) moves differently with twice the gain
    assert np.max(np.abs(g_again[:, 2] - g_live[:, 2])) > 1e-3
    assert 'identifier.Gamma' in BagReader(bag).custom_data()['replay_overrides']


@pytest.mark.integration
def test_never_overwrites_and_stays_inside_the_output_folder(recorded, tmp_path):
    from ebf_identifier.offline.replay import reidentify
    _, first = reidentify(recorded.bag, out=tmp_path, name='again')
    _, second = reidentify(recorded.bag, out=tmp_path, name='again')
    assert (first.name, second.name) == ('again', 'again-2')
    for name in ('../escaped', '/tmp/elsewhere', '.'):
        with pytest.raises(UserError, match='not inside the output folder'):
            reidentify(recorded.bag, out=tmp_path / 'out', name=name)


def test_importing_the_offline_module_does_not_import_rclpy():
    code = 'import sys, ebf_identifier.offline.replay; print("rclpy" in sys.modules)'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == 'False'


def _bag_without_samples(tmp_path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    path = tmp_path / 'chatter'
    with BagWriter(path) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String', [])
        writer.write('/chatter', serialize_message(String(data='hi')), 1, 1)
    return path


_NEEDS_RUN = pytest.mark.integration


@pytest.mark.parametrize('case', [
    'missing_bag', 'bag_without_samples',
    pytest.param('set_not_yaml', marks=_NEEDS_RUN),
    pytest.param('set_wrong_shape', marks=_NEEDS_RUN),
    pytest.param('set_without_value', marks=_NEEDS_RUN)])
def test_bad_inputs_give_one_line_errors(case, tmp_path, request):
    if case == 'missing_bag':
        argv, expected = [str(tmp_path / 'nope')], 'no such file or directory'
    elif case == 'bag_without_samples':
        argv, expected = [str(_bag_without_samples(tmp_path))], f'no {topics.SAMPLE}'
    else:
        bag = request.getfixturevalue('recorded').bag
        value, expected = {
            'set_not_yaml': ('identifier.Gamma=[0.0, ', 'is not YAML'),
            'set_wrong_shape': ('identifier.Gamma=[1.0, 2.0]', 'expected 4 values'),
            'set_without_value': ('identifier.Gamma', 'expected NAME=VALUE'),
        }[case]
        argv = [str(bag), '--set', value]
    proc = subprocess.run(
        [sys.executable, '-m', 'ebf_identifier', 'replay', *argv, '--offline',
         '--out', str(tmp_path / 'out')], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    assert lines[0].startswith('ebf_identifier replay: error: ') and expected in lines[0]
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())
