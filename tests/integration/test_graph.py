"""The node graph end to end: plant_simulator, identifier (and monitor) as separate processes."""

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.graph.orchestrate import run_scenario
from ebf_identifier.io.results import load_results
from ebf_identifier.ros.ros2run import get_executable_path
from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy
from ebf_identifier.graph.harness import wait_until

pytestmark = pytest.mark.integration


@pytest.mark.parametrize('name', ['spring_stiffness_input_step', 'ebf_sinusoid'])
def test_fast_mode_one_estimate_per_sample_equal_to_the_core(name, tmp_path, domain):
    """Every sample gets exactly one estimate, bit-identical to the core's sampled run()."""
    result = run_scenario(name, mode='fast', out_root=tmp_path, domain_id=domain, record=False)
    scenario = load_scenario(name)
    total = scenario.samples_total
    assert result.sample_count == total and result.estimate_count == total
    data, _, source = load_results(result.results)
    assert source == 'live'
    assert np.array_equal(data['index'], np.arange(total))
    core = scenario.make_identifier().run(data['t_ns'], data['x'], data['u'], index=data['index'])
    for key in ('G', 'H', 'y', 'e', 'x_linear', 'e_linear', 'lyapunov', 'gamma', 'lam',
                'normalized_error'):
        assert np.array_equal(getattr(core, key), data[key]), key
    assert np.array_equal(core.percent_error, data['percent_error'], equal_nan=True)


def test_realtime_mode_is_paced_never_early_and_loses_nothing(tmp_path, domain):
    """Realtime: sample k is stamped k dt and published no sooner than k dt after the start.

    The bag gives each sample's publish (source) time; the plant's description is published
    before the start, so it bounds the start from below. A load can only make samples late,
    never early, so this holds on any machine, while a simulator that did not pace (or paced
    by the wrong dt) fails it. How *late* samples may be is not asserted (wall-clock speed).
    """
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    from ebf_identifier.io import topics
    from ebf_identifier.io.bag import BagReader
    path = scenario_copy(tmp_path, 'ebf_sinusoid', **{'simulation.duration': 10.0})
    result = run_scenario(path, mode='realtime', out_root=tmp_path / 'runs', domain_id=domain,
                          echo=lambda *a: None)
    assert result.sample_count == 1001 and result.estimate_count == 1001
    reader = BagReader(result.bag)
    (description,) = reader.messages(topics=[topics.DESCRIPTION])
    samples = [(deserialize_message(m.data, PlantSample), m.publish_time)
               for m in reader.messages(topics=[topics.SAMPLE])]
    estimates = [deserialize_message(m.data, IdentifierEstimate).index
                 for m in reader.messages(topics=[topics.ESTIMATE])]
    assert sorted(s.index for s, _ in samples) == list(range(1001))
    assert sorted(estimates) == list(range(1001))
    dt_ns = 10_000_000
    for sample, published in samples:
        k = sample.index
        stamp = sample.header.stamp.sec * 10**9 + sample.header.stamp.nanosec
        assert abs(stamp - k * dt_ns) <= 1, (k, stamp)
        # the schedule runs on the steady clock, publish times on the system clock: allow
        # them to drift apart by 0.1 % (NTP slews at most 0.05 %), plus the plant's 1 us
        assert published >= description.publish_time + k * dt_ns - (1000 + k * dt_ns // 1000), (
            k, (published - description.publish_time) * 1e-9)


BAD = {
    'negative_gamma': ({'identifier.Gamma': [0.0, 0.0, -100.0, 100.0]},
                       r'identifier.Gamma: expected every gain >= 0'),
    'P_not_positive_definite': ({'identifier.P': [100.0, 0.0, 0.0, -1.0]},
                                r'identifier.P: expected positive definite'),
    'wrong_shape': ({'identifier.C': [-20.0, 0.0, -20.0]},
                    r'identifier.C: expected 4 values \(2 x 2 row-major'),
    'integer_instead_of_float': ({'simulation.dt': 1}, r'simulation.dt'),
}


@pytest.mark.parametrize('exe', ['identifier', 'plant_simulator'])
@pytest.mark.parametrize('case', sorted(BAD))
def test_invalid_parameter_file_refused_naming_the_parameter(exe, case, tmp_path, domain):
    changes, message = BAD[case]
    path = scenario_copy(tmp_path, 'spring_stiffness_step', **changes)
    out = subprocess.run([str(get_executable_path('ebf_identifier', exe)), '--ros-args',
                          '--params-file', str(path)], capture_output=True, text=True,
                         env=node_env(domain), timeout=60)
    assert out.returncode != 0
    assert 'Traceback' not in out.stderr + out.stdout
    import re
    assert re.search(message, out.stderr), out.stderr


def test_run_time_gain_change(procs, graph):
    """A negative gain is rejected with a reason; a valid one shows from the next sample."""
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from ebf_identifier.io import topics
    from ebf_identifier.core.simulate import PlantSimulation
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.conversions import sample_msg
    scenario_path = REPO / 'config' / 'spring_stiffness_step.yaml'
    procs.start('identifier', [str(get_executable_path('ebf_identifier', 'identifier')),
                               '--ros-args', '--params-file', str(scenario_path)])
    node = graph.node
    estimates = []
    sub = node.create_subscription(IdentifierEstimate, topics.ESTIMATE, estimates.append,
                                   qos.STREAM)
    pub = node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    client = node.create_client(SetParameters, '/identifier/set_parameters')
    # matched both ways (counts of matched endpoints): nothing sent from here on is lost
    assert graph.spin_until(lambda: client.service_is_ready() and pub.get_subscription_count()
                            and sub.get_publisher_count(), 60.0), procs.log('identifier')
    samples = iter(PlantSimulation(load_scenario(scenario_path)))

    def send(k):
        for _ in range(k):
            pub.publish(sample_msg(next(samples), 'test'))
        n = len(estimates) + k
        assert graph.spin_until(lambda: len(estimates) >= n, 120.0)

    def set_gamma(values):
        req = SetParameters.Request(parameters=[
            Parameter('identifier.Gamma', value=values).to_parameter_msg()])
        future = client.call_async(req)
        assert graph.spin_until(future.done, 120.0)
        return future.result().results[0]

    send(10)
    assert list(estimates[-1].gamma_gains) == [0.0, 0.0, 100.0, 0.0]
    bad = set_gamma([0.0, 0.0, -5.0, 100.0])
    assert not bad.successful and 'identifier.Gamma: expected every gain >= 0' in bad.reason
    send(1)
    assert list(estimates[-1].gamma_gains) == [0.0, 0.0, 100.0, 0.0]
    assert estimates[-1].gains_revision == 0
    good = set_gamma([0.0, 0.0, 40.0, 100.0])
    assert good.successful, good.reason
    send(2)
    # g22 does not vary in this scenario (vary: [g21]), so its 100 stays masked to 0
    assert list(estimates[-2].gamma_gains) == [0.0, 0.0, 40.0, 0.0]
    assert estimates[-2].gains_revision == 1 and estimates[-3].gains_revision == 0
    assert isinstance(ParameterMsg(), ParameterMsg)


def test_sigint_to_the_orchestrator_stops_every_node(tmp_path, domain, graph):
    """SIGINT mid-run (estimates flowing) ends the run early: every node stops, the
    program does not run to its end, no traceback. The waits bound hangs only."""
    import psutil
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier.io import topics
    from ebf_identifier.nodes import qos
    estimates: list = []
    graph.node.create_subscription(IdentifierEstimate, topics.ESTIMATE, estimates.append,
                                   qos.STREAM_DEEP)
    cmd = [sys.executable, '-m', 'ebf_identifier', 'run', 'ebf_sinusoid', '--mode', 'realtime',
           '--out', str(tmp_path), '--domain-id', str(domain), '--no-report']
    orch = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env=node_env(domain), text=True)
    try:
        parent = psutil.Process(orch.pid)
        assert wait_until(lambda: len(parent.children(recursive=True)) >= 3, 60.0)
        children = parent.children(recursive=True)
        assert graph.spin_until(lambda: len(estimates) >= 100, 120.0)   # mid-run
        orch.send_signal(signal.SIGINT)
        orch.wait(timeout=60)   # the run has ~99 s left: only a stop ends it before this
        output = orch.stdout.read()
    finally:
        if orch.poll() is None:
            orch.kill()
    assert orch.returncode != 0
    (plant_log,) = tmp_path.glob('*/logs/plant_simulator.log')
    assert 'program finished' not in plant_log.read_text(), output
    alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert alive == [], [c.cmdline() for c in alive]
    assert 'Traceback' not in output, output
    assert os.path.isdir(tmp_path)
