"""Faults on the real graph (docs/failure.md): bad samples, divergence, an identifier killed
and restarted mid-run, a recorder restarted, a plant leaving its envelope, bad files, load.

Nodes are separate processes (the ``procs`` fixture stops them all); the test side is an
in-process rclpy node on the test's private domain (``graph``).
"""

import math
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml

from ebf_identifier.io import topics
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.ros.ros2run import get_executable_path
from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy

pytestmark = pytest.mark.integration


def exe(name):
    return str(get_executable_path('ebf_identifier', name))


class Listener:
    """Test-side subscriptions: estimates, diagnostics of the identifier, plant status."""

    def __init__(self, graph):
        from diagnostic_msgs.msg import DiagnosticArray
        from ebf_identifier_msgs.msg import IdentifierEstimate
        from ebf_identifier_msgs.msg import RunStatus
        from ebf_identifier.nodes import qos
        self.graph = graph
        self.raw: list = []          # serialized estimates: cheap to take, so we keep up
        self._decoded: list = []
        self._cls = IdentifierEstimate
        self.diagnostics: list = []
        self.status = None
        node = graph.node
        self.estimate_subscription = node.create_subscription(
            IdentifierEstimate, topics.ESTIMATE, self.raw.append, qos.STREAM_DEEP, raw=True)
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag,
                                 qos.DIAGNOSTICS)
        node.create_subscription(RunStatus, topics.STATUS, self._on_status, qos.LATCHED)

    @property
    def estimates(self) -> list:
        """The estimates received so far, decoded."""
        from rclpy.serialization import deserialize_message
        while len(self._decoded) < len(self.raw):
            self._decoded.append(deserialize_message(self.raw[len(self._decoded)], self._cls))
        return self._decoded

    def last_index(self) -> int:
        from rclpy.serialization import deserialize_message
        return deserialize_message(self.raw[-1], self._cls).index if self.raw else -1

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.endswith(': identifier'):
                level = status.level                # a byte in rclpy: b'\x02'
                level = level[0] if isinstance(level, bytes) else int(level)
                self.diagnostics.append((level, status.message,
                                         {kv.key: kv.value for kv in status.values}))

    def _on_status(self, msg):
        self.status = msg

    def last_diag(self):
        return self.diagnostics[-1] if self.diagnostics else (None, '', {})


def sample_stream(scenario, count):
    from ebf_identifier.core.simulate import PlantSimulation
    out = []
    for s in PlantSimulation(scenario):
        out.append(s)
        if len(out) >= count:
            break
    return out


# ------------------------------------------------------------------ bad samples on the node
def test_bad_samples_are_counted_by_reason_and_change_nothing(procs, graph):
    """Every kind of bad sample is rejected, counted in /diagnostics (WARN), and the good
    samples get exactly the estimates of a clean core run."""
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.ros.conversions import stamp_from_ns
    path = REPO / 'config' / 'spring_stiffness_step.yaml'
    scenario = load_scenario(path)
    procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file', str(path),
                               '-p', 'diagnostics_period:=0.2'])
    listen = Listener(graph)
    pub = graph.node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    # matched both ways (counts of matched endpoints): nothing sent from here on is lost
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0 and listen.diagnostics
                            and listen.estimate_subscription.get_publisher_count() > 0,
                            120.0), procs.log('identifier')
    good = sample_stream(scenario, 60)

    def bad(kind, s, prev):
        m = sample_msg(s, scenario.name)
        if kind == 'nan':
            m.x[0] = math.nan
        elif kind == 'shape':
            m.u.append(0.0)
        elif kind == 'dimension':
            m.x.extend([0.0, 0.0])
            m.u.extend([0.0])
        elif kind == 'stamp_back':
            m.header.stamp = stamp_from_ns(prev.t_ns - 1_000_000)
        elif kind == 'stamp_repeat':
            m.header.stamp = stamp_from_ns(prev.t_ns)
        elif kind == 'index_repeat':
            m.index = prev.index
        elif kind == 'absurd':
            m.x[1] = 1e9
        return m

    kinds = ['nan', 'shape', 'dimension', 'stamp_back', 'stamp_repeat', 'index_repeat',
             'absurd']
    sent = []
    for k, s in enumerate(good):
        if 10 <= k < 10 + len(kinds):
            pub.publish(bad(kinds[k - 10], s, good[k - 1]))
        if k == 40:
            continue                                  # one lost sample: a gap
        pub.publish(sample_msg(s, scenario.name))
        sent.append(s)
        graph.spin(0.001)
    assert graph.spin_until(lambda: len(listen.raw) >= len(sent), 120.0)
    assert graph.spin_until(lambda: listen.last_diag()[2].get('samples_in') ==
                            str(len(sent) + len(kinds)), 120.0), listen.last_diag()
    level, message, values = listen.last_diag()
    from diagnostic_msgs.msg import DiagnosticStatus
    assert level == DiagnosticStatus.WARN[0] and '7 samples rejected' in message, message
    assert values['rejected_non_finite'] == '1'
    assert values['rejected_shape'] == '2'
    assert values['rejected_stamp_not_increasing'] == '2'
    assert values['rejected_index_not_increasing'] == '1'
    assert values['rejected_envelope'] == '1'
    assert values['samples_missed'] == '1' and values['gaps'] == '1'
    # the good samples: exactly the clean core run (with the same lost sample)
    from ebf_identifier.ros.conversions import sample_from_msg
    core = scenario.make_identifier()
    for s, est in zip(sent, listen.estimates):
        k = sample_from_msg(sample_msg(s, scenario.name))   # as the node does
        ref = core.update(k.t_ns, k.x, k.u, index=k.index)
        assert est.index == s.index
        assert np.array_equal(est.g, ref.G.ravel()) and np.array_equal(est.y, ref.y)
        assert est.samples_missed == ref.samples_missed
    assert listen.estimates[-1].samples_missed == 1


# ------------------------------------------------------------------ divergence
def _matched(graph, listen, procs) -> None:
    """Wait until the identifier's estimate publisher has matched the test's subscription.

    The plant simulator's ``wait_for_estimate_subscribers`` sees the test's subscription from
    the plant's side only; estimates are volatile, so any the identifier published before
    its own publisher matched the test's subscription would never reach the test.
    """
    assert graph.spin_until(lambda: listen.estimate_subscription.get_publisher_count() >= 1,
                            120.0), procs.log('identifier')


def test_divergence_is_an_error_in_diagnostics_and_nothing_non_finite_is_published(
        procs, graph, tmp_path):
    """ebf_transition_row1_two with fixed-step Hamming diverges; the guard catches it."""
    path = scenario_copy(tmp_path, 'ebf_transition_row1_two',
                         **{'identifier.integrator': 'hamming'})
    listen = Listener(graph)
    procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file', str(path)])
    _matched(graph, listen, procs)
    procs.start('plant_simulator', [exe('plant_simulator'), '--ros-args', '--params-file',
                                    str(path), '-p', 'mode:=fast',
                                    '-p', 'wait_for_estimate_subscribers:=2'])
    sim = procs.procs['plant_simulator']
    assert graph.spin_until(lambda: sim.poll() is not None, 240.0), 'run did not end'
    assert sim.returncode == 0, procs.log('plant_simulator')
    graph.spin_until(lambda: len(listen.raw) >= 10001, 120.0)
    graph.spin_until(lambda: any(d[0] == 2 for d in listen.diagnostics), 120.0)
    assert len(listen.estimates) == 10001
    for est in listen.estimates:
        for field in ('g', 'h', 'y', 'e', 'x_linear', 'e_linear', 'normalized_error'):
            assert np.isfinite(np.asarray(getattr(est, field))).all(), (est.index, field)
        assert math.isfinite(est.lyapunov)
    errors = [d for d in listen.diagnostics if d[0] == 2]        # DiagnosticStatus.ERROR
    assert errors, listen.diagnostics[-1]
    level, message, values = errors[0]
    index = int(values['last_divergence_index'])
    assert f'divergence at sample {index}' in message and 0 < index <= 10000
    assert int(values['divergences']) >= 1
    assert 'bound' in values['last_divergence']
    print(f'divergence guard: first report at sample {index}; '
          f'{listen.diagnostics[-1][2]["divergences"]} interventions in the run')


# ------------------------------------------------------------------ identifier restart
def test_identifier_killed_mid_run_resumes_from_its_last_estimate(procs, graph):
    """SIGKILL at a third of a fast run, start again: the run completes, G, H continue from
    the last published estimate (not G0), and the missed samples are reported.

    The test's own subscription may discover the new identifier's publisher late on a loaded
    machine and miss its first estimates, so continuity is checked by computation: the core
    resumed from the very estimate the plant simulator latched (recorded by the test) and fed
    the same samples reproduces, bit for bit, every estimate the new identifier published
    that the test received.
    """
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.conversions import estimate_from_msg
    from ebf_identifier.ros.conversions import sample_from_msg
    path = REPO / 'config' / 'ebf_sinusoid.yaml'
    scenario = load_scenario(path)
    total = scenario.samples_total
    listen = Listener(graph)
    samples: dict = {}
    resumes: list = []
    graph.node.create_subscription(PlantSample, topics.SAMPLE,
                                   lambda m: samples.setdefault(m.index, m), qos.STREAM_DEEP)
    graph.node.create_subscription(IdentifierEstimate, topics.RESUME, resumes.append,
                                   qos.LATCHED)
    ident_cmd = [exe('identifier'), '--ros-args', '--params-file', str(path)]
    procs.start('identifier', ident_cmd)
    _matched(graph, listen, procs)
    procs.start('plant_simulator', [exe('plant_simulator'), '--ros-args', '--params-file',
                                    str(path), '-p', 'mode:=fast',
                                    '-p', 'wait_for_estimate_subscribers:=2'])
    sim = procs.procs['plant_simulator']
    third = total // 3
    assert graph.spin_until(lambda: len(listen.raw) > third, 120.0), \
        procs.log('plant_simulator')
    procs.procs['identifier'].send_signal(signal.SIGKILL)
    procs.procs['identifier'].wait(60)
    killed_at = listen.last_index()
    # down until the simulator has noticed (the resume message) and samples trickle out
    assert graph.spin_until(lambda: resumes, 60.0), procs.log('plant_simulator')
    stalled_at = len(samples)
    assert graph.spin_until(lambda: len(samples) >= stalled_at + 3, 60.0), \
        procs.log('plant_simulator')
    procs.start('identifier-2', ident_cmd)
    assert graph.spin_until(lambda: sim.poll() is not None, 180.0), procs.log('plant_simulator')
    assert sim.returncode == 0, procs.log('plant_simulator')
    graph.spin_until(lambda: listen.last_index() >= total - 1 and len(samples) >= total, 120.0)

    log = procs.log('identifier-2')
    found = re.search(r'resumed from the estimate of sample (\d+) \(G, H continue\); first '
                      r'new sample (\d+): (\d+) samples missed', log)
    assert found, log
    resumed, first_new, missed = map(int, found.groups())
    # the first identifier's estimates end at the one resumed from, the new one's begin at
    # first_new (by index: on a loaded machine the first may have counted missed samples too)
    before = {e.index: e for e in listen.estimates if e.index <= resumed}
    after = [e for e in listen.estimates if e.index >= first_new]
    # It resumes from the last estimate the plant simulator received. The test saw
    # ``killed_at`` before the kill landed; the identifier may have published a few more, and
    # a SIGKILL between two deliveries can leave the plant simulator one behind this test.
    assert resumed in before and max(before) - 1 <= resumed, (resumed, killed_at, max(before))
    assert resumed >= killed_at - 1
    # the estimate resumed from is the one published: the latched copy equals it
    latched = [m for m in resumes if m.index == resumed]
    assert latched and latched[-1] == before[resumed]
    G0 = scenario.identifier.G0.ravel()
    assert np.abs(np.array(before[resumed].g) - G0).max() > 1e-6     # it had moved from G0
    # the missed samples are counted: everything between the two
    assert missed == first_new - resumed - 1 > 0
    assert after and after[-1].index == total - 1
    # the restart's gap is counted from the first new estimate on (more only if later gaps)
    counts = [e.samples_missed for e in after]
    assert counts == sorted(counts) and counts[0] >= missed, (counts[:3], missed)
    if after[0].index == first_new:
        assert counts[0] - before[resumed].samples_missed == missed, (counts[0], missed)
    assert all(e.index >= first_new for e in after)
    # continuity, by computation: resume the core exactly as the node does, feed it the
    # same samples, and compare with every estimate of the new identifier the test has
    a = estimate_from_msg(latched[-1])
    core = scenario.make_identifier()
    core.resume_from(a)
    seen = {e.index: e for e in after}
    checked = 0
    for k in range(first_new, total):
        s = sample_from_msg(samples[k])
        est = core.update(s.t_ns, s.x, s.u, index=s.index)
        if k == first_new:
            # the first new estimate starts from the resumed G, H (not G0)
            assert np.array_equal(est.G, a.G) and np.array_equal(est.H, a.H)
        if k in seen:
            assert np.array_equal(est.G.ravel(), np.array(seen[k].g)), k
            assert np.array_equal(est.y, np.array(seen[k].y)), k
            checked += 1
    # the test may match the new identifier late (a loaded machine: seconds), but from its
    # first estimate received on none is lost (a reliable reader deeper than the run), so
    # every one from there to the last was checked
    assert seen and checked == total - min(seen), (checked, min(seen), total)
    print(f'killed at estimate {killed_at}, resumed from {resumed}, first new sample '
          f'{first_new}: {missed} samples missed; {checked} estimates after the restart '
          f'reproduced bit for bit; plant simulator: '
          + ' | '.join(line.split(']: ')[-1] for line in procs.log('plant_simulator')
                       .splitlines() if 'trickled' in line or 'no estimate' in line))


# ------------------------------------------------------------------ plant envelope
@pytest.mark.parametrize('name, changes, reason', [
    ('spring_stiffness_step', {'program.amplitude': [1.0e6]}, r'is not finite'),
    ('ebf_transition_row1_two', {'program.target': [0.25288084, -11.33099914, 90.0]},
     r'delta_f = [\d.]+ deg outside the fit box'),
], ids=['spring_huge_step', 'ebf_absurd_flaps'])
def test_plant_leaving_its_envelope_fails_clearly(procs, graph, tmp_path, name, changes,
                                                  reason):
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier_msgs.msg import RunStatus
    from ebf_identifier.nodes import qos
    path = scenario_copy(tmp_path, name, **changes)
    listen = Listener(graph)
    samples = []
    graph.node.create_subscription(PlantSample, topics.SAMPLE, samples.append, qos.STREAM_DEEP)
    proc = subprocess.Popen([exe('plant_simulator'), '--ros-args', '--params-file', str(path),
                             '-p', 'mode:=realtime', '-p', 'settle_time:=0.2'],
                            env=procs.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    procs.procs['plant_simulator'] = proc
    assert graph.spin_until(lambda: proc.poll() is not None, 150.0)
    out, err = proc.communicate(timeout=60)
    graph.spin_until(lambda: listen.status is not None and
                     listen.status.state == RunStatus.FAILED, 120.0)
    assert proc.returncode == 1, err
    assert 'Traceback' not in out + err
    lines = [line for line in err.splitlines() if line.startswith('plant_simulator:')]
    assert len(lines) == 1 and re.search(reason, lines[0]), err
    assert listen.status.state == RunStatus.FAILED and re.search(reason, listen.status.message)
    for s in samples:
        assert np.isfinite(s.x).all() and np.isfinite(s.x_abs).all()
    print(lines[0])


# ------------------------------------------------------------------ recorder restart
def test_recorder_restarted_records_into_a_new_bag_and_keeps_the_first(procs, graph,
                                                                       tmp_path):
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.io.bag import BagError
    from ebf_identifier.io.bag import BagReader
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.conversions import sample_msg
    scenario = load_scenario('spring_stiffness_step')
    stream = iter(sample_stream(scenario, 2501))
    pub = graph.node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    root = tmp_path / 'run'
    root.mkdir()
    cmd = [sys.executable, '-m', 'ebf_identifier.nodes.recorder', '--ros-args',
           '-p', 'output:=bag', '-p', f'output_root:={root}', '-p', 'discovery_period:=0.1']

    def on_disk(bag) -> int:
        try:
            return BagReader(bag).message_count
        except BagError:
            return 0

    def record(name, bag, count):
        known = pub.get_subscription_count()      # a killed recorder's may linger
        procs.start(name, cmd)
        # its log, not the subscription count: a killed recorder's reader lingers in DDS
        assert graph.spin_until(lambda: f'recording {topics.SAMPLE}' in procs.log(name),
                                120.0), procs.log(name)
        assert graph.spin_until(lambda: pub.get_subscription_count() > known, 120.0)
        for _ in range(count):
            pub.publish(sample_msg(next(stream), scenario.name))
            graph.spin(0.002)
        # all of them written to the file (a chunk is flushed within its 1 s period)
        assert graph.spin_until(lambda: on_disk(bag) >= count, 60.0), procs.log(name)

    first = root / 'bag'
    record('recorder', first, 200)
    procs.procs['recorder'].send_signal(signal.SIGKILL)
    procs.procs['recorder'].wait(60)
    # Fast DDS (shared memory) may deliver nothing to a new reader until the killed reader's
    # participant lease has expired (up to ~20 s; docs/failure.md): wait for that
    assert graph.spin_until(lambda: pub.get_subscription_count() == 0, 120.0)
    snapshot = {p.name: p.read_bytes() for p in first.iterdir()}
    second = root / 'bag-2'
    record('recorder-2', second, 200)
    assert procs.stop('recorder-2') == 0, procs.log('recorder-2')
    assert 'recording into a new bag' in procs.log('recorder-2')
    # the first bag was not touched, and is recovered up to its last chunk
    assert {p.name: p.read_bytes() for p in first.iterdir()} == snapshot
    r1, r2 = BagReader(first), BagReader(second)
    assert r1.recovered and not r2.recovered
    n1 = sum(1 for _ in r1.messages(topics=[topics.SAMPLE]))
    n2 = sum(1 for _ in r2.messages(topics=[topics.SAMPLE]))
    assert n1 == 200 and n2 == 200, (n1, n2)
    print(f'first bag (killed): {n1} samples recovered; second bag: {n2}')


@pytest.mark.parametrize('output, make, message', [
    ('../escape', None, 'is not inside output_root'),
    ('link/bag', 'symlink', 'is not inside output_root'),
    ('bag', 'existing', 'already exists; refusing to overwrite'),
], ids=['dotdot', 'symlink', 'never_overwrite'])
def test_recorder_refuses_outputs_outside_its_root_and_never_overwrites(tmp_path, domain,
                                                                        output, make, message):
    root = tmp_path / 'root'
    root.mkdir()
    outside = tmp_path / 'outside'
    outside.mkdir()
    extra = []
    if make == 'symlink':
        (root / 'link').symlink_to(outside)
    if make == 'existing':
        (root / 'bag').mkdir()
        (root / 'bag' / 'keep.txt').write_text('mine')
        extra = ['-p', 'if_exists:=fail']
    out = subprocess.run([sys.executable, '-m', 'ebf_identifier.nodes.recorder', '--ros-args',
                          '-p', f'output:={output}', '-p', f'output_root:={root}', *extra],
                         capture_output=True, text=True, env=node_env(domain), timeout=60)
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr + out.stdout
    assert message in out.stderr
    assert list(outside.iterdir()) == []
    if make == 'existing':
        assert [p.name for p in (root / 'bag').iterdir()] == ['keep.txt']


# ------------------------------------------------------------------ bad files on the nodes
BAD_FILES = {
    'missing_file': (None, r'cannot start ROS|no such|not exist|failed'),
    'invalid_yaml': ('/**:\n  ros__parameters:\n    simulation: {dt: [0.01\n',
                     r'cannot start ROS'),
    'unknown_key': ({'identifier.colour': 'blue'}, r"unknown parameter\(s\) \['identifier.colour'\]"),
    'missing_key': ({'-identifier.C': None}, r'identifier.C: missing'),
    'wrong_type': ({'identifier.integrator': 4}, r'identifier.integrator'),
    'nan_gain': ({'identifier.Gamma': [0.0, 0.0, float('nan'), 0.0]},
                 r'identifier.Gamma: expected finite values'),
    'bad_limit': ({'identifier.limits.x_max': [-1.0]},
                  r'identifier.limits.x_max: expected values in \(0, '),
    # a misspelt sensor key is refused as offline, not run noise-free
    'unknown_sensor_key': ({'sensors.x_sgima': [0.1]},
                           r"unknown parameter\(s\) \['sensors.x_sgima'\]"),
}


@pytest.mark.parametrize('node', ['identifier', 'plant_simulator'])
@pytest.mark.parametrize('case', sorted(BAD_FILES))
def test_a_node_given_a_bad_file_exits_with_one_line(tmp_path, domain, node, case):
    content, message = BAD_FILES[case]
    path = tmp_path / 'bad.yaml'
    if isinstance(content, str):
        path.write_text(content)
    elif isinstance(content, dict):
        doc = yaml.safe_load((REPO / 'config' / 'spring_stiffness_step.yaml').read_text())
        params = doc['/**']['ros__parameters']
        for dotted, value in content.items():
            remove = dotted.startswith('-')
            *parents, last = dotted.lstrip('-').split('.')
            d = params
            for p in parents:
                d = d.setdefault(p, {})
            if remove:
                del d[last]
            else:
                d[last] = value
        path.write_text(yaml.safe_dump(doc))
    out = subprocess.run([exe(node), '--ros-args', '--params-file', str(path)],
                         capture_output=True, text=True, env=node_env(domain), timeout=60)
    assert out.returncode != 0
    assert 'Traceback' not in out.stderr + out.stdout, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith(f'{node}:')]
    assert len(lines) == 1 and re.search(message, lines[0]), out.stderr


@pytest.mark.parametrize('text, message', [
    (None, r'^identifier: invalid scenario: identifier.G0: empty: without a scenario there is '
           r'no linear model to start from; give the initial G \(16 values'),
    ('/**:\n  ros__parameters:\n    resume: true\n',
     r'no scenario \(plant.model, ...\) and no identifier.\* parameters'),
], ids=['identify_file_without_G0', 'no_identifier_parameters'])
def test_the_identifier_without_a_scenario_says_what_its_file_lacks(tmp_path, domain, text,
                                                                    message):
    # identify's file of the example starts from the fitted model: live there is none
    path = REPO / 'examples' / 'cart_pendulum_identifier.yaml'
    if text is not None:
        path = tmp_path / 'node_only.yaml'
        path.write_text(text)
    out = subprocess.run([exe('identifier'), '--ros-args', '--params-file', str(path)],
                         capture_output=True, text=True, env=node_env(domain), timeout=60)
    assert out.returncode == 2, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith('identifier:')]
    assert len(lines) == 1 and re.search(message, lines[0]), out.stderr


def test_a_plant_of_other_dimensions_is_an_error_and_its_samples_are_rejected(procs, graph):
    """The cart's identifier file (n, m = 4, 1 from C, Lambda) meets a spring (2, 1)."""
    from ebf_identifier_msgs.msg import PlantDescription
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.ros.conversions import description_msg
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.nodes import qos
    spring = load_scenario(REPO / 'config' / 'spring_stiffness_step.yaml')
    listen = Listener(graph)
    desc = graph.node.create_publisher(PlantDescription, topics.DESCRIPTION, qos.LATCHED)
    desc.publish(description_msg(spring, spring.make_plant()))
    pub = graph.node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file',
                               str(REPO / 'examples' / 'cart_pendulum_identifier_live.yaml')])
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0 and
                            desc.get_subscription_count() > 0 and listen.diagnostics, 120.0)
    pub.publish(sample_msg(sample_stream(spring, 1)[0], spring.name))
    assert graph.spin_until(lambda: listen.last_diag()[2].get('rejected_shape') == '1', 120.0)
    level, message, _ = listen.last_diag()
    assert level == 2 and "the plant 'spring_stiffness_step' has n, m = 2, 1" in message
    assert 'this identifier has 4, 1' in procs.log('identifier')


@pytest.mark.parametrize('node, arg, message', [
    ('plant_simulator', 'mode:=warp', r"mode: expected one of \['realtime', 'fast'\], got 'warp'"),
    ('plant_simulator', 'window:=0', r'window: expected 1 <= window <= 250, got 0'),
    ('plant_simulator', 'window:=eight', r'window: expected int'),
    ('identifier', 'resume_timeout:=-1.0', r'resume_timeout: expected 0.0 <= resume_timeout'),
    ('identifier', 'diagnostics_period:=fast', r'diagnostics_period: expected float'),
], ids=['mode', 'window_range', 'window_type', 'resume_timeout', 'diag_type'])
def test_a_bad_node_parameter_is_one_line(domain, node, arg, message):
    path = REPO / 'config' / 'spring_stiffness_step.yaml'
    out = subprocess.run([exe(node), '--ros-args', '--params-file', str(path), '-p', arg],
                         capture_output=True, text=True, env=node_env(domain), timeout=60)
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr + out.stdout, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith(f'{node}:')]
    assert len(lines) == 1 and re.search(message, lines[0]), out.stderr


# ------------------------------------------------------------------ load
@pytest.mark.slow
def test_identifier_under_ten_times_the_nominal_rate_survives_and_reports(procs, graph,
                                                                         tmp_path):
    """1 kHz (10x the EBF's 100 Hz) for 20 s from a publisher process: the node stays up and
    its diagnostics count what it could not keep up with. The memory bound is a benchmark
    (bench/bench_load.py); this test only prints the resident memory."""
    import psutil
    path = REPO / 'config' / 'ebf_sinusoid.yaml'
    listen = Listener(graph)
    ident = procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file',
                                       str(path)])
    seconds = 20.0
    report = tmp_path / 'publisher.json'
    pub = procs.start('publisher', [sys.executable, str(REPO / 'bench' / 'bench_load.py'),
                                    'publish', '--rate', '1000', '--seconds', str(seconds),
                                    '--scenario', str(path), '--report', str(report)])
    rss = []
    while pub.poll() is None:   # memory about once a second until the publisher has finished
        graph.spin_until(lambda: pub.poll() is not None, 1.0)
        rss.append(psutil.Process(ident.pid).memory_info().rss)
    assert pub.returncode == 0, procs.log('publisher')
    import json
    sent = json.loads(report.read_text())

    def accounted() -> bool:   # diagnostics that count every sample sent (in or missed)
        values = listen.last_diag()[2]
        return bool(values) and (int(values['samples_in']) + int(values['samples_missed'])
                                 >= sent['published'] - 5)

    assert graph.spin_until(accounted, 60.0), (sent, listen.last_diag())
    assert ident.poll() is None, procs.log('identifier')   # still up
    level, message, values = listen.last_diag()
    samples_in = int(values['samples_in'])
    missed = int(values['samples_missed'])
    assert int(values['estimates_out']) == samples_in - int(values['rejected'])
    if missed:
        assert level == 1 and 'missed' in message                    # WARN
    print(f'load: {sent["published"]} samples at {sent["rate_achieved"]:.0f} Hz in '
          f'{sent["elapsed"]:.1f} s; identifier: in {samples_in}, missed {missed}, '
          f'lag max {values["lag_max_run_ms"]} ms; RSS '
          f'{rss[min(4, len(rss) - 1)] / 2**20:.1f} MiB at 5 s, {rss[-1] / 2**20:.1f} MiB at end')
