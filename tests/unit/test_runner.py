"""The one graph runner's plan (ebf_identifier.graph.runner), without a graph: which nodes it
waits for before the plants, the recorder's arguments, the members' names and arguments.

The runs themselves (``run``, ``run --fleet``, roles, signals) are the integration tests
test_graph, test_fleet, test_two_hosts and test_signals."""

import pytest

from ebf_identifier.core.errors import UserError
from ebf_identifier.graph import runner
from ebf_identifier.graph.runner import MemberPlan
from ebf_identifier.graph.runner import Plan
from ebf_identifier.io import topics
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.ros.discovery import Discovery


@pytest.fixture(scope='module')
def scenario():
    return load_scenario('spring_stiffness_step')


def plan(tmp_path, members, **kw):
    args = dict(label='run x', members=tuple(members), mode='fast', run_dir=tmp_path,
                bag=tmp_path / 'bag', domain_id=5, discovery=Discovery('localhost'),
                timeout=60.0)
    args.update(kw)
    return Plan(**args)


def one(scenario, tmp_path):
    return MemberPlan(name='', namespace='', scenario=scenario,
                      scenario_file=tmp_path / 's.yaml')


def fleet(scenario, tmp_path, n):
    return [MemberPlan(name=f'p{k}', namespace=f'/fleet/p{k}', scenario=scenario,
                       scenario_file=tmp_path / f'p{k}.yaml') for k in range(1, n + 1)]


def test_one_member_in_the_root_namespace_is_run(scenario, tmp_path):
    m = one(scenario, tmp_path)
    assert m.node('plant_simulator') == 'plant_simulator' and m.graph_namespace == '/'
    assert m.ros_args() == ['--ros-args', '--params-file', str(tmp_path / 's.yaml')]
    p = plan(tmp_path, [m])
    # its identifier and the recorder, in the root namespace
    assert runner._expected_nodes(p) == {('/', 'identifier'): 1, ('/', 'recorder'): 1}
    assert runner._expected_nodes(plan(tmp_path, [m], bag=None)) == {('/', 'identifier'): 1}
    # the recorder records the default topics, with the scenario file's parameters
    args = runner._recorder_args(p)
    assert args[:3] == m.ros_args() and f'output:={tmp_path / "bag"}' in args
    assert not (tmp_path / 'recorder.yaml').exists()


def test_a_fleet_is_n_members_in_their_namespaces_and_one_recorder(scenario, tmp_path):
    members = fleet(scenario, tmp_path, 3)
    assert members[1].node('identifier') == 'p2/identifier'
    assert members[1].ros_args()[:3] == ['--ros-args', '-r', '__ns:=/fleet/p2']
    p = plan(tmp_path, members, label='fleet of 3 x spring')
    assert runner._expected_nodes(p) == {('/fleet/p1', 'identifier'): 1,
                                         ('/fleet/p2', 'identifier'): 1,
                                         ('/fleet/p3', 'identifier'): 1, ('/', 'recorder'): 1}
    args = runner._recorder_args(p)
    listed = (tmp_path / 'recorder.yaml').read_text()
    assert args[:3] == ['--ros-args', '--params-file', str(tmp_path / 'recorder.yaml')]
    for k in (1, 2, 3):
        for t in runner.MEMBER_TOPICS:
            assert f'- {topics.in_namespace(t, f"/fleet/p{k}")}\n' in listed
    assert f'- {topics.DIAGNOSTICS}\n' in listed and f'- {topics.SAMPLE}\n' not in listed


def test_a_plant_role_waits_for_the_roles_of_the_other_hosts(scenario, tmp_path):
    p = plan(tmp_path, [one(scenario, tmp_path)], role='plant', bag=None,
             remote=('identifier', 'recorder', 'recorder'))
    # every remote node, and the monitor of every orchestrator (its own too)
    assert runner._expected_nodes(p) == {('/', 'identifier'): 1, ('/', 'recorder'): 2,
                                         ('/', 'orchestrator_monitor'): 4}


@pytest.mark.parametrize('change', [{'role': 'plant'}, {'foxglove': ('127.0.0.1', 8765)},
                                    {'root': True}], ids=['role', 'foxglove', 'root-namespace'])
def test_more_than_one_member_only_with_role_all_no_bridge_each_in_a_namespace(
        scenario, tmp_path, change):
    members = fleet(scenario, tmp_path, 2)
    if change.pop('root', False):
        members[0] = one(scenario, tmp_path)
    with pytest.raises(UserError, match='more than one member: only with role all'):
        plan(tmp_path, members, **change)


def test_a_plan_refuses_an_unknown_mode_or_role(scenario, tmp_path):
    with pytest.raises(UserError, match=r"mode: expected 'fast' or 'realtime', got 'slow'"):
        plan(tmp_path, [one(scenario, tmp_path)], mode='slow')
    with pytest.raises(UserError, match=r'--role: expected one of'):
        plan(tmp_path, [one(scenario, tmp_path)], role='observer')


def test_default_timeout_and_the_log_tail(tmp_path):
    assert runner.default_timeout('realtime', 100.0) == 360.0
    assert runner.default_timeout('fast', 100.0) == 600.0
    log = tmp_path / 'x.log'
    log.write_text('\n'.join(f'line {k}' for k in range(30)))
    assert runner.tail(log, 2) == '    line 28\n    line 29'
    assert runner.tail(tmp_path / 'none.log') == '(no log)'
