"""The graph across two network hosts: the roles of ``run`` in two network namespaces.

Two namespaces made by the test (tests/integration/netns.py) are joined by a veth pair with
addresses 10.200.<k>.1/30 and .2/30 and a multicast route to it; nothing else reaches them
and they reach nothing else. ``run --role plant`` runs in the first; ``run --role identifier``
and ``run --role recorder`` in the second, each with ``--discovery subnet --peers <the other
namespace's address>``, on one private domain, in fast mode.

Over UDP only, in two ways at once: (1) the Fast DDS profile the test writes has one UDPv4
transport and no built-in transports, and with SUBNET discovery rmw_fastrtps keeps the
profile's transports (it adds shared memory only for LOCALHOST); (2) every role runs with a
``/dev/shm`` of its own (an empty tmpfs in a mount namespace of its own), so that no shared
memory segment of one is visible to another (network namespaces alone share ``/dev/shm``).

The recorder's bag holds every estimate, and they equal those of a one-host run of the same
scenario (``--role all``, fast mode, in the test's own namespace), field by field and bit
for bit. Every role exits 0 and its summary says what it saw. Needs root; skipped with the
reason otherwise.
"""

import sys

import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.graph.orchestrate import run_scenario
from ebf_identifier.io.scenario_file import load_scenario
from tests.integration.helpers import message_fields
from ebf_identifier.graph.harness import node_env
from ebf_identifier.graph.harness import Processes
from ebf_identifier.graph.harness import scenario_copy
from tests.integration.netns import namespace_pair

pytestmark = pytest.mark.integration

#: s of simulated time: 101 samples at the spring's dt; the claim holds sample by sample
DURATION = 2.0
#: s each role may take (they end on their own when the plant has finished)
ROLE_TIMEOUT = 120.0

UDP_ONLY = '''<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
        <transport_descriptor>
            <transport_id>udp_only</transport_id>
            <type>UDPv4</type>
        </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="udp_only" is_default_profile="true">
        <rtps>
            <userTransports><transport_id>udp_only</transport_id></userTransports>
            <useBuiltinTransports>false</useBuiltinTransports>
        </rtps>
    </participant>
</profiles>
'''

#: run "$@" with an empty /dev/shm of its own (a private mount namespace)
OWN_SHM = ['unshare', '--mount', '--propagation', 'private', 'sh', '-c',
           'mount -t tmpfs ebf_shm /dev/shm && exec "$@"', 'sh']


def _estimates(bag) -> list[dict]:
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from rclpy.serialization import deserialize_message
    return [message_fields(deserialize_message(m.data, IdentifierEstimate))
            for m in BagReader(bag).messages(topics=[topics.ESTIMATE])]


def test_plant_and_identifier_on_two_hosts_record_the_one_host_estimates(tmp_path, domain):
    scenario_path = scenario_copy(tmp_path, 'spring_stiffness_step',
                                  **{'simulation.duration': DURATION})
    scenario = load_scenario(scenario_path)
    total = scenario.samples_total
    profile = tmp_path / 'udp_only.xml'
    profile.write_text(UDP_ONLY)
    procs = Processes(tmp_path, node_env(domain, FASTRTPS_DEFAULT_PROFILES_FILE=profile))
    # (skipped here without root, before any run)
    with namespace_pair('ebf_plant', 'ebf_ident', multicast=True) as (
            plant_ns, ident_ns, plant_addr, ident_addr):
        # the reference: one host, --role all, in the test's own network namespace
        one_host = run_scenario(scenario_path, mode='fast', out_root=tmp_path / 'one_host',
                                domain_id=domain, echo=lambda *a: None)

        def role(name, ns, peer):
            return procs.start(name, ['ip', 'netns', 'exec', ns, *OWN_SHM, sys.executable,
                                      '-m', 'ebf_identifier', 'run', str(scenario_path),
                                      '--role', name, '--discovery', 'subnet', '--peers', peer,
                                      '--domain-id', str(domain), '--out', str(tmp_path / name),
                                      '--no-report', '--timeout', str(ROLE_TIMEOUT)])
        try:
            role('recorder', ident_ns, plant_addr)
            role('identifier', ident_ns, plant_addr)
            role('plant', plant_ns, ident_addr)
            for name in ('plant', 'identifier', 'recorder'):
                code = procs.procs[name].wait(timeout=ROLE_TIMEOUT + 30)
                assert code == 0, f'{name} role exited {code}:\n{procs.log(name)[-3000:]}'
        finally:
            procs.close()      # SIGINT, then SIGKILL: the nodes die with their orchestrator

    # what each role says it saw
    assert f'plant role: the plant published {total} of {total} samples; {total} estimates ' \
           f'came back' in procs.log('plant')
    assert f'identifier role: {total} samples in, {total} estimates out, 0 samples missed' \
           in procs.log('identifier')
    assert f'{topics.ESTIMATE} {total}' in procs.log('recorder')

    bags = list((tmp_path / 'recorder').glob(f'*/{scenario.name}'))
    assert len(bags) == 1, bags
    two_hosts = _estimates(bags[0])
    assert [e['index'] for e in two_hosts] == list(range(total)), 'estimates missing'
    reference = _estimates(one_host.bag)
    assert [e['index'] for e in reference] == list(range(total))
    for there, here in zip(two_hosts, reference):
        assert there == here, f'estimate {here["index"]} differs'
