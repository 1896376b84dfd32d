"""Benchmark of the recorder path (not a test): throughput and bag size, against baselines.

Run: ``tools/env.sh python bench/bench_recorder.py [--messages N] [--skip-live]``

Everything is measured in this run, on the same bytes: the ``/ebf/identifier/estimate``
messages of a real 100 s ``ebf_sinusoid`` run (fast mode, recorded by the recorder node).

1. In-process writing: the project's :class:`~ebf_identifier.io.bag.BagWriter` against a bare
   ``mcap.writer.Writer`` (same chunk size, compression, indexes and CRCs), in msg/s and
   bytes per message, zstd and uncompressed. Ratio = BagWriter / bare.
2. Live: the recorder node (a process) fed by a publisher process publishing the same bytes
   at a fixed rate (1000 and 4000 msg/s; the runs make 200); the baseline is a bare raw
   subscription in this process on the same stream (what rclpy delivers at all). The counts
   say who kept up; ratio = recorder / bare subscription receive rate.
3. Bag size of the 100 s run: as recorded (zstd) and rewritten with
   ``BagWriter(compression='none')``.

Domains 97 (the run) and 98 (the live measurement), localhost discovery.
"""

import argparse
import os
from pathlib import Path
import sys
import tempfile
import textwrap
import time

from mcap.writer import CompressionType
from mcap.writer import IndexType
from mcap.writer import Writer

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.io.bag.writer import DEFAULT_CHUNK_SIZE
import benchdoc

RUN_DOMAIN, LIVE_DOMAIN = 97, 98
ESTIMATE_TYPE = 'ebf_identifier_msgs/msg/IdentifierEstimate'

PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from ebf_identifier.io.bag import BagReader
    from ebf_identifier.nodes.qos import STREAM
    from ebf_identifier_msgs.msg import IdentifierEstimate
    bag, count, rate, subscribers = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), \
        int(sys.argv[4])
    data = [m.data for m in BagReader(bag).messages(topics=['/ebf/identifier/estimate'])]
    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    pub = node.create_publisher(IdentifierEstimate, '/ebf/identifier/estimate', STREAM)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < subscribers and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(1.0)
    t0 = time.monotonic()
    for i in range(count):
        while time.monotonic() < t0 + i / rate:   # paced: rate msg/s, no drift
            time.sleep(0.0002)
        pub.publish(data[i % len(data)])
    print(f'published {count} in {time.monotonic() - t0:.3f} s', flush=True)
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()
''')


def real_run(tmp: Path) -> Path:
    """The bag of a real 100 s ebf_sinusoid run (fast mode)."""
    from ebf_identifier.graph.orchestrate import RunFailed
    from ebf_identifier.graph.orchestrate import run_scenario
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    for attempt in (1, 2):  # the recorder may exit 1 on SIGINT (an rclpy shutdown race)
        try:
            return run_scenario('ebf_sinusoid', mode='fast', out_root=tmp / f'run{attempt}',
                                domain_id=RUN_DOMAIN, echo=lambda *a: None).bag
        except RunFailed as exc:
            if attempt == 2:
                raise
            print(f'run failed, once more: {str(exc).splitlines()[0]}', file=sys.stderr)
    raise AssertionError('unreachable')


def write_bare(path: Path, data: list, compression: str) -> float:
    """Bare mcap Writer: one schema, one channel, the messages; returns seconds."""
    t0 = time.perf_counter()
    with open(path, 'wb') as fh:
        w = Writer(fh, chunk_size=DEFAULT_CHUNK_SIZE,
                   compression=(CompressionType.ZSTD if compression == 'zstd'
                                else CompressionType.NONE),
                   index_types=IndexType.ALL, enable_crcs=True)
        w.start(profile='ros2', library='bench')
        sid = w.register_schema(name=ESTIMATE_TYPE, encoding='ros2msg', data=b'')
        cid = w.register_channel(topic=topics.ESTIMATE, message_encoding='cdr', schema_id=sid)
        for i, d in enumerate(data):
            w.add_message(channel_id=cid, log_time=i * 10_000_000, data=d,
                          publish_time=i * 10_000_000, sequence=0)
        w.finish()
    return time.perf_counter() - t0


def write_project(path: Path, data: list, compression: str, info) -> float:
    """The project's BagWriter, the same messages; returns seconds."""
    t0 = time.perf_counter()
    with BagWriter(path, compression=compression) as w:
        w.add_topic(topics.ESTIMATE, ESTIMATE_TYPE, info.offered_qos, type_hash=info.type_hash)
        for i, d in enumerate(data):
            w.write(topics.ESTIMATE, d, i * 10_000_000, i * 10_000_000)
    return time.perf_counter() - t0


def _size(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob('*.mcap')) if path.is_dir() \
        else path.stat().st_size


def in_process(tmp: Path, bag: Path, count: int) -> list:
    reader = BagReader(bag)
    info = next(t for t in reader.topics() if t.name == topics.ESTIMATE)
    base = [m.data for m in reader.messages(topics=[topics.ESTIMATE])]
    data = [base[i % len(base)] for i in range(count)]
    rows = []
    for compression in ('zstd', 'none'):
        best = {}
        for rep in range(3):  # best of 3 against noise
            s_bare = write_bare(tmp / f'bare-{compression}-{rep}.mcap', data, compression)
            s_proj = write_project(tmp / f'proj-{compression}-{rep}', data, compression, info)
            best['bare'] = min(best.get('bare', 1e9), s_bare)
            best['proj'] = min(best.get('proj', 1e9), s_proj)
        bare_size = _size(tmp / f'bare-{compression}-0.mcap')
        proj_size = _size(tmp / f'proj-{compression}-0')
        rows.append((f'in-process, {compression}', 'bare mcap Writer', count / best['bare'],
                     bare_size / count, None))
        rows.append(('', 'BagWriter', count / best['proj'], proj_size / count,
                     (count / best['proj']) / (count / best['bare'])))
    return rows


def live(tmp: Path, bag: Path, count: int, rate: float) -> list:
    """Recorder process and a bare raw subscription, fed by one publisher process at ``rate``.

    Reliable KEEP_LAST 1000 on both sides: a reader that falls more than 1000 messages behind
    loses the oldest, so the received fraction says whether it keeps up at that rate.
    """
    from ebf_identifier.graph.harness import node_env
    from ebf_identifier.graph.harness import Processes
    from ebf_identifier.graph.harness import RclpyGraph
    from ebf_identifier.nodes.qos import STREAM
    from ebf_identifier_msgs.msg import IdentifierEstimate
    out = tmp / f'live-{rate:.0f}'
    procs = Processes(tmp, node_env(LIVE_DOMAIN))
    procs.start(f'recorder-{rate:.0f}', [
        sys.executable, '-m', 'ebf_identifier.nodes.recorder', '--ros-args',
        '-p', f'output:={out}', '-p', f'topics:=[{topics.ESTIMATE}]',
        '-p', 'discovery_period:=0.1'])
    graph = RclpyGraph(LIVE_DOMAIN, 'bench_bare_subscriber')
    got = []
    graph.node.create_subscription(IdentifierEstimate, topics.ESTIMATE,
                                   lambda d: got.append(time.monotonic()), STREAM, raw=True)
    name = f'publisher-{rate:.0f}'
    try:
        publisher = procs.start(name, [sys.executable, '-c', PUBLISHER, str(bag), str(count),
                                       str(rate), '2'])
        while publisher.poll() is None:
            graph.spin(0.05)
        published = procs.log(name).strip()
        for _ in range(20):
            graph.spin(0.05)
    finally:
        procs.close()            # the publisher (if still running), then the recorder
        graph.close()
    times = [m.log_time for m in BagReader(out).messages()]
    rec_rate = (len(times) - 1) / ((times[-1] - times[0]) * 1e-9) if len(times) > 1 else 0.0
    bare_rate = (len(got) - 1) / (got[-1] - got[0]) if len(got) > 1 else 0.0
    print(f'live: {published}; bare subscription got {len(got)}, recorder {len(times)}',
          file=sys.stderr)
    return [(f'live, published {rate:.0f}/s', f'bare raw subscription ({len(got)}/{count} '
             'recv)', bare_rate, None, None),
            ('', f'recorder node ({len(times)}/{count} recorded)', rec_rate,
             _size(out) / max(len(times), 1), rec_rate / bare_rate if bare_rate else None)]


def sizes(tmp: Path, bag: Path) -> list:
    reader = BagReader(bag)
    defs = reader.definitions()
    plain = tmp / 'uncompressed'
    with BagWriter(plain, compression='none', custom_data=reader.custom_data()) as w:
        for t in reader.topics():
            w.add_topic(t.name, t.type, t.offered_qos, type_hash=t.type_hash,
                        definition=defs.get(t.type))
        for m in reader.messages():
            w.write(m.topic, m.data, m.log_time, m.publish_time)
    zstd, none = _size(bag), _size(plain)
    n = reader.message_count
    return [('bag of a 100 s EBF run', f'zstd, as recorded ({n} msgs)', None, zstd / n, None),
            ('', 'none (rewritten)', None, none / n, zstd / none)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=20000,
                        help='messages per in-process measurement (default 20000)')
    parser.add_argument('--live-messages', type=int, default=4000,
                        help='messages per live measurement (default 4000)')
    parser.add_argument('--live-rates', type=float, nargs='+', default=[1000.0, 4000.0],
                        help='publish rates (msg/s) of the live measurements')
    parser.add_argument('--skip-live', action='store_true')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix='bench_recorder-') as tmp_name:
        tmp = Path(tmp_name)
        t0 = time.monotonic()
        bag = real_run(tmp)
        print(f'real run: {bag} ({time.monotonic() - t0:.0f} s)', file=sys.stderr)
        rows = in_process(tmp, bag, args.messages)
        if not args.skip_live:
            for rate in args.live_rates:
                rows += live(tmp, bag, args.live_messages, rate)
        rows += sizes(tmp, bag)
    print(f'{"measurement":26} {"writer":38} {"msg/s":>10} {"B/msg":>8} {"ratio":>7}')
    for what, who, rate, per, ratio in rows:
        print(f'{what:26} {who:38} {"" if rate is None else f"{rate:10.0f}":>10} '
              f'{"" if per is None else f"{per:8.1f}":>8} '
              f'{"" if ratio is None else f"{ratio:7.2f}":>7}')
    print('ratio: BagWriter / bare mcap; recorder / bare subscription; zstd size / none size')
    return 0


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
