"""The recorder as a real process on a real graph: a publisher process, SIGINT/SIGTERM/SIGKILL.

The publisher publishes bytes from serialize_message() (``publish(bytes)`` -> publish_raw) and
logs each one, so the bag can be compared byte for byte with what went on the wire.
"""

from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time
from typing import Callable

import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagError
from ebf_identifier.io.bag import BagReader
from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import wait_until

PUBLISHER = textwrap.dedent('''
    """Publish N PlantSamples (STREAM QoS) and one latched PlantDescription, log their bytes."""
    import sys
    import time

    import rclpy
    from rclpy.serialization import serialize_message

    from ebf_identifier.io import topics
    from ebf_identifier.nodes.qos import LATCHED, STREAM
    from ebf_identifier_msgs.msg import PlantDescription, PlantSample

    count, rate, log = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
    rclpy.init()
    node = rclpy.create_node('test_publisher')
    samples = node.create_publisher(PlantSample, topics.SAMPLE, STREAM)
    described = node.create_publisher(PlantDescription, topics.DESCRIPTION, LATCHED)
    description = PlantDescription(scenario='spring_step', plant='spring', n=2, m=1,
                                   dt=0.01, scenario_yaml='/**:\\n  ros__parameters:\\n'
                                   '    scenario: spring_step\\n')
    with open(log, 'w') as out:
        data = serialize_message(description)
        described.publish(data)
        out.write(f'{topics.DESCRIPTION} {data.hex()}\\n')
        out.flush()
        while samples.get_subscription_count() == 0:   # the recorder has matched
            rclpy.spin_once(node, timeout_sec=0.05)
        print('matched', flush=True)
        for i in range(count):
            msg = PlantSample(index=i, x=[0.001 * i, -0.5], u=[1.0], x_abs=[100.0, 0.5],
                              u_abs=[2.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = i // 100, (i % 100) * 10**7
            msg.header.frame_id = 'spring_step'
            data = serialize_message(msg)
            samples.publish(data)
            out.write(f'{topics.SAMPLE} {data.hex()}\\n')
            out.flush()
            rclpy.spin_once(node, timeout_sec=1.0 / rate)   # paces the stream, no waiting
    print('done', flush=True)
    while rclpy.ok():  # keep the latched description available until killed
        rclpy.spin_once(node, timeout_sec=0.1)
''')


def spin_until(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    """Wait until ``predicate`` holds; ``timeout`` only bounds a hang (the test then fails)."""
    if not wait_until(predicate, timeout, interval=0.1):
        pytest.fail(f'no {what} after {timeout} s')


def _readable_count(bag_dir: Path) -> int:
    """Messages on disk so far (the recorder is still running: read as a recovery)."""
    try:
        return BagReader(bag_dir).message_count
    except BagError:
        return 0


def _on_the_wire(data: bytes) -> bytes:
    """What a subscriber receives for published bytes: Fast DDS pads the payload to 4 bytes.

    serialize_message() returns rmw_fastrtps' estimated length, which is not always a multiple
    of 4 (the PlantDescription here is 179 bytes, received as 180); rosbag2 records the same.
    """
    return data + b'\x00' * (-len(data) % 4)


def _published(log: Path) -> dict:
    out: dict[str, list] = {}
    for line in log.read_text().splitlines():
        topic, data = line.split(' ')
        out.setdefault(topic, []).append(bytes.fromhex(data))
    return out


pytestmark = pytest.mark.integration


@pytest.fixture
def start(tmp_path, domain):
    """A process starter on this test's domain; teardown kills them all."""
    procs: list = []
    env = node_env(domain, pythonpath=[REPO])      # runs tests.integration.peer_publisher

    def start(*args: str, stdout=subprocess.DEVNULL) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, *args], env=env, cwd=tmp_path,
                                stdout=stdout, stderr=subprocess.PIPE, text=True)
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=60)
        for stream in (proc.stdout, proc.stderr):
            if stream:
                stream.close()


def _start_graph(start, tmp_path: Path, count: int, rate: float):
    script = tmp_path / 'publisher.py'
    script.write_text(PUBLISHER)
    bag_dir = tmp_path / 'bags' / 'run1'
    recorder = start('-m', 'ebf_identifier.nodes.recorder', '--ros-args',
                     '-p', f'output:={bag_dir}')
    publisher = start(str(script), str(count), str(rate), str(tmp_path / 'published.log'),
                      stdout=subprocess.PIPE)
    return recorder, publisher, bag_dir


def _wait_line(proc: subprocess.Popen, expected: str) -> None:
    """Read the process's output until it prints ``expected``; fail if it exits first."""
    for line in proc.stdout:   # blocks until a line or EOF: a hung peer is pytest's timeout
        if line.strip() == expected:
            return
    proc.wait()
    pytest.fail(f'publisher exited ({proc.returncode}) without printing {expected!r}: '
                f'{proc.stderr.read()[-2000:]}')


@pytest.mark.parametrize('stop', [signal.SIGINT, signal.SIGTERM], ids=['sigint', 'sigterm'])
def test_recorder_records_every_sample_byte_identical(start, tmp_path, stop):
    count = 300
    recorder, publisher, bag_dir = _start_graph(start, tmp_path, count, rate=100.0)
    _wait_line(publisher, 'matched')
    _wait_line(publisher, 'done')
    spin_until(lambda: _readable_count(bag_dir) >= count + 1, timeout=120.0,
               what=f'{count + 1} messages on disk')
    recorder.send_signal(stop)
    assert recorder.wait(timeout=60) == 0, recorder.stderr.read()[-3000:]
    closed_at = time.time_ns()   # after every receive: an ordering bound, not a speed claim
    log = recorder.stderr.read()
    assert f'bag {bag_dir}: {count + 1} messages' in log, log

    published = _published(tmp_path / 'published.log')
    reader = BagReader(bag_dir)
    assert not reader.recovered and (bag_dir / 'metadata.yaml').is_file()
    counts = {t.name: t.count for t in reader.topics()}
    assert counts == {topics.SAMPLE: count, topics.DESCRIPTION: 1}
    got = {}
    for message in reader.messages():
        got.setdefault(message.topic, []).append(message)
    assert [m.data for m in got[topics.SAMPLE]] == published[topics.SAMPLE]  # 4-aligned
    assert [m.data for m in got[topics.DESCRIPTION]] == [
        _on_the_wire(d) for d in published[topics.DESCRIPTION]]
    for m in got[topics.SAMPLE]:
        assert 0 < m.publish_time <= m.log_time < closed_at    # sent, then received
    (sample,) = [t for t in reader.topics() if t.name == topics.SAMPLE]
    assert sample.type == 'ebf_identifier_msgs/msg/PlantSample'
    assert sample.type_hash.startswith('RIHS01_')
    assert [(p['history'], p['depth'], p['reliability'], p['durability'])
            for p in sample.offered_qos] == [('unknown', 0, 'reliable', 'volatile')]
    (desc,) = [t for t in reader.topics() if t.name == topics.DESCRIPTION]
    assert desc.offered_qos[0]['durability'] == 'transient_local'
    custom = reader.custom_data()
    assert custom['scenario_name'] == 'spring_step'
    assert custom['scenario_yaml'].startswith('/**:\n  ros__parameters:')

    from rclpy.serialization import deserialize_message
    from ebf_identifier_msgs.msg import PlantSample
    indexes = [deserialize_message(m.data, PlantSample).index for m in got[topics.SAMPLE]]
    assert indexes == list(range(count))


def test_recorder_killed_with_sigkill_leaves_a_recoverable_bag(start, tmp_path):
    recorder, publisher, bag_dir = _start_graph(start, tmp_path, count=5000, rate=100.0)
    _wait_line(publisher, 'matched')
    spin_until(lambda: _readable_count(bag_dir) >= 150, timeout=60,
               what='150 messages on disk')
    recorder.send_signal(signal.SIGKILL)
    recorder.wait(timeout=60)
    published = _published(tmp_path / 'published.log')
    publisher.kill()

    assert not (bag_dir / 'metadata.yaml').exists()
    reader = BagReader(bag_dir)
    assert reader.recovered
    samples = [m.data for m in reader.messages(topics=[topics.SAMPLE])]
    assert 0 < len(samples) <= len(published[topics.SAMPLE])
    assert reader.recovered_messages == len(samples) + 1  # + the description
    assert samples == [_on_the_wire(d) for d in published[topics.SAMPLE][:len(samples)]]
    assert reader.custom_data()['scenario_name'] == 'spring_step'
    result = subprocess.run([sys.executable, '-m', 'ebf_identifier', 'info', str(bag_dir)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert f'Recovered:         {reader.recovered_messages} messages' in result.stdout


def test_a_publisher_joining_later_is_read_back_by_rosbags(start, tmp_path, graph):
    """Two publishers of one topic, the second a process that joins once the topic is
    recorded: rosbags' Reader on the bag folder returns the messages of both (it returns none
    of a channel whose QoS differs from metadata.yaml's)."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import String
    import yaml
    from ebf_identifier.io.bag.qos_yaml import parse_profiles
    from tests.integration.peer_publisher import STREAM
    topic, count = '/test/late', 20
    bag_dir = tmp_path / 'late'
    recorder = start('-m', 'ebf_identifier.nodes.recorder', '--ros-args',
                     '-p', f'output:={bag_dir}', '-p', f'topics:=[{topic}]')
    first = graph.node.create_publisher(String, topic, STREAM)
    assert graph.spin_until(lambda: first.get_subscription_count() > 0, 60)
    for i in range(count):
        first.publish(String(data=f'first {i}'))
    peer = start('-m', 'tests.integration.peer_publisher', 'stream', topic, str(count),
                 stdout=subprocess.PIPE)
    _wait_line(peer, 'done')
    spin_until(lambda: _readable_count(bag_dir) >= 2 * count, 60, f'{2 * count} messages')
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=60) == 0, recorder.stderr.read()[-3000:]
    assert '2 publisher(s)' in recorder.stderr.read()   # it saw the second one join

    meta = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())
    (entry,) = meta['rosbag2_bagfile_information']['topics_with_message_count']
    (channel,) = [t for t in BagReader(bag_dir).topics() if t.name == topic]
    assert parse_profiles(entry['topic_metadata']['offered_qos_profiles']) == channel.offered_qos
    with Reader(bag_dir) as reader:
        (connection,) = [c for c in reader.connections if c.topic == topic]
        got = [deserialize_message(data, String).data
               for _, _, data in reader.messages(connections=[connection])]
    assert sorted(got) == sorted([f'first {i}' for i in range(count)]
                                 + [f'peer {i}' for i in range(count)])


def test_record_started_before_a_run_has_every_sample_and_estimate(start, tmp_path, domain):
    """``ebf_identifier record`` first (its own process), then a run without its own recorder:
    the bag holds every sample and every estimate of the run, from index 0 on."""
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.graph.orchestrate import run_scenario
    bag_dir = tmp_path / 'first'
    recorder = start('-m', 'ebf_identifier', 'record', str(bag_dir))
    lines: list = []

    def started() -> bool:   # the recorder logs 'recording to' once subscribed
        lines.append(recorder.stderr.readline())
        return 'recording to' in lines[-1] or recorder.poll() is not None

    spin_until(started, 60, 'recorder start')
    assert recorder.poll() is None, ''.join(lines)
    run_scenario('spring_stiffness_step', mode='fast', out_root=tmp_path / 'runs',
                 domain_id=domain, record=False, echo=lambda *a: None)
    total = load_scenario('spring_stiffness_step').samples_total
    spin_until(lambda: _readable_count(bag_dir) >= 2 * total, 120, f'{2 * total} messages')
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=60) == 0, recorder.stderr.read()[-3000:]
    reader = BagReader(bag_dir)
    samples = [deserialize_message(m.data, PlantSample).index
               for m in reader.messages(topics=[topics.SAMPLE])]
    estimates = [deserialize_message(m.data, IdentifierEstimate).index
                 for m in reader.messages(topics=[topics.ESTIMATE])]
    assert sorted(samples) == list(range(total))
    assert sorted(estimates) == list(range(total))
    assert reader.custom_data()['scenario_name'] == 'spring_stiffness_step'
