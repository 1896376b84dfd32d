"""Roles of a run across hosts and its discovery options (no DDS: the rules and the errors).

The run itself across two network namespaces is tests/integration/test_two_hosts.py.
"""

import os

import pytest

from ebf_identifier import cli
from ebf_identifier.ros.discovery import Discovery
from ebf_identifier.ros.discovery import parse_peers
from ebf_identifier.core.errors import UserError
from ebf_identifier.graph.environment import choose_fastdds_profile
from ebf_identifier.graph.roles import expected_nodes
from ebf_identifier.graph.roles import local_nodes
from ebf_identifier.graph.roles import parse_wait_for
from ebf_identifier.graph.roles import plant_subscriptions

#: what each participant of a run subscribes to (the nodes' code and the orchestrator's monitor)
SUBSCRIBES = {'monitor': {'sample', 'estimate'}, 'identifier': {'sample'},
              'recorder': {'sample', 'estimate'}, 'plant_simulator_fast': {'estimate'}}


def _count(participants, topic):
    return sum(topic in SUBSCRIBES[p] for p in participants)


@pytest.mark.parametrize('mode', ['fast', 'realtime'])
@pytest.mark.parametrize('record', [True, False])
@pytest.mark.parametrize('others', [0, 2])
def test_role_all_waits_for_what_it_waited_for_before_roles(mode, record, others):
    # the rule of the orchestrator before roles existed, unchanged
    assert plant_subscriptions('all', mode, record, (), others) == (
        2 + record + others, 1 + record + (mode == 'fast') + others)


@pytest.mark.parametrize('remote', [('identifier', 'recorder'), ('identifier',),
                                    ('identifier', 'recorder', 'recorder'), ('recorder',)])
@pytest.mark.parametrize('mode', ['fast', 'realtime'])
def test_plant_role_waits_for_every_remote_node_and_its_monitor(remote, mode):
    # this host: its monitor (and the plant itself in fast mode); each remote role: its node
    # and the monitor of the orchestrator that runs it; one recorder was there before
    participants = ['monitor'] + ['plant_simulator_fast'] * (mode == 'fast') + [
        p for r in remote for p in (r, 'monitor')] + ['recorder']
    assert plant_subscriptions('plant', mode, True, remote, 1) == (
        _count(participants, 'sample'), _count(participants, 'estimate'))
    assert expected_nodes('plant', True, remote) == {
        'identifier': remote.count('identifier'), 'recorder': remote.count('recorder'),
        'orchestrator_monitor': 1 + len(remote)}


def test_each_role_starts_only_its_part():
    assert local_nodes('all', True) == ('recorder', 'identifier', 'plant_simulator')
    assert local_nodes('all', False) == ('identifier', 'plant_simulator')
    assert local_nodes('plant', True) == ('plant_simulator',)
    assert local_nodes('identifier', True) == ('identifier',)
    assert local_nodes('recorder', True) == ('recorder',)


def test_wait_for_default_and_values():
    assert parse_wait_for(None, 'plant', 'fast') == ('identifier', 'recorder')
    assert parse_wait_for(None, 'identifier', 'fast') == ()
    assert parse_wait_for('identifier', 'plant', 'fast') == ('identifier',)
    assert parse_wait_for('identifier,recorder,recorder', 'plant', 'fast') == (
        'identifier', 'recorder', 'recorder')
    assert parse_wait_for('recorder', 'plant', 'realtime') == ('recorder',)
    assert parse_wait_for('', 'plant', 'realtime') == ()


@pytest.mark.parametrize('text, role, mode, named', [
    ('identifier,bogus', 'plant', 'fast', "'identifier,bogus'"),
    ('recorder', 'plant', 'fast', "'recorder'"),
    ('identifier', 'recorder', 'fast', '--role recorder'),
])
def test_wait_for_errors_name_the_value(text, role, mode, named):
    with pytest.raises(UserError, match='--wait-for') as exc:
        parse_wait_for(text, role, mode)
    assert named in str(exc.value) and '\n' not in str(exc.value)


def test_discovery_maps_onto_the_ros_variables():
    env = {'ROS_STATIC_PEERS': 'kept'}
    Discovery().apply(env)
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': 'kept'}
    env = {}
    Discovery('subnet', ('10.0.0.2', 'host-b')).apply(env)
    # rcl splits ROS_STATIC_PEERS on ';' (Jazzy)
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                   'ROS_STATIC_PEERS': '10.0.0.2;host-b'}
    assert Discovery().loopback_only
    assert not Discovery('subnet').loopback_only
    assert not Discovery('localhost', ('10.0.0.2',)).loopback_only


@pytest.mark.parametrize('discovery', [Discovery('subnet'), Discovery('localhost', ('10.0.0.2',))],
                         ids=['subnet', 'peers'])
def test_subnet_or_peers_never_apply_the_loopback_profile(tmp_path, discovery):
    shipped = str(tmp_path / 'share' / 'config' / 'fastdds' / 'localhost_only.xml')
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': shipped}     # as tools/env.sh sets it
    choose_fastdds_profile(env, discovery.loopback_only)
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env
    env = {}
    choose_fastdds_profile(env, discovery.loopback_only)
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env
    own = str(tmp_path / 'udp_only.xml')                  # a user's own profile stays
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': own}
    choose_fastdds_profile(env, discovery.loopback_only)
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == own


def test_localhost_applies_the_loopback_profile():
    env = {}
    choose_fastdds_profile(env, Discovery().loopback_only)
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('localhost_only.xml')


def test_peers_parse_and_bad_peers_name_the_value():
    assert parse_peers(None) == () and parse_peers('') == ()
    assert parse_peers('127.0.0.1, localhost') == ('127.0.0.1', 'localhost')
    for bad in ('a,,b', 'host;other', 'a b', '-x'):
        with pytest.raises(UserError, match='--peers') as exc:
            parse_peers(bad)
        assert repr(bad) in str(exc.value)


@pytest.mark.parametrize('argv, named', [
    (['--role', 'bogus'], "'bogus'"),
    (['--discovery', 'nowhere'], "'nowhere'"),
    (['--discovery', 'off'], '--discovery off'),
    (['--discovery', 'localhost', '--subnet'], '--discovery localhost'),
    (['--peers', 'a,,b'], "'a,,b'"),
    (['--role', 'recorder', '--no-record'], '--role recorder'),
    (['--role', 'identifier', '--wait-for', 'identifier'], '--role identifier'),
    (['--role', 'plant', '--wait-for', 'recorder'], "'recorder'"),
    (['--identifier-cpu', 'one'], "--identifier-cpu: expected CPU numbers like 1 or 0,1, "
                                  "got 'one'"),
    (['--identifier-cpu', '0,,1'], "'0,,1'"),
    (['--identifier-cpu', f'0,{os.cpu_count()}'], f'CPU {os.cpu_count()} is not a CPU of'),
    (['--identifier-cpu', '-1', '--fleet', '2'], 'CPU -1 is not a CPU of'),
])
def test_run_refuses_bad_role_options_in_one_line(capsys, monkeypatch, argv, named):
    monkeypatch.delenv('MAKELEVEL', raising=False)
    assert cli.main(['run', 'spring_stiffness_step', *argv]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and named in err, err
