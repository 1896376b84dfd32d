"""``ebf_identifier ros ...`` against a live graph, beside what rclpy's own API reports.

One identifier process (the spring scenario, /diagnostics every 0.05 s) on the module's
private domain; this process's node publishes samples when a test needs estimates. Each
command runs as its own process (``python -m ebf_identifier ros ...``), as a user runs it.
"""

import math
import re
import subprocess
import sys

import pytest
import yaml

from ebf_identifier.ros.ros2run import get_executable_path
from ebf_identifier.graph.harness import node_env
from ebf_identifier.graph.harness import Processes
from ebf_identifier.graph.harness import RclpyGraph
from tests.integration.helpers import REPO

pytestmark = pytest.mark.integration

SCENARIO = REPO / 'config' / 'spring_stiffness_step.yaml'
DT_NS = 20_000_000                                   # simulation.dt = 0.02 s
#: the nodes of the module's graph besides a command's own
NODES = ['/identifier', '/ros_commands_test']


@pytest.fixture(scope='module')
def live(module_domain, tmp_path_factory):
    """(graph, processes, domain): an identifier process and this process's node."""
    procs = Processes(tmp_path_factory.mktemp('ros_commands'), node_env(module_domain))
    procs.start('identifier', [str(get_executable_path('ebf_identifier', 'identifier')),
                               '--ros-args', '--params-file', str(SCENARIO),
                               '-p', 'diagnostics_period:=0.05'])
    graph = RclpyGraph(module_domain, 'ros_commands_test')
    try:
        # the graph is known here before a command asks: the identifier's endpoints are in
        assert graph.spin_until(lambda: dict(graph.node.get_topic_names_and_types()).get(
            '/ebf/identifier/estimate') and graph.node.count_publishers('/diagnostics'),
            120.0), procs.log('identifier')
        yield graph, procs, module_domain
    finally:
        graph.close()
        procs.close()


def ros(live, *args, timeout=60.0, env_domain=None) -> subprocess.CompletedProcess:
    """Run ``python -m ebf_identifier ros ARGS`` with ROS_DOMAIN_ID the module's domain (or
    ``env_domain``), spinning this process's node meanwhile."""
    graph, _, domain = live
    p = subprocess.Popen([sys.executable, '-m', 'ebf_identifier', 'ros', *args],
                         env=node_env(domain if env_domain is None else env_domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    # this process's node keeps answering discovery (and publishing) while it runs
    assert graph.spin_until(lambda: p.poll() is not None, timeout), f'ros {args} hangs'
    out, err = p.communicate()
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def listing(live, *args, shows=(), **kw) -> subprocess.CompletedProcess:
    """A listing command, run again (at most 20 times) until its output names ``shows``.

    Without a daemon each command discovers the graph anew in its ``--spin-time``; on a
    loaded machine a participant's first announcements can go unanswered for a few seconds
    (the case ros2cli's daemon exists for). A test compares a listing only once the command
    has discovered the nodes this module started.
    """
    for _ in range(20):
        result = ros(live, *args, **kw)
        assert result.returncode == 0, result.stderr
        if all(name in result.stdout for name in shows):
            break
    return result


def _visible(names_and_types):
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    return {(n, tuple(t)) for n, t in names_and_types if not topic_or_service_is_hidden(n)}


def test_topic_list_shows_what_the_graph_api_reports(live):
    graph = live[0]
    result = listing(live, 'topic', 'list', '-t', '--spin-time', '2',
                     shows=['/ebf/identifier/estimate'])
    listed = set()
    for line in result.stdout.splitlines():
        name, types = line.split(' [', 1)
        listed.add((name, tuple(types.rstrip(']').split(', '))))
    assert listed == _visible(graph.node.get_topic_names_and_types())
    assert ('/ebf/identifier/estimate', ('ebf_identifier_msgs/msg/IdentifierEstimate',)) in listed
    plain = listing(live, 'topic', 'list', '--spin-time', '2',
                    shows=['/ebf/identifier/estimate']).stdout.splitlines()
    assert plain == sorted(name for name, _ in listed)


def test_node_list_shows_what_the_graph_api_reports(live):
    graph = live[0]
    result = listing(live, 'node', 'list', '--spin-time', '2', shows=NODES)
    expected = sorted(ns.rstrip('/') + '/' + name
                      for name, ns in graph.node.get_node_names_and_namespaces()
                      if not name.startswith('_'))
    assert result.stdout.splitlines() == expected
    assert '/identifier' in expected and '/ros_commands_test' in expected
    # --domain-id wins over ROS_DOMAIN_ID (domain 0 is no test's)
    chosen = listing(live, 'node', 'list', '--spin-time', '2', '--domain-id', str(live[2]),
                     env_domain=0, shows=NODES)
    assert chosen.stdout.splitlines() == expected, chosen.stderr


def _messages(text: str) -> list:
    return [yaml.safe_load(part) for part in text.split('---\n') if part.strip()]


def test_echo_once_prints_one_message_as_yaml(live):
    result = ros(live, 'topic', 'echo', '/diagnostics', '--once')
    assert result.returncode == 0, result.stderr
    assert result.stdout.endswith('---\n')
    (msg,) = _messages(result.stdout)
    assert list(msg) == ['header', 'status']          # the fields in .msg order
    (status,) = msg['status']
    assert status['name'] == 'identifier: identifier'
    assert status['hardware_id'] == 'spring_stiffness_step'
    keys = [kv['key'] for kv in status['values']]
    assert 'gains_revision' in keys and 'samples_in' in keys
    field = ros(live, 'topic', 'echo', '/diagnostics', '--once', '--field', 'header.stamp')
    (stamp,) = _messages(field.stdout)
    assert list(stamp) == ['sec', 'nanosec'] and stamp['sec'] > 0


def test_echo_of_a_missing_field_or_topic_is_one_line(live):
    bad = ros(live, 'topic', 'echo', '/diagnostics', '--once', '--field', 'header.nope')
    assert bad.returncode == 2 and bad.stderr.count('\n') == 1, bad.stderr
    assert "no field 'nope'" in bad.stderr
    missing = ros(live, 'topic', 'echo', '/no/such/topic', '--wait', '1')
    assert missing.returncode == 2, missing.stderr
    assert missing.stderr == ('ebf_identifier ros: error: topic /no/such/topic not found (no '
                              'publisher or subscriber of it appeared in 1 s)\n')


def test_hz_prints_consistent_rate_lines_and_stops_after_count(live):
    result = ros(live, 'topic', 'hz', '/diagnostics', '--count', '2', '--window', '5')
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 4, result.stdout
    for rate_line, stats_line in (lines[0:2], lines[2:4]):
        rate = float(re.fullmatch(r'average rate: (\d+\.\d{3})', rate_line).group(1))
        low, high, std, window = re.fullmatch(
            r'\tmin: (\d+\.\d{3})s max: (\d+\.\d{3})s std dev: (\d+\.\d{5})s window: (\d+)',
            stats_line).groups()
        low, high, std = float(low), float(high), float(std)
        # the mean interval lies between the shortest and the longest (printed to 1 ms)
        assert 1 / (high + 1e-3) <= rate <= 1 / max(low - 1e-3, 1e-4)
        assert 0 <= std <= high - low + 1e-3 and int(window) == 5


def _parameters_call(graph, service, request):
    from rcl_interfaces import srv
    client = graph.node.create_client(getattr(srv, service), f'/identifier/{_snake(service)}')
    assert graph.spin_until(client.service_is_ready, 120.0)
    future = client.call_async(request)
    assert graph.spin_until(future.done, 120.0)
    graph.node.destroy_client(client)
    return future.result()


def _snake(name: str) -> str:
    return ''.join('_' + c.lower() if c.isupper() else c for c in name).lstrip('_')


def test_param_list_and_get_show_what_the_services_answer(live):
    from rcl_interfaces.srv import GetParameters
    from rcl_interfaces.srv import ListParameters
    from rclpy.parameter import parameter_value_to_python
    graph = live[0]
    listed = ros(live, 'param', 'list', '/identifier')
    assert listed.returncode == 0, listed.stderr
    names = _parameters_call(graph, 'ListParameters', ListParameters.Request()).result.names
    assert listed.stdout.splitlines() == [f'  {n}' for n in sorted(names)]
    for name, label in (('identifier.Gamma', 'Double values are:'),
                        ('scenario.name', 'String value is:'),
                        ('diagnostics_period', 'Double value is:')):
        got = ros(live, 'param', 'get', '/identifier', name)
        assert got.returncode == 0, got.stderr
        value = parameter_value_to_python(_parameters_call(
            graph, 'GetParameters', GetParameters.Request(names=[name])).values[0])
        assert got.stdout == f'{label} {value}\n'
    typed = ros(live, 'param', 'list', 'identifier', '--param-type').stdout
    assert '  identifier.Gamma (type: double array)\n' in typed
    # without a node: every node's, under its name
    everything = listing(live, 'param', 'list', '--spin-time', '2',
                         shows=[f'{n}:\n' for n in NODES]).stdout
    assert '/identifier:\n' + listed.stdout in everything and '/ros_commands_test:\n' in everything


def test_param_get_of_a_missing_node_is_one_line(live):
    result = ros(live, 'param', 'get', '/nobody', 'x', '--timeout', '1')
    assert result.returncode == 2
    assert result.stderr == 'ebf_identifier ros: error: node /nobody not found (waited 1 s)\n'


def _sample(k: int):
    from builtin_interfaces.msg import Time
    from ebf_identifier_msgs.msg import PlantSample
    t_ns = k * DT_NS
    x = [0.3 * math.sin(2e-9 * t_ns), 0.6 * math.cos(2e-9 * t_ns)]
    msg = PlantSample(index=k, x=x, u=[0.4], x_abs=x, u_abs=[0.4])
    msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    msg.header.frame_id = 'test'
    return msg


@pytest.mark.parametrize('value, reason', [
    ('[0.0, 0.0, -100.0, 100.0]', 'identifier.Gamma'),
    ('[0, 0, 50, 100]', 'INTEGER_ARRAY'),        # ros2cli's YAML: integers, not doubles
], ids=['negative-gain', 'integer-array'])
def test_param_set_is_refused_with_the_nodes_reason(live, value, reason):
    result = ros(live, 'param', 'set', '/identifier', 'identifier.Gamma', value)
    assert result.returncode == 1 and result.stdout == ''
    assert result.stderr.startswith('Setting parameter failed: ') and reason in result.stderr
    got = ros(live, 'param', 'get', '/identifier', 'identifier.Gamma')
    assert got.stdout == 'Double values are: [0.0, 0.0, 100.0, 100.0]\n'


def test_param_set_is_accepted_and_the_estimates_carry_the_new_revision(live):
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.io import topics
    from ebf_identifier.nodes import qos
    graph = live[0]
    estimates = []
    sub = graph.node.create_subscription(IdentifierEstimate, topics.ESTIMATE, estimates.append,
                                         qos.STREAM)
    pub = graph.node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    assert graph.spin_until(lambda: pub.get_subscription_count() and sub.get_publisher_count(),
                            120.0)
    pub.publish(_sample(0))
    assert graph.spin_until(lambda: len(estimates) == 1, 120.0)
    result = ros(live, 'param', 'set', '/identifier', 'identifier.Gamma',
                 '[0.0, 0.0, 50.0, 100.0]')
    assert (result.returncode, result.stdout) == (0, 'Set parameter successful\n'), \
        result.stderr
    pub.publish(_sample(1))
    assert graph.spin_until(lambda: len(estimates) == 2, 120.0)
    assert [e.gains_revision for e in estimates] == [0, 1]
    # vary: [g21], so only g21's gain is in force
    assert list(estimates[1].gamma_gains) == [0.0, 0.0, 50.0, 0.0]
    got = ros(live, 'param', 'get', '/identifier', 'identifier.Gamma', '--hide-type')
    assert got.stdout == '[0.0, 0.0, 50.0, 100.0]\n'
