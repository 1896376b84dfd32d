"""The replayer as a process on a real graph, replaying a bag recorded from a real run.

One run of ``spring_stiffness_step`` (fast mode, recorded) per module; then:

- fast mode drives a fresh identifier process to the live run's estimates, bit for bit;
- timed mode publishes every recorded message byte for byte, none before its recorded time
  (divided by ``rate``) after the start, and ``rate`` scales that schedule;
- a topic whose type is not installed is skipped with a warning, the rest replayed.

Domains: from the suite's allocator (ebf_identifier/graph/harness.py), one for the recording run
and one per test.
"""

import time

import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from tests.integration.helpers import envelope_left_for_good
from tests.integration.helpers import message_fields
from ebf_identifier.graph.harness import python
from tests.integration.helpers import recorded_run

pytestmark = pytest.mark.integration


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, module_domain):
    """A real recorded run (RunResult)."""
    return recorded_run(tmp_path_factory.mktemp('runs'), module_domain)


def _recorded(bag, topic):
    return [m.data for m in BagReader(bag).messages(topics=[topic])]


class _Received(list):
    """``(bytes, source timestamp in ns)`` per message, and the subscription collecting them."""

    subscription = None


def _raw_subscriber(graph, topic, type_name, latched=False):
    """A raw subscription collecting ``(bytes, source timestamp in ns)``: the publish time."""
    from ebf_identifier.nodes.typesupport import message_class
    from ebf_identifier.nodes.qos import KEEP_EVERYTHING_DEPTH
    from ebf_identifier.nodes.typesupport import qos_profile
    got = _Received()
    got.subscription = graph.node.create_subscription(
        message_class(type_name), topic,
        lambda data, info: got.append((data, int(info['source_timestamp']))),
        qos_profile('reliable', 'transient_local' if latched else 'volatile',
                    KEEP_EVERYTHING_DEPTH), raw=True)
    return got


def _replayer(procs, *params):
    argv = ['-m', 'ebf_identifier.nodes.replayer', '--ros-args']
    for p in params:
        argv += ['-p', p]
    return procs.start('replayer', python(*argv))


def test_fast_replay_drives_a_fresh_identifier_to_the_live_estimates(recorded, procs, graph):
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from rclpy.serialization import deserialize_message
    recorded_estimates = _recorded(recorded.bag, topics.ESTIMATE)
    assert len(recorded_estimates) == len(_recorded(recorded.bag, topics.SAMPLE)) > 0
    estimates = _raw_subscriber(graph, topics.ESTIMATE,
                                'ebf_identifier_msgs/msg/IdentifierEstimate')
    samples = _raw_subscriber(graph, topics.SAMPLE, 'ebf_identifier_msgs/msg/PlantSample')
    procs.start('identifier', python('-m', 'ebf_identifier.nodes.identifier', '--ros-args',
                                     '--params-file', str(recorded.run_dir / 'scenario.yaml')))
    # the estimates are volatile: none published before this test's subscription has matched
    # the identifier's publisher would reach it (on a loaded machine that takes seconds)
    assert graph.spin_until(lambda: estimates.subscription.get_publisher_count() >= 1, 120), \
        procs.log('identifier')
    # subscribers of the samples: the identifier and this test
    rep = _replayer(procs, f'bag:={recorded.bag}', 'mode:=fast', 'wait_for_subscribers:=2',
                    'settle_time:=1.0')
    done = graph.spin_until(
        lambda: rep.poll() is not None and len(estimates) >= len(recorded_estimates), 240)
    assert rep.poll() == 0, procs.log('replayer')
    assert done, f'{len(estimates)}/{len(recorded_estimates)} estimates'
    assert 'exclude_estimates' in procs.log('replayer')
    # nothing lost, nothing duplicated, every sample published exactly as recorded
    assert [d for d, _ in samples] == _recorded(recorded.bag, topics.SAMPLE)
    live = [message_fields(deserialize_message(d, IdentifierEstimate)) for d in recorded_estimates]
    again = [message_fields(deserialize_message(d, IdentifierEstimate)) for d, _ in estimates]
    assert [e['index'] for e in again] == [e['index'] for e in live]
    for old, new in zip(live, again):
        assert new == old, f'estimate {old["index"]} differs'


def _never_early(got, log_times, t0: int, started_after: int, rate: float) -> None:
    """Every message was published no sooner than its recorded offset / rate after the start.

    ``log_times`` are the messages' recorded times, ``t0`` that of the first message replayed.
    ``started_after`` (system clock, ns) is a time before which the replayer cannot have
    started: it waits for the test's subscription, created after it (and after the replayer
    has logged that it is up, so that the bound is close). The schedule runs on the
    steady clock, publish times on the system clock: they may drift apart by 0.1 % (NTP slews
    at most 0.05 %). A load only makes messages later, so this holds on any machine.
    """
    for (_, published), logged in zip(got, log_times):
        due = (logged - t0) / rate
        assert published >= started_after + due - due / 1000, (
            (published - started_after) * 1e-9, due * 1e-9)


def test_timed_replay_is_byte_identical_and_never_early(recorded, procs, graph):
    reader = BagReader(recorded.bag)
    infos = {t.name: t for t in reader.topics()}
    assert set(infos) == set(topics.RECORDED)
    rep = _replayer(procs, f'bag:={recorded.bag}', 'rate:=2.0', 'wait_for_subscribers:=1')
    assert graph.spin_until(lambda: 'replaying' in procs.log('replayer'), 60), \
        procs.log('replayer')
    started_after = time.time_ns()   # the replayer waits for the sample subscription below
    got = {name: _raw_subscriber(graph, name, info.type, latched=any(
        q['durability'] == 'transient_local' for q in info.offered_qos))
        for name, info in infos.items()}
    graph.spin_until(lambda: rep.poll() is not None
                     and all(len(got[t]) >= infos[t].count for t in infos), 120)
    assert rep.poll() == 0, procs.log('replayer')
    for name in infos:  # the estimates too: timed mode republishes them
        assert [d for d, _ in got[name]] == _recorded(recorded.bag, name), name
    log_times = {m.topic: [] for m in reader.messages()}
    for m in reader.messages():
        log_times[m.topic].append(m.log_time)
    t0 = min(min(v) for v in log_times.values())   # the first message replayed
    assert (max(log_times[topics.SAMPLE]) - t0) * 1e-9 > 1.0
    for name in (topics.SAMPLE, topics.ESTIMATE):
        _never_early(got[name], log_times[name], t0, started_after, 2.0)


def test_timed_replay_rate_scales_the_recorded_timing(tmp_path, procs, graph):
    """rate 0.5 stretches a 4 s recording to 8 s: no message before twice its recorded
    offset. Replaying at the recorded pace (rate ignored), or at 2x, publishes the last
    messages early, and fails."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    bag = tmp_path / 'paced'
    sent, log_times = [], []
    with BagWriter(bag) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String', [])
        for i in range(41):
            log_times.append(1_700_000_000_000_000_000 + i * 100_000_000)   # every 0.1 s
            sent.append(serialize_message(String(data=f'tick {i:02d}')))
            writer.write('/chatter', sent[-1], log_times[-1], log_times[-1])
    rep = _replayer(procs, f'bag:={bag}', 'rate:=0.5', 'wait_for_subscribers:=1')
    assert graph.spin_until(lambda: 'replaying' in procs.log('replayer'), 60), \
        procs.log('replayer')
    started_after = time.time_ns()   # the replayer waits for this subscription
    got = _raw_subscriber(graph, '/chatter', 'std_msgs/msg/String')
    graph.spin_until(lambda: rep.poll() is not None and len(got) >= len(sent), 60)
    assert rep.poll() == 0, procs.log('replayer')
    assert [d for d, _ in got] == sent
    _never_early(got, log_times, log_times[0], started_after, 0.5)


def test_topic_of_a_type_not_installed_is_skipped_with_a_warning(tmp_path, procs, graph):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    bag = tmp_path / 'mixed'
    with BagWriter(bag) as writer:
        writer.add_topic('/fake', 'nonexistent_msgs/msg/Foo', [], type_hash='',
                         definition=('ros2msg', 'int32 a\n'))
        writer.add_topic('/chatter', 'std_msgs/msg/String', [])
        sent = []
        for i in range(5):
            t = 1_700_000_000_000_000_000 + i * 10_000_000
            writer.write('/fake', b'\x00\x01\x00\x00' + i.to_bytes(4, 'little'), t, t)
            sent.append(serialize_message(String(data=f'hello {i}')))
            writer.write('/chatter', sent[-1], t + 1, t + 1)
    got = _raw_subscriber(graph, '/chatter', 'std_msgs/msg/String')
    rep = _replayer(procs, f'bag:={bag}', 'wait_for_subscribers:=1')
    graph.spin_until(lambda: rep.poll() is not None and len(got) >= 5, 60)
    log = procs.log('replayer')
    assert rep.poll() == 0, log
    assert [d for d, _ in got] == sent
    warning = next(line for line in log.splitlines() if 'WARN' in line and '/fake' in line)
    assert 'nonexistent_msgs/msg/Foo' in warning and 'not installed' in warning


def test_fast_replay_into_an_identifier_that_rejects_the_bags_end_finishes(recorded, procs,
                                                                          graph, tmp_path):
    """The identifier's envelope (identifier.limits.x_max) is one the bag's samples leave
    from a point on, to the last sample: many times the replayer's window of 8. Their
    rejections (``/ebf/identifier/rejected``) acknowledge them, so the replay runs to the end
    and exits 0 (acknowledged by estimates alone, it stopped at the first full window and
    failed after its ack timeout), with estimates for exactly the samples before.

    The bag also holds a recorded rejection of every sample (of the run's id): in fast mode
    they are not replayed (``exclude_estimates``), as the recorded estimates are not, so the
    only acknowledgements are the live identifier's."""
    import numpy as np
    import yaml
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier_msgs.msg import SampleRejection
    from rclpy.serialization import deserialize_message
    from rclpy.serialization import serialize_message
    from ebf_identifier.nodes import qos
    reader = BagReader(recorded.bag)
    bag = tmp_path / 'with_rejections'
    with BagWriter(bag) as writer:
        for info in reader.topics():
            writer.add_topic(info.name, info.type, info.offered_qos)
        writer.add_topic(topics.REJECTED, 'ebf_identifier_msgs/msg/SampleRejection')
        for m in reader.messages():
            writer.write(m.topic, bytes(m.data), m.log_time, m.publish_time)
            if m.topic == topics.SAMPLE:
                sample = deserialize_message(bytes(m.data), PlantSample)
                fake = SampleRejection(index=sample.index, run_id=sample.run_id,
                                       reason='recorded', message='a recorded rejection')
                writer.write(topics.REJECTED, serialize_message(fake), m.log_time + 1,
                             m.log_time + 1)
    X = np.array([deserialize_message(d, PlantSample).x
                  for d in _recorded(recorded.bag, topics.SAMPLE)])
    x_max, bad = envelope_left_for_good(X)
    doc = yaml.safe_load((recorded.run_dir / 'scenario.yaml').read_text())
    params = doc['/**']['ros__parameters']
    params.setdefault('identifier', {}).setdefault('limits', {})['x_max'] = x_max
    path = tmp_path / 'tight.yaml'
    path.write_text(yaml.safe_dump(doc))
    estimates = _raw_subscriber(graph, topics.ESTIMATE,
                                'ebf_identifier_msgs/msg/IdentifierEstimate')
    rejections = []
    graph.node.create_subscription(SampleRejection, topics.REJECTED, rejections.append,
                                   qos.STREAM_DEEP)
    procs.start('identifier', python('-m', 'ebf_identifier.nodes.identifier', '--ros-args',
                                     '--params-file', str(path)))
    assert graph.spin_until(lambda: estimates.subscription.get_publisher_count() >= 1, 120), \
        procs.log('identifier')
    rep = _replayer(procs, f'bag:={bag}', 'mode:=fast', 'wait_for_subscribers:=1',
                    'settle_time:=1.0')
    assert graph.spin_until(lambda: rep.poll() is not None, 240), procs.log('replayer')
    log = procs.log('replayer')
    assert rep.poll() == 0, log
    assert f'not replaying {topics.REJECTED} (exclude_estimates)' in log
    assert f'; {len(bad)} samples rejected by the identifier' in log
    assert graph.spin_until(lambda: len(estimates) >= bad[0] and len(rejections) >= len(bad),
                            60), (len(estimates), len(rejections))
    assert [deserialize_message(d, IdentifierEstimate).index for d, _ in estimates] == list(
        range(bad[0]))
    assert [(r.index, r.reason) for r in rejections] == [(int(k), 'envelope') for k in bad]
