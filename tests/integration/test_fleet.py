"""A fleet of three on one machine: ``run --fleet 3`` (ebf_identifier.graph.fleet), one recorded run.

Three plant/identifier pairs run side by side in the namespaces /fleet/p1 .. /fleet/p3, each
its own variation of the scenario, and one recorder records them all. Each member's recorded
samples and estimates, read from the one bag by its namespace, equal the offline core's run
of that member's scenario file, field by field and bit for bit: a member that read another's
samples, or a recorder that mixed two members' topics, fails it (the members' trajectories
differ, which the test checks too). A second run, of two members without a recorder, checks
the same of the results the fleet's monitor collected.
"""

import numpy as np
import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.graph.fleet import format_fleet
from ebf_identifier.graph.fleet import member_scenario
from ebf_identifier.graph.fleet import MEMBER_TOPICS
from ebf_identifier.graph.fleet import run_fleet
from ebf_identifier.io.results import load_results
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.graph.harness import scenario_copy

pytestmark = pytest.mark.integration

N = 3
#: s of simulated time: 101 samples at the spring's dt; the claim holds sample by sample
DURATION = 2.0


@pytest.fixture(scope='module')
def scenario_path(tmp_path_factory):
    return scenario_copy(tmp_path_factory.mktemp('scenario'), 'spring_stiffness_input_step',
                         **{'simulation.duration': DURATION})


@pytest.fixture(scope='module')
def fleet(tmp_path_factory, module_domain, scenario_path):
    """One recorded fast-mode fleet run of three members (FleetResult)."""
    return run_fleet(scenario_path, N, mode='fast', out_root=tmp_path_factory.mktemp('runs'),
                     domain_id=module_domain, echo=lambda *a: None)


def test_every_members_recorded_estimates_equal_its_offline_core_run(fleet, scenario_path):
    base = load_scenario(scenario_path)
    assert fleet.ok, format_fleet(fleet)
    assert [m.namespace for m in fleet.members] == ['/fleet/p1', '/fleet/p2', '/fleet/p3']
    xs = []
    for k, member in enumerate(fleet.members, start=1):
        scenario = load_scenario(member.scenario_file)
        # the member's file is its variation of the scenario, nothing else
        assert scenario.parameters == member_scenario(base, k).parameters, member.name
        samples = simulate_plant(scenario)
        offline = run_sampled(scenario, samples)
        run = history_from_bag(fleet.bag, member.namespace)
        live = run.history
        total = scenario.samples_total
        assert np.array_equal(live.index, np.arange(total)), member.name
        assert np.array_equal(live.t_ns, offline.t_ns), member.name
        assert np.array_equal(live.x, offline.x) and np.array_equal(live.u, offline.u)
        assert np.array_equal(run.x_abs, samples['x_abs']), member.name
        for spec in FIELDS:
            a, b = getattr(live, spec.name), getattr(offline, spec.name)
            assert a.dtype == b.dtype and a.shape == b.shape, (member.name, spec.name)
            assert np.array_equal(a, b, equal_nan=spec.dtype is float), (member.name,
                                                                         spec.name)
        # the member's results file is that same history
        data, _, source = load_results(member.results)
        assert source == 'live'
        assert np.array_equal(data['G'], offline.G), member.name
        assert (member.published, member.estimates, member.missed) == (total, total, 0)
        xs.append(live.x)
    # the members differ: crossed topics could not pass the comparison above
    assert not np.array_equal(xs[0], xs[1]) and not np.array_equal(xs[1], xs[2])
    # p1 runs the scenario itself
    assert member_scenario(base, 1).parameters == base.parameters


def test_the_one_bag_holds_each_members_topics_and_the_summary_a_row_each(fleet):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    reader = BagReader(fleet.bag)
    names = {t.name for t in reader.topics()}
    want = {topics.in_namespace(t, f'/fleet/p{k}') for k in range(1, N + 1)
            for t in MEMBER_TOPICS}
    # every member's topics (the identifiability reports at 2 Hz of sample time: 5 each),
    # nothing of the root namespace's but /diagnostics
    assert names == want | {topics.DIAGNOSTICS}
    # the identifiers' diagnostics name their member
    statuses = {s.name for m in reader.messages([topics.DIAGNOSTICS])
                for s in deserialize_message(m.data, DiagnosticArray).status}
    for k in range(1, N + 1):
        assert f'fleet/p{k}/identifier: identifier' in statuses, statuses
    lines = format_fleet(fleet).splitlines()
    rows = [line for line in lines if line.startswith('  p')]
    assert [row.split()[:2] for row in rows] == [[f'p{k}', f'/fleet/p{k}']
                                                 for k in range(1, N + 1)]
    for row in rows:
        # samples, estimates, missed
        assert row.split()[4:7] == [str(fleet.members[0].samples_total)] * 2 + ['0'], row


def test_without_a_bag_each_members_results_are_the_monitors_and_equal_its_offline_run(
        tmp_path, domain, scenario_path):
    """No recorder: each member's results are what the fleet's monitor received (kept as
    bytes by index, deserialized when read), equal to the offline core's run of its
    member's scenario field by field: a monitor that keyed the bytes by a wrong index, lost
    some in its drains or mixed two members' topics fails it."""
    n = 2
    fleet = run_fleet(scenario_path, n, mode='fast', out_root=tmp_path, domain_id=domain,
                      record=False, echo=lambda *a: None)
    assert fleet.bag is None and fleet.ok, format_fleet(fleet)
    xs = []
    for member in fleet.members:
        scenario = load_scenario(member.scenario_file)
        samples = simulate_plant(scenario)
        offline = run_sampled(scenario, samples)
        data, _, source = load_results(member.results)
        assert source == 'live'
        total = scenario.samples_total
        assert np.array_equal(data['index'], np.arange(total)), member.name
        assert np.array_equal(data['x'], offline.x) and np.array_equal(data['u'], offline.u)
        assert np.array_equal(data['x_abs'], samples['x_abs']), member.name
        for spec in FIELDS:
            a, b = data[spec.name], np.asarray(getattr(offline, spec.name))
            assert a.dtype == b.dtype and a.shape == b.shape, (member.name, spec.name)
            assert np.array_equal(a, b, equal_nan=spec.dtype is float), (member.name,
                                                                         spec.name)
        assert (member.published, member.estimates, member.missed) == (total, total, 0)
        xs.append(data['x'])
    assert not np.array_equal(xs[0], xs[1])
    # every estimate's receive time, once: the throughput is the monitor's
    assert len(fleet.estimate_times) == n * total and fleet.throughput > 0
