"""A live run's recorded estimates equal the offline sampled core, bit for bit.

One clock (integer-nanosecond stamps) and one record: the plant simulator, identifier and
recorder run as separate processes (the orchestrator, fast mode); the bag is read back by
:func:`~ebf_identifier.ros.history.history_from_bag` and compared, field by field and sample
by sample, with :func:`~ebf_identifier.core.simulate.run_sampled` of the same scenario.
"""

import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.core.identifiability import monitor_reports
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.results import load_results
from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import recorded_run
from ebf_identifier.graph.harness import scenario_copy

pytestmark = pytest.mark.integration

#: one period of eq. 48's sinusoid (20 s) is enough for the claim, which holds sample by sample
#: at any length; ``make run`` (tests/integration/test_make_run.py) runs the full 100 s
DURATION = 20.0


@pytest.fixture(scope='module')
def scenario_path(tmp_path_factory):
    return scenario_copy(tmp_path_factory.mktemp('scenario'), 'ebf_sinusoid',
                         **{'simulation.duration': DURATION})


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, module_domain, scenario_path):
    """A real recorded fast-mode run of the EBF/STOL sinusoid (RunResult)."""
    return recorded_run(tmp_path_factory.mktemp('runs'), module_domain, scenario_path)


def test_recorded_estimates_equal_the_offline_sampled_core(recorded, scenario_path):
    scenario = load_scenario(scenario_path)
    samples = simulate_plant(scenario)
    offline = run_sampled(scenario, samples)
    run = history_from_bag(recorded.bag)
    live = run.history
    total = scenario.samples_total
    assert np.array_equal(live.index, np.arange(total)), 'the bag lacks samples or estimates'
    assert np.array_equal(live.t_ns, offline.t_ns) and np.array_equal(live.t, offline.t)
    assert np.array_equal(live.x, offline.x) and np.array_equal(live.u, offline.u)
    assert np.array_equal(run.x_abs, samples['x_abs'])
    for spec in FIELDS:
        a, b = getattr(live, spec.name), getattr(offline, spec.name)
        assert a.dtype == b.dtype and a.shape == b.shape, spec.name
        assert np.array_equal(a, b, equal_nan=spec.dtype is float), spec.name
    # the run's results file is that same history
    data, _, source = load_results(recorded.results)
    assert source == 'live'
    for spec in FIELDS:
        assert np.array_equal(data[spec.name], getattr(offline, spec.name),
                              equal_nan=spec.dtype is float), spec.name


def test_recorded_identifiability_reports_equal_the_offline_monitor(recorded, scenario_path):
    from ebf_identifier_msgs.msg import Identifiability
    from rclpy.serialization import deserialize_message
    scenario = load_scenario(scenario_path)
    samples = simulate_plant(scenario)
    cfg = scenario.identifier
    want = {r.index: r for r in monitor_reports(cfg.monitor, cfg.varying(), samples['t_ns'],
                                                samples['x'], samples['u'], samples['index'])}
    got = [deserialize_message(m.data, Identifiability)
           for m in BagReader(recorded.bag).messages([topics.IDENTIFIABILITY])]
    # published at 2 Hz of sample time from the start, recorded from (at the latest) the
    # first second on without a gap, up to the last report
    indices = [int(g.index) for g in got]
    assert indices and indices[0] <= 100
    assert indices == sorted(i for i in want if i >= indices[0])
    for g in got:
        w = want[int(g.index)]
        assert g.verdict == w.verdict and list(g.elements) == list(w.elements)
        assert np.array_equal(np.array(g.excitation), w.excitation)
        assert list(g.status) == [int(v) for v in w.status]


def test_run_with_a_relative_output_folder_records_its_bag_there(tmp_path, domain):
    """``make run`` passes ``--out runs``: a path relative to the working directory. The
    recorder must write the bag into that run folder (it resolves its output against
    output_root), and the run must read it back."""
    path = scenario_copy(tmp_path, 'spring_stiffness_step', **{'simulation.duration': 2.0})
    work = tmp_path / 'work'
    work.mkdir()
    proc = subprocess.run([sys.executable, '-m', 'ebf_identifier', 'run', str(path), '--out',
                           'runs', '--domain-id', str(domain), '--no-report'],
                          cwd=work, env=node_env(domain), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    bags = list((work / 'runs').glob('*/spring_stiffness_step/metadata.yaml'))
    assert len(bags) == 1, sorted(str(p) for p in (work / 'runs').rglob('*'))
    total = load_scenario(path).samples_total
    assert history_from_bag(bags[0].parent).history.index.size == total
