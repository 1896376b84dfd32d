"""The nodes' protocols on a real graph: signals end every node cleanly, the flow control
trusts only its own samples, the identifier takes dt from the plant.

Nodes are separate processes (the ``procs`` fixture stops them all); the test side is an
in-process rclpy node on the test's private domain (``graph``).
"""

import re
import signal

import pytest

from ebf_identifier.io import topics
from ebf_identifier.ros.ros2run import get_executable_path
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy
from tests.integration.test_faults import Listener

pytestmark = pytest.mark.integration


def exe(name):
    return str(get_executable_path('ebf_identifier', name))


def start_pair(procs, ident_file, plant_file, *plant_args, listen=None):
    """The identifier, then (once ``listen`` has matched its estimates) the plant simulator.

    The plant simulator counts subscriptions to the estimates, which says nothing about
    whether the identifier's publisher has matched the test's: on a loaded machine it could
    publish a whole short run before then.
    """
    procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file',
                               str(ident_file)])
    if listen is not None:
        assert listen.graph.spin_until(
            lambda: listen.estimate_subscription.get_publisher_count() >= 1, 120.0), \
            procs.log('identifier')
    procs.start('plant_simulator', [exe('plant_simulator'), '--ros-args', '--params-file',
                                    str(plant_file), '-p', 'mode:=fast',
                                    '-p', 'wait_for_estimate_subscribers:=2', *plant_args])
    return procs.procs['plant_simulator'], procs.procs['identifier']


# ------------------------------------------------------------------ signals
@pytest.mark.parametrize('first', ['plant_simulator', 'identifier'])
@pytest.mark.parametrize('repeat', range(3))
def test_sigint_in_fast_mode_ends_each_node_with_its_code_and_no_traceback(procs, graph,
                                                                            first, repeat):
    """SIGINT mid-run, at a different moment each time, to one node and then the other: the
    plant simulator exits 130, the identifier 0 (stopping is how it ends), neither prints a
    traceback (it once ended in a pybind11 RuntimeError, exit 1)."""
    path = REPO / 'config' / 'ebf_sinusoid.yaml'
    listen = Listener(graph)
    sim, ident = start_pair(procs, path, path, listen=listen)
    # the first estimate, then a few hundred more at later repeats
    assert graph.spin_until(lambda: len(listen.raw) > 1 + 300 * repeat, 120.0), \
        procs.log('plant_simulator')
    order = [first, 'identifier' if first == 'plant_simulator' else 'plant_simulator']
    codes = {name: procs.stop(name, timeout=20.0) for name in order}
    logs = {name: procs.log(name) for name in order}
    assert codes == {'plant_simulator': 130, 'identifier': 0}, logs
    for name, log in logs.items():
        assert 'Traceback' not in log, log


def test_sigterm_mid_run_ends_the_plant_simulator_with_143(procs, graph):
    path = REPO / 'config' / 'ebf_sinusoid.yaml'
    listen = Listener(graph)
    sim, ident = start_pair(procs, path, path, listen=listen)
    assert graph.spin_until(lambda: len(listen.raw) > 1, 120.0), procs.log('plant_simulator')
    sim.send_signal(signal.SIGTERM)
    sim.wait(60)
    assert sim.returncode == 143, procs.log('plant_simulator')
    ident.send_signal(signal.SIGTERM)
    ident.wait(60)
    assert ident.returncode == 0, procs.log('identifier')
    assert 'Traceback' not in procs.log('plant_simulator') + procs.log('identifier')


# ------------------------------------------------------------------ flow control
def test_flow_control_ignores_an_estimate_of_a_sample_it_never_sent(procs, graph, tmp_path):
    """The test is the identifier: a rogue estimate (index 1e9) neither opens the window nor
    ends the run; the run ends only once every sample really is acknowledged."""
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.nodes import qos
    path = scenario_copy(tmp_path, 'spring_stiffness_step', **{'simulation.duration': 2.0})
    window = 4
    samples: list = []
    node = graph.node
    node.create_subscription(PlantSample, topics.SAMPLE, samples.append, qos.STREAM_DEEP)
    pub = node.create_publisher(IdentifierEstimate, topics.ESTIMATE, qos.STREAM)
    procs.start('plant_simulator', [exe('plant_simulator'), '--ros-args', '--params-file',
                                    str(path), '-p', 'mode:=fast', '-p', f'window:={window}',
                                    '-p', 'wait_for_estimate_subscribers:=1',
                                    '-p', 'stall_timeout:=60.0', '-p', 'ack_timeout:=60.0'])
    sim = procs.procs['plant_simulator']

    def estimate(index):
        msg = IdentifierEstimate()
        msg.index = index
        pub.publish(msg)

    # window samples go out before the first acknowledgement
    assert graph.spin_until(lambda: len(samples) == window
                            and pub.get_subscription_count() >= 1, 60.0), \
        procs.log('plant_simulator')
    estimate(10 ** 9)
    assert graph.spin_until(lambda: 'ignored an estimate of sample 1000000000' in
                            procs.log('plant_simulator'), 120.0), procs.log('plant_simulator')
    # nothing past the window went out: the samples arrive in order, and the plant simulator
    # handled (logged) the rogue estimate before it could have published any later one
    graph.spin(0.1)
    assert sim.poll() is None and [s.index for s in samples] == list(range(window))
    # now acknowledge every sample as it comes: the run completes
    acked = -1
    while sim.poll() is None and graph.spin_until(lambda: samples[-1].index > acked
                                                  or sim.poll() is not None, 120.0):
        if samples[-1].index > acked:
            acked = samples[-1].index
            estimate(acked)
    assert sim.wait(60) == 0, procs.log('plant_simulator')
    assert [s.index for s in samples] == list(range(101))
    assert re.search(r'program finished: 101 samples published and acknowledged',
                     procs.log('plant_simulator'))


# ------------------------------------------------------------------ dt from the plant
def test_identifier_takes_dt_from_the_plant_and_reports_its_own(procs, graph, tmp_path):
    """Scenario files that differ only in dt: the identifier says so (ERROR naming both
    values), uses the plant's and counts no false gaps (with its own 0.01 s against the
    plant's 0.02 s every sample would be a gap of one)."""
    short = {'simulation.duration': 10.0}
    plant_file = scenario_copy(tmp_path, 'spring_stiffness_step', **short)
    (tmp_path / 'ident').mkdir()
    ident_file = scenario_copy(tmp_path / 'ident', 'spring_stiffness_step',
                               **short, **{'simulation.dt': 0.01})
    listen = Listener(graph)
    sim, ident = start_pair(procs, ident_file, plant_file, listen=listen)
    assert graph.spin_until(lambda: sim.poll() is not None, 120.0), procs.log('plant_simulator')
    assert sim.returncode == 0, procs.log('plant_simulator')
    total = 501
    assert graph.spin_until(lambda: len(listen.raw) >= total and any(
        d[2].get('last_index') == str(total - 1) for d in listen.diagnostics), 120.0), \
        (len(listen.raw), listen.diagnostics[-1:], procs.log('identifier'))
    estimates = listen.estimates
    assert [e.index for e in estimates] == list(range(total))
    assert all(e.samples_missed == 0 for e in estimates)
    errors = [d for d in listen.diagnostics if d[0] == 2]
    assert errors, listen.diagnostics[-1]
    level, message, values = errors[-1]
    assert re.search(r'simulation.dt = 0.01 s .* disagrees with the plant\'s dt = 0.02 s',
                     message), message
    assert values['dt_config'] == '0.01' and values['dt_plant'] == '0.02'
    assert values['samples_missed'] == '0' and values['gaps'] == '0'
    assert values['dt'] == '0.02'
    assert re.search(r'simulation.dt = 0.01 s .* disagrees with the plant\'s dt = 0.02 s',
                     procs.log('identifier'))
