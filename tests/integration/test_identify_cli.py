"""``ebf_identifier identify`` as a user runs it: a foreign bag in, a bag, results and a report out."""

import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.io.results import load_results
from tests.foreign_bags import cart_data
from tests.foreign_bags import write_mcap_zstd
from tests.integration.helpers import REPO

pytestmark = pytest.mark.integration

MAPPING = REPO / 'examples' / 'cart_pendulum_mapping.yaml'
CONFIG = REPO / 'examples' / 'cart_pendulum_identifier.yaml'


def _identify(*args):
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', 'identify', *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_identify_writes_a_bag_results_and_a_report(tmp_path):
    bag = write_mcap_zstd(tmp_path / 'foreign', *cart_data(10.0), files=2)
    out = _identify(bag, '--map', MAPPING, '--config', CONFIG, '--out', tmp_path / 'out')
    assert out.returncode == 0, out.stderr
    assert 'from 2 file(s)' in out.stdout
    data, mapping_yaml, source = load_results(tmp_path / 'out' / 'results.npz')
    assert source == 'identify' and 'cart_pendulum' in mapping_yaml
    # the bag holds the samples and estimates as the live graph records them
    recorded = history_from_bag(tmp_path / 'out' / 'cart_pendulum')
    np.testing.assert_array_equal(recorded.history.x, data['x'])
    np.testing.assert_array_equal(recorded.history.G, data['G'])
    summary = (tmp_path / 'out' / 'report' / 'summary.md').read_text()
    assert 'Linear model: least squares on samples 0..' in summary


def test_a_bag_without_the_mapped_topic_is_one_line_exit_2(tmp_path):
    bag = write_mcap_zstd(tmp_path / 'foreign', *cart_data(2.0), topics=('/cart/joint_states',))
    out = _identify(bag, '--map', MAPPING, '--config', CONFIG, '--out', tmp_path / 'out')
    assert out.returncode == 2
    assert out.stderr.strip().count('\n') == 0 and 'no topic /cart/force' in out.stderr
