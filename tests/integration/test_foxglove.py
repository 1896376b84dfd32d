"""The foxglove_bridge node against a real WebSocket client on a running, recorded graph.

One realtime run of the spring (recorder, identifier, foxglove_bridge, plant_simulator as
processes, a private domain and a private port) is watched by a client speaking
the Foxglove WebSocket protocol (``foxglove.sdk.v1``, the new name of
``foxglove.websocket.v1``; :mod:`tests.integration.foxglove_client`): it takes the advertised
channels, subscribes, changes a gain and tries a bad one. The run is then stopped and its bag
read. Messages are decoded with the advertised schema only (``mcap_ros2``'s dynamic decoder,
not the project's classes) and compared with the recorded estimates by index.
"""

import contextlib
import json

from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic
import numpy as np
import psutil
import pytest

from ebf_identifier.io import topics
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.io.bag.schema import message_definition
from ebf_identifier.nodes.foxglove_bridge import CHANNELS
from ebf_identifier.nodes.foxglove_bridge import REFERENCE_TOPIC
from ebf_identifier.ros.ros2run import get_executable_path
from tests.integration.foxglove_client import FoxgloveClient
from tests.integration.foxglove_client import free_port
from ebf_identifier.graph.harness import node_env
from ebf_identifier.graph.harness import Processes
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy
from ebf_identifier.graph.harness import wait_until

pytestmark = pytest.mark.integration

#: vary: [g21], Gamma = [0, 0, 100, 100]: the gain in force for g21 is Gamma[1][0].
GOOD_GAMMA = [0.0, 0.0, 40.0, 100.0]
BAD_GAMMA = [0.0, 0.0, -1.0, 100.0]


def _exe(name):
    return str(get_executable_path('ebf_identifier', name))


def _decoder(channel):
    """A decoder from the advertised schema alone."""
    return generate_dynamic(channel['schemaName'], channel['schema'])[channel['schemaName']]


@pytest.fixture(scope='module')
def watched(tmp_path_factory, module_domain):
    """Run, watch over the WebSocket, stop; everything the tests look at."""
    tmp = tmp_path_factory.mktemp('foxglove')
    # long enough never to end by itself: the test stops it when it has seen enough
    scenario = scenario_copy(tmp, 'spring_stiffness_step', **{'simulation.duration': 600.0})
    params = ['--ros-args', '--params-file', str(scenario)]
    port = free_port()
    procs = Processes(tmp, node_env(module_domain))
    out = {'tmp': tmp, 'procs': procs}
    stack = contextlib.ExitStack()
    try:
        procs.start('recorder', [_exe('recorder'), *params, '-p', f'output:={tmp / "bag"}'])
        procs.start('identifier', [_exe('identifier'), *params])
        procs.start('foxglove_bridge', [_exe('foxglove_bridge'), *params, '-p', f'port:={port}'])
        procs.start('plant_simulator', [
            _exe('plant_simulator'), *params, '-p', 'mode:=realtime',
            '-p', 'wait_for_sample_subscribers:=3', '-p', 'wait_for_estimate_subscribers:=2'])
        assert wait_until(lambda: 'Foxglove WebSocket server on' in procs.log(
            'foxglove_bridge'), 60.0), procs.log('foxglove_bridge')
        bridge = psutil.Process(procs.procs['foxglove_bridge'].pid)
        out['listening'] = [c.laddr for c in bridge.net_connections(kind='tcp')
                            if c.status == psutil.CONN_LISTEN]
        out['port'] = port
        client = stack.enter_context(FoxgloveClient(f'ws://127.0.0.1:{port}'))
        wanted = set(CHANNELS) | {REFERENCE_TOPIC}
        assert client.wait_for(lambda: wanted <= {c['topic'] for c in client.channels.values()},
                               30.0), client.channels
        out['channels'] = {c['topic']: c for c in client.channels.values()}
        out['server_info'] = client.server_info
        out['subprotocol'] = client.subprotocol
        client.subscribe(topics.ESTIMATE, topics.DESCRIPTION, REFERENCE_TOPIC)
        assert client.wait_for(lambda: len(client.received(topics.ESTIMATE)) >= 50, 60.0), (
            procs.log('plant_simulator'))
        out['get'] = client.get_parameters()
        out['set_good'] = client.set_parameters({'identifier.Gamma': GOOD_GAMMA})
        decode = _decoder(out['channels'][topics.ESTIMATE])

        def revisions():
            return [decode(data).gains_revision for _, data in client.received(topics.ESTIMATE)]

        assert client.wait_for(lambda: 1 in revisions(), 30.0), procs.log('identifier')
        out['set_bad'] = client.set_parameters({'identifier.Gamma': BAD_GAMMA})
        assert client.wait_for(lambda: any(s['level'] == 2 for s in client.statuses), 10.0)
        seen = len(client.received(topics.ESTIMATE))
        assert client.wait_for(lambda: len(client.received(topics.ESTIMATE)) >= seen + 25, 30.0)
        out['get_after'] = client.get_parameters(['identifier.Gamma'])
        out['statuses'] = list(client.statuses)
        out['received'] = {t: client.received(t) for t in (topics.ESTIMATE, topics.DESCRIPTION,
                                                           REFERENCE_TOPIC)}
        # in this order: no new sample, the last estimate, then the bag is closed
        for name in ('plant_simulator', 'identifier', 'recorder'):
            procs.stop(name)
        out['bridge_log'] = procs.log('foxglove_bridge')
        out['bridge_code'] = procs.stop('foxglove_bridge')
        yield out
    finally:
        stack.close()
        procs.close()


def test_binds_to_localhost_and_says_so(watched):
    assert 'this machine only (host:=0.0.0.0 serves every network)' in watched['bridge_log']
    assert [(a.ip, a.port) for a in watched['listening']] == [('127.0.0.1', watched['port'])]
    assert watched['bridge_code'] == 0 and 'Traceback' not in watched['bridge_log']
    assert 'parameters' in watched['server_info']['capabilities']
    assert watched['subprotocol'] == 'foxglove.sdk.v1'


@pytest.mark.parametrize('topic', sorted(CHANNELS))
def test_each_topic_is_advertised_with_its_ros2_schema_as_in_the_bag(watched, topic):
    channel = watched['channels'][topic]
    type_name = CHANNELS[topic][0]
    assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == (
        'cdr', 'ros2msg', type_name)
    assert channel['schema'] == message_definition(type_name)[1]
    # the recorder's bag (rosbag2's layout) holds the same schema text for the topic
    bag = next((watched['tmp'] / 'bag').glob('*.mcap'))
    with open(bag, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    recorded = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    if topic in recorded:
        assert recorded[topic].name == type_name
        assert recorded[topic].data.decode() == channel['schema']


def test_estimates_decode_with_the_schema_to_the_recorded_values(watched):
    decode = _decoder(watched['channels'][topics.ESTIMATE])
    live = {}
    for _, data in watched['received'][topics.ESTIMATE]:
        msg = decode(data)
        live[msg.index] = msg
    recorded = history_from_bag(watched['tmp'] / 'bag').history
    row = {int(i): k for k, i in enumerate(recorded.index)}
    assert len(live) >= 75 and set(live) <= set(row)
    for index, msg in live.items():
        k = row[index]
        n, m = msg.n, msg.m
        assert np.array_equal(np.reshape(msg.g, (n, n)), recorded.G[k]), index
        assert np.array_equal(np.reshape(msg.h, (n, m)), recorded.H[k]), index
        assert np.array_equal(msg.e, recorded.e[k]) and np.array_equal(
            msg.e_linear, recorded.e_linear[k]), index
        assert msg.gains_revision == recorded.gains_revision[k], index


def test_a_gain_set_from_the_client_changes_the_estimates(watched):
    assert watched['get']['identifier.Gamma'] == [0.0, 0.0, 100.0, 100.0]
    assert {'identifier.C', 'identifier.P', 'identifier.Lambda', 'identifier.vary'} <= set(
        watched['get'])
    assert 'simulation.dt' not in watched['get']      # structure is not offered
    assert watched['set_good'] == {'identifier.Gamma': GOOD_GAMMA}
    decode = _decoder(watched['channels'][topics.ESTIMATE])
    msgs = [decode(data) for _, data in watched['received'][topics.ESTIMATE]]
    before = [m for m in msgs if m.gains_revision == 0]
    after = [m for m in msgs if m.gains_revision == 1]
    assert before and after and before[-1].index < after[0].index
    assert all(list(m.gamma_gains) == [0.0, 0.0, 100.0, 0.0] for m in before)
    assert all(list(m.gamma_gains) == [0.0, 0.0, 40.0, 0.0] for m in after)


def test_a_negative_gain_is_refused_with_the_reason(watched):
    assert watched['set_bad'] == {'identifier.Gamma': GOOD_GAMMA}     # unchanged
    assert watched['get_after'] == {'identifier.Gamma': GOOD_GAMMA}
    errors = [s['message'] for s in watched['statuses'] if s['level'] == 2]
    assert len(errors) == 1 and 'identifier.Gamma' in errors[0] and '>= 0' in errors[0], errors
    decode = _decoder(watched['channels'][topics.ESTIMATE])
    assert max(decode(d).gains_revision for _, d in watched['received'][topics.ESTIMATE]) == 1


def test_the_reference_channel_is_the_described_jacobian(watched):
    decode = _decoder(watched['channels'][topics.DESCRIPTION])
    (_, data), = watched['received'][topics.DESCRIPTION]    # latched: sent on subscribing
    description = decode(data)
    references = [json.loads(d) for _, d in watched['received'][REFERENCE_TOPIC]]
    assert len(references) >= 50
    assert all(r == {'g': list(description.a), 'h': list(description.b)} for r in references)
    assert description.a == [0.0, 1.0, -1.0, -5.0]       # eq. 39


def test_run_with_foxglove_starts_the_bridge_with_the_graph(tmp_path, domain):
    from ebf_identifier.graph.orchestrate import run_scenario
    port = free_port()
    said = []
    result = run_scenario('spring_stiffness_step', mode='fast', out_root=tmp_path,
                          domain_id=domain, record=False, echo=said.append,
                          foxglove=('127.0.0.1', port))
    assert result.estimates == result.samples_total and not result.partial
    log = (result.run_dir / 'logs' / 'foxglove_bridge.log').read_text()
    assert f'Foxglove WebSocket server on ws://127.0.0.1:{port}, this machine only' in log
    assert 'Traceback' not in log
    assert any(f'ws://127.0.0.1:{port}' in line for line in said)


def test_layouts_plot_fields_of_the_served_schemas():
    """Every path of the shipped layouts is a field of a served channel, in range for n, m."""
    sizes = {'spring': (2, 1), 'ebf_stol': (4, 3)}
    for plant, (n, m) in sizes.items():
        layout = json.loads((REPO / 'config' / 'foxglove' / f'{plant}.json').read_text())
        for pid, config in layout['configById'].items():
            for path in config.get('paths', []):
                topic, field = path['value'].rsplit('.', 1)
                name, index = field.rstrip(']').split('[')
                assert topic in (topics.ESTIMATE, REFERENCE_TOPIC), pid
                length = {'g': n * n, 'h': n * m, 'e': n, 'e_linear': n}[name]
                assert 0 <= int(index) < length, pid
        assert layout['configById']['DiagnosticSummary!diag']['topicToRender'] == \
            topics.DIAGNOSTICS
        assert 'Parameters!gains' in layout['configById']
        # the app's export format: every panel of the tree is configured, and only those
        assert sorted(_panels(layout['layout'], layout['configById'])) == sorted(
            layout['configById'])


def _panels(node, configs):
    """Panel ids of a mosaic tree, tabs included."""
    if isinstance(node, str):
        inner = [_panels(tab['layout'], configs) for tab in configs[node].get('tabs', [])]
        return [node] + [pid for ids in inner for pid in ids]
    return _panels(node['first'], configs) + _panels(node['second'], configs)


@pytest.mark.parametrize('address, expected', [
    ('127.0.0.1:8765', ('127.0.0.1', 8765)), ('0.0.0.0:9000', ('0.0.0.0', 9000)),
    ('::1:8765', ('::1', 8765)), (None, None)], ids=['loopback', 'any', 'ipv6', 'off'])
def test_run_foxglove_address(address, expected):
    from ebf_identifier.commands.run import _host_port
    assert _host_port(address) == expected


@pytest.mark.parametrize('address', ['ebf_sinusoid', '127.0.0.1:', ':8765', 'h:70000'])
def test_run_foxglove_address_refused_naming_it(address):
    from ebf_identifier.commands.run import _host_port
    from ebf_identifier.core.errors import UserError
    with pytest.raises(UserError, match=f"--foxglove: expected HOST:PORT .*got '{address}'"):
        _host_port(address)


@pytest.mark.parametrize('host, loopback', [('127.0.0.1', True), ('localhost', True),
                                            ('::1', True), ('0.0.0.0', False),
                                            ('192.168.1.5', False)])
def test_only_loopback_hosts_count_as_this_machine_only(host, loopback):
    from ebf_identifier.nodes.foxglove_bridge import is_loopback
    assert is_loopback(host) is loopback
