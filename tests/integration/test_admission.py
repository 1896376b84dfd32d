"""Sample admission on the real graph (issue 11): a far-future sample, a stale start
sample, a plant simulator restarted under a running identifier, and the counters of a small
flood adding up. Nodes are separate processes; the test side is an in-process rclpy node."""

import math

import numpy as np
import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.scenario_file import load_scenario
from tests.integration.helpers import envelope_left_for_good
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy
from tests.integration.test_faults import exe
from tests.integration.test_faults import Listener
from tests.integration.test_faults import sample_stream

pytestmark = pytest.mark.integration

RUN = 0x5eed_0001
STALE_RUN = 0x5eed_0000


class Plant:
    """A hand-made plant on the test node: a latched description of run ``RUN`` and a
    sample publisher, matched with the identifier before anything is sent."""

    def __init__(self, procs, graph, path, run_id=RUN):
        from ebf_identifier_msgs.msg import PlantDescription
        from ebf_identifier_msgs.msg import PlantSample
        from ebf_identifier.ros.conversions import description_msg
        from ebf_identifier.nodes import qos
        self.scenario = load_scenario(path)
        self.run_id = run_id
        procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file',
                                   str(path), '-p', 'diagnostics_period:=0.2'])
        self.listen = Listener(graph)
        desc = graph.node.create_publisher(PlantDescription, topics.DESCRIPTION, qos.LATCHED)
        desc.publish(description_msg(self.scenario, self.scenario.make_plant(), run_id))
        self.pub = graph.node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
        assert graph.spin_until(
            lambda: self.pub.get_subscription_count() > 0 and desc.get_subscription_count() > 0
            and self.listen.diagnostics
            and self.listen.estimate_subscription.get_publisher_count() > 0,
            120.0), procs.log('identifier')
        # the identifier has the description (its run id) once it reports it
        assert graph.spin_until(lambda: self.listen.last_diag()[2].get('run_id') == str(run_id),
                                120.0), self.listen.last_diag()
        self.graph = graph
        self.sent = 0

    def msg(self, sample, run_id=None):
        from ebf_identifier.ros.conversions import sample_msg
        return sample_msg(sample, self.scenario.name,
                          self.run_id if run_id is None else run_id)

    def publish(self, msg):
        self.pub.publish(msg)
        self.sent += 1
        self.graph.spin(0.001)

    def settled(self, timeout=20.0) -> dict:
        """The diagnostics once every sample sent is counted in."""
        assert self.graph.spin_until(
            lambda: self.listen.last_diag()[2].get('samples_in') == str(self.sent), timeout), (
            self.sent, self.listen.last_diag())
        return self.listen.last_diag()[2]


def clean_estimates(scenario, samples, samples_total):
    from ebf_identifier.ros.conversions import sample_from_msg
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.core.identifier import Identifier
    core = Identifier(scenario.identifier, A=scenario.A, B=scenario.B,
                      samples_total=samples_total)
    out = []
    for s in samples:
        k = sample_from_msg(sample_msg(s, scenario.name))
        out.append(core.update(k.t_ns, k.x, k.u, index=k.index))
    return out


def test_far_future_sample_is_rejected_and_identification_goes_on(procs, graph):
    """index 1e9, stamp 2e7 s: rejected as implausible; every later good sample estimated."""
    from ebf_identifier.ros.conversions import stamp_from_ns
    plant = Plant(procs, graph, REPO / 'config' / 'spring_stiffness_step.yaml')
    good = sample_stream(plant.scenario, 60)
    for k, s in enumerate(good):
        if k == 20:
            rogue = plant.msg(s)
            rogue.index = 10**9
            rogue.header.stamp = stamp_from_ns(2 * 10**16)
            plant.publish(rogue)
        plant.publish(plant.msg(s))
    values = plant.settled()
    assert values['rejected_implausible_jump'] == '1'
    assert graph.spin_until(lambda: len(plant.listen.raw) >= 60, 120.0), values
    ests = plant.listen.estimates
    assert [e.index for e in ests] == list(range(60))
    ref = clean_estimates(plant.scenario, good, plant.scenario.samples_total)
    assert all(np.array_equal(e.g, r.G.ravel()) for e, r in zip(ests, ref))


def test_stale_start_sample_of_another_run_is_not_the_start(procs, graph):
    """A stale ``index 0, t 0`` sample (of an earlier run) before the real first sample is
    rejected as foreign_run; the estimates are those of the real run."""
    plant = Plant(procs, graph, REPO / 'config' / 'spring_stiffness_step.yaml')
    good = sample_stream(plant.scenario, 40)
    stale = plant.msg(good[0], run_id=STALE_RUN)
    stale.x = [v + 0.5 for v in stale.x]
    plant.publish(stale)
    for s in good:
        plant.publish(plant.msg(s))
    values = plant.settled()
    assert values['rejected_foreign_run'] == '1' and values['rejected'] == '1'
    assert graph.spin_until(lambda: len(plant.listen.raw) >= 40, 120.0), values
    ests = plant.listen.estimates
    ref = clean_estimates(plant.scenario, good, plant.scenario.samples_total)
    assert [e.index for e in ests] == list(range(40))
    assert all(np.array_equal(e.y, r.y) for e, r in zip(ests, ref))


def test_every_sample_of_a_small_flood_is_in_exactly_one_counter(procs, graph):
    """Good samples among NaN, wrong-length (64 floats, PlantSample.MAX_STATES),
    foreign-run and far-future ones: the counters in /diagnostics add up to the number sent,
    and no good sample is lost. Samples beyond the type's bounds (x of 1e5 floats, raw CDR as
    a publisher of an unbounded definition sends them) are refused by Fast DDS in the
    identifier's reader (nodes/sample_memory.py): never received, so in no counter (with
    rmw_fastrtps' default memory policy they would be received, as ``rejected_shape``, and
    ``samples_in`` would pass the number sent), and each is logged by Fast DDS."""
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.io.cdr import serialize
    plant = Plant(procs, graph, REPO / 'config' / 'spring_stiffness_step.yaml')
    good = sample_stream(plant.scenario, 50)
    wrong = [0.0] * PlantSample.MAX_STATES
    rogue = {'non_finite': 0, 'shape': 0, 'foreign_run': 0, 'implausible_jump': 0}
    oversize = 0
    for k, s in enumerate(good):
        for _ in range(5):
            m = plant.msg(s)
            m.x[0] = math.nan
            plant.publish(m)
            rogue['non_finite'] += 1
        m = plant.msg(s)
        m.x = wrong
        plant.publish(m)
        rogue['shape'] += 1
        if k % 5 == 0:
            plant.pub.publish(serialize(s.index, s.t_ns, plant.scenario.name,
                                        np.zeros(100_000), s.u, run_id=plant.run_id))
            oversize += 1
        plant.publish(plant.msg(s, run_id=STALE_RUN))
        rogue['foreign_run'] += 1
        if k % 10 == 5:
            m = plant.msg(s)
            m.index = s.index + 10**6
            plant.publish(m)
            rogue['implausible_jump'] += 1
        plant.publish(plant.msg(s))
    values = plant.settled()
    counted = (int(values['estimates_out']) + int(values['dropped_join_evicted'])
               + int(values['buffered'])
               + sum(int(v) for k, v in values.items() if k.startswith('rejected_')
                     and k != 'rejected_' and v.isdigit()))
    assert counted == plant.sent and values['unaccounted'] == '0', values
    assert int(values['rejected']) == sum(rogue.values())
    for reason, count in rogue.items():
        assert values[f'rejected_{reason}'] == str(count), (reason, values)
    assert values['estimates_out'] == '50'
    refused = 'is larger than the history payload size'     # Fast DDS 2.14's words
    assert graph.spin_until(lambda: procs.log('identifier').count(refused) >= oversize,
                            120.0), procs.log('identifier')[-2000:]


def test_plant_simulator_restarted_under_a_running_identifier_is_identified(
        procs, graph, tmp_path):
    """Two plant simulators one after the other, one identifier: the second run (a new run
    id) is identified afresh from G0, H0 and ends 0, as the first did."""
    path = scenario_copy(tmp_path, 'spring_stiffness_step', **{'simulation.duration': 4.0})
    scenario = load_scenario(path)
    total = scenario.samples_total
    listen = Listener(graph)
    procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file', str(path)])
    # the plant counts subscriptions to the estimates; that the identifier's publisher has
    # matched the test's is another thing, and a short fast run could end before it has
    assert graph.spin_until(
        lambda: listen.estimate_subscription.get_publisher_count() >= 1, 120.0), \
        procs.log('identifier')
    for run in (1, 2):
        sim = procs.start(f'plant_simulator_{run}', [
            exe('plant_simulator'), '--ros-args', '--params-file', str(path),
            '-p', 'mode:=fast', '-p', 'wait_for_estimate_subscribers:=2'])
        assert graph.spin_until(lambda: sim.poll() is not None, 120.0), 'run did not end'
        assert sim.returncode == 0, procs.log(f'plant_simulator_{run}')
        assert graph.spin_until(lambda: len(listen.raw) >= run * total, 120.0), (
            len(listen.raw), procs.log('identifier'))
    ests = listen.estimates
    first, second = ests[:total], ests[total:]
    assert [e.index for e in second] == list(range(total))
    # afresh: the second run's estimates are those of the first (the same plant, G0, H0)
    assert all(np.array_equal(a.g, b.g) for a, b in zip(first, second))
    assert graph.spin_until(lambda: listen.last_diag()[2].get('runs') == '1', 120.0)


def test_each_rejected_sample_of_the_run_is_published_once_with_its_reason(procs, graph):
    """``/ebf/identifier/rejected`` carries one ``SampleRejection`` per rejected sample of
    the current run, in order, with its index, run id and reason: the acknowledgement a
    flow-controlled sender counts. Samples of another run, of run id 0 beside a described
    run, and bytes that do not decode get none (a flood of them costs no message each)."""
    from ebf_identifier_msgs.msg import SampleRejection
    from ebf_identifier.nodes import qos
    got = []
    sub = graph.node.create_subscription(SampleRejection, topics.REJECTED, got.append,
                                         qos.STREAM_DEEP)
    plant = Plant(procs, graph, REPO / 'config' / 'spring_stiffness_step.yaml')
    assert graph.spin_until(lambda: sub.get_publisher_count() > 0, 120.0)
    good = sample_stream(plant.scenario, 40)
    expected = []
    for k, s in enumerate(good):
        if k % 7 == 3:                                      # this run's: each published
            m = plant.msg(s)
            m.x[k % len(m.x)] = math.nan if k % 2 else math.inf
            plant.publish(m)
            expected.append((s.index, 'non_finite'))
        if k % 9 == 4:
            m = plant.msg(s)
            m.u.append(0.0)
            plant.publish(m)
            expected.append((s.index, 'shape'))
        if k % 5 == 1:                                      # not this run's: none
            m = plant.msg(s, run_id=STALE_RUN)
            m.x[0] = math.nan
            plant.publish(m)
            plant.publish(plant.msg(s, run_id=0))
        if k == 20:
            plant.pub.publish(b'\x00\x01\x00\x00' + b'\xff' * 9)   # does not decode
            plant.sent += 1
        if k % 11 == 6:                                     # the core's checks
            m = plant.msg(s)
            m.x[0] = 1e9
            plant.publish(m)
            expected.append((s.index, 'envelope'))
        plant.publish(plant.msg(s))
    values = plant.settled()
    assert values['rejections_published'] == str(len(expected)), values
    assert graph.spin_until(lambda: len(got) >= len(expected), 60.0), (got, expected)
    assert [(r.index, r.reason) for r in got] == expected
    assert all(r.run_id == RUN and r.header.frame_id == plant.scenario.name
               and f'sample {r.index}' in r.message for r in got)
    rejected = sum(int(v) for k, v in values.items() if k.startswith('rejected_'))
    assert rejected == len(expected) + 2 * 8 + 1, values      # every one is counted


def test_a_long_stretch_of_rejected_samples_runs_through_at_the_graphs_pace(tmp_path, domain):
    """Every sample from a point on beyond an identifier envelope (identifier.limits.x_max),
    up to and including the last: many times the plant's window of 8. The identifier's
    rejections acknowledge them, so the plant neither stalls nor times out (without them it
    stalled after 8 and let one sample out every 0.1 s, and failed after its ack timeout of
    10 s with "no estimate for 10.0 s"). The run ends as any run with estimates missing:
    the one line naming the first, and the plant's log counts the rejected samples."""
    from ebf_identifier.core.simulate import PlantSimulation
    from ebf_identifier.graph.orchestrate import RunFailed
    from ebf_identifier.graph.orchestrate import run_scenario
    short = {'simulation.duration': 4.0}
    scenario = load_scenario(scenario_copy(tmp_path, 'spring_stiffness_step', **short))
    X = np.array([s.x for s in PlantSimulation(scenario)])
    x_max, bad = envelope_left_for_good(X)
    path = scenario_copy(tmp_path, 'spring_stiffness_step', **short,
                         **{'identifier.limits.x_max': x_max})
    with pytest.raises(RunFailed, match=rf'^incomplete run: {len(X) - len(bad)} of {len(X)} '
                       rf'samples have an estimate \(first missing: sample {bad[0]}\)'):
        run_scenario(str(path), mode='fast', out_root=tmp_path / 'runs', domain_id=domain,
                     record=False)
    [log] = (tmp_path / 'runs').glob('*/logs/plant_simulator.log')
    assert (f'program finished: {len(X)} samples published and acknowledged '
            f'({len(bad)} by their rejection)') in log.read_text()


def test_run_with_estimates_missing_fails_with_one_line(tmp_path, domain):
    """An identifier envelope (identifier.limits.x_max) that the plant's largest excursion
    exceeds: those samples are rejected, the run completes (the later estimates open the
    flow-control window) and, with estimates missing, ``run`` fails naming the first one
    and keeps the results.

    Three samples exceed it, in the middle of the run (a long stretch, to the end: the next
    test)."""
    from ebf_identifier.core.simulate import PlantSimulation
    from ebf_identifier.graph.orchestrate import RunFailed
    from ebf_identifier.graph.orchestrate import run_scenario
    short = {'simulation.duration': 4.0}
    scenario = load_scenario(scenario_copy(tmp_path, 'spring_stiffness_step', **short))
    X = np.array([s.x for s in PlantSimulation(scenario)])
    # a state whose peak is mid-run: a limit that only its three largest samples exceed
    A = np.abs(X)
    j = int(np.argmax(A.max(axis=0) / A[-50:].max(axis=0)))
    x_max = 10 * A.max(axis=0) + 1.0
    largest = np.sort(A[:, j])
    x_max[j] = 0.5 * (largest[-3] + largest[-4])
    bad = np.flatnonzero(A[:, j] > x_max[j])
    assert len(bad) == 3 and 0 < bad[0] and bad[-1] < len(X) - 50, bad
    first_bad = int(bad[0])
    x_max = [float(v) for v in x_max]
    path = scenario_copy(tmp_path, 'spring_stiffness_step', **short,
                         **{'identifier.limits.x_max': x_max})
    with pytest.raises(RunFailed, match=rf'^incomplete run: \d+ of {len(X)} samples have an '
                       rf'estimate \(first missing: sample {first_bad}\); results kept in '):
        run_scenario(str(path), mode='fast', out_root=tmp_path / 'runs', domain_id=domain,
                     record=False)
    assert list((tmp_path / 'runs').glob('*/results.npz'))


@pytest.mark.parametrize('namespace', ['', '/fleet/p2'], ids=['root', 'fleet-member'])
def test_identifier_memory_stays_bounded_under_samples_beyond_the_type(procs, graph,
                                                                       namespace):
    """30 samples of 8 MB (x of 1e6 values, raw CDR as a publisher of an unbounded definition
    sends them) before any description: the identifier's resident memory grows by less than
    32 MiB, as its reader refuses each at its first fragment (nodes/sample_memory.py). With
    rmw_fastrtps' defaults (``RMW_FASTRTPS_USE_QOS_FROM_XML=0``) it received them all and
    kept their buffers: hundreds of MiB (docs/failure.md, "Floods"). In a namespace, as a
    fleet's members run, the profile the shipped one bounds (``/ebf/plant/sample``) is not
    the reader's: the identifier bounds its own name as well."""
    import psutil
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.duration import Duration
    from ebf_identifier.io.cdr import serialize
    from ebf_identifier.nodes import qos
    path = REPO / 'config' / 'spring_stiffness_step.yaml'
    ns = ['-r', f'__ns:={namespace}'] if namespace else []
    ident = procs.start('identifier', [exe('identifier'), '--ros-args', *ns, '--params-file',
                                       str(path), '-p', 'diagnostics_period:=0.2'])
    listen = Listener(graph)
    pub = graph.node.create_publisher(PlantSample, topics.in_namespace(topics.SAMPLE, namespace),
                                      qos.STREAM)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0 and listen.diagnostics,
                            120.0), procs.log('identifier')
    mem = psutil.Process(ident.pid)
    before = mem.memory_info().rss
    for k in range(30):
        pub.publish(serialize(k, 0, '', np.zeros(10**6), [0.0]))
        graph.spin(0.001)
    # acknowledged: received into the reader's history, or refused there as irrelevant
    assert pub.wait_for_all_acked(Duration(seconds=120)), procs.log('identifier')[-2000:]
    growth = (mem.memory_info().rss - before) / 2**20
    assert growth < 32, f'the identifier grew by {growth:.0f} MiB'
