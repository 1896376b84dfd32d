"""Benchmark of the topic adapter and of ``identify``'s decoding (not a test).

Run: ``tools/env.sh python bench/bench_adapter.py [--seconds S] [--rate R] [--skip-live]``

Measured in this run, against baselines of the same run:

1. Decoding: the mapped samples of a foreign bag (the cart-pendulum example's JointState and
   Float64MultiArray, written by rosbags), decoded with the bag's own schemas by
   ``mcap_ros2`` and resampled (:func:`ebf_identifier.offline.identify.samples_from_bag`), in samples
   per second; beside the project's own reader (:class:`~ebf_identifier.io.bag.BagReader` +
   rclpy ``deserialize_message``) reading the same number of ``PlantSample`` messages from
   the bag ``identify`` wrote.
2. Live: this process publishes ``sensor_msgs/JointState`` at ``--rate`` Hz (position[0] =
   k); the ``topic_adapter`` (a process, rule ``latest``, header time) turns them into
   samples. A bare subscription to the JointState topic in this process is the baseline.
   Reported: messages received by each, and the latency (receive time minus send time of
   message k) of the bare subscription and of the sample made from message k.

Domain 96, localhost discovery.
"""

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from ebf_identifier.core.clock import ns  # noqa: E402
from ebf_identifier.core.clock import split_ns  # noqa: E402
from ebf_identifier.graph.harness import wait_until  # noqa: E402
from ebf_identifier.io.bag import BagReader  # noqa: E402
from ebf_identifier.io.bag.foreign import ForeignBag  # noqa: E402
from ebf_identifier.offline.identify import samples_from_bag  # noqa: E402
from ebf_identifier.ros.mapping_file import load_mapping  # noqa: E402
from tests.foreign_bags import cart_data  # noqa: E402
from tests.foreign_bags import write_rosbags  # noqa: E402
import benchdoc  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
DOMAIN = 96


def bench_decoding(tmp: pathlib.Path, seconds: float) -> None:
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    bag = write_rosbags(tmp / 'foreign', *cart_data(seconds))
    mapping = load_mapping(REPO / 'examples' / 'cart_pendulum_mapping.yaml')
    t = time.perf_counter()
    samples, _ = samples_from_bag(ForeignBag(bag), mapping)
    foreign = time.perf_counter() - t
    out = subprocess.run([sys.executable, '-m', 'ebf_identifier', 'identify', str(bag), '--map',
                          str(REPO / 'examples' / 'cart_pendulum_mapping.yaml'), '--config',
                          str(REPO / 'examples' / 'cart_pendulum_identifier.yaml'), '--out',
                          str(tmp / 'out')], capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(out.stderr)
    reader = BagReader(tmp / 'out' / 'cart_pendulum')
    t = time.perf_counter()
    n = 0
    for m in reader.messages(topics=['/ebf/plant/sample']):
        deserialize_message(bytes(m.data), PlantSample)
        n += 1
    own = time.perf_counter() - t
    print(f'decoding: {len(samples)} samples from {2 * len(samples)} foreign messages: '
          f'{len(samples) / foreign:,.0f} samples/s (mcap_ros2 + resampling); the project\'s '
          f'reader on {n} PlantSample: {n / own:,.0f} samples/s; ratio foreign / own '
          f'{(len(samples) / foreign) / (n / own):.2f}')


def bench_live(tmp: pathlib.Path, seconds: float, rate: float) -> None:
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.graph.harness import node_env
    from ebf_identifier.graph.harness import Processes
    from ebf_identifier.graph.harness import RclpyGraph
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.ros2run import get_executable_path
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy
    from sensor_msgs.msg import JointState
    dt = 1.0 / rate
    mapping = {'name': 'bench', 'dt': dt, 'staleness': 5 * dt, 'states': ['a'],
               'inputs': ['b'], 'reference': {'mode': 'given', 'x_ref': [0.0], 'u_ref': [0.0]},
               'signal': {'a': {'topic': '/bench/joints', 'type': 'sensor_msgs/msg/JointState',
                                'field': 'position[0]'},
                          'b': {'topic': '/bench/joints', 'type': 'sensor_msgs/msg/JointState',
                                'field': 'position[1]'}}}
    path = tmp / 'bench_mapping.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'mapping': mapping}}}))
    procs = Processes(tmp, node_env(DOMAIN))
    graph = RclpyGraph(DOMAIN, 'bench_adapter')
    try:
        procs.start('topic_adapter', [
            str(get_executable_path('ebf_identifier', 'topic_adapter')), '--ros-args',
            '--params-file', str(path), '-p', 'reliability:=reliable'])
        profile = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        pub = graph.node.create_publisher(JointState, '/bench/joints', profile)
        sent, bare, adapted = {}, {}, {}
        now = time.perf_counter
        graph.node.create_subscription(JointState, '/bench/joints',
                                       lambda m: bare.setdefault(int(m.position[0]), now()),
                                       profile)
        graph.node.create_subscription(PlantSample, '/ebf/plant/sample',
                                       lambda m: adapted.setdefault(int(round(m.x[0])), now()),
                                       qos.STREAM)
        wait_until(lambda: pub.get_subscription_count() >= 2, 60.0, spin=graph.spin)
        base = 1_000_000_000_000
        N = int(seconds * rate)
        t_start = now()
        for k in range(N):
            while now() < t_start + k * dt:
                graph.spin(0.0)
            msg = JointState(position=[float(k), 0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = split_ns(
                base + ns(k * dt))
            sent[k] = now()
            pub.publish(msg)
        wait_until(lambda: len(adapted) >= N - 2, 3.0, spin=graph.spin)
    finally:
        procs.close()
        graph.close()

    def latency(got):
        lat = np.array([got[k] - sent[k] for k in got if k in sent]) * 1e3
        return f'{len(got)}/{N} received, latency median {np.median(lat):.2f} ms, ' \
               f'p99 {np.percentile(lat, 99):.2f} ms'

    print(f'live at {rate:g} Hz for {seconds:g} s: bare subscription {latency(bare)}; '
          f'topic_adapter samples {latency(adapted)}')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='foreign bag length, s')
    parser.add_argument('--live-seconds', type=float, default=5.0)
    parser.add_argument('--rate', type=float, default=200.0, help='live publish rate, Hz')
    parser.add_argument('--skip-live', action='store_true')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bench_decoding(pathlib.Path(tmp), args.seconds)
        if not args.skip_live:
            bench_live(pathlib.Path(tmp), args.live_seconds, args.rate)
    return 0


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
