"""Benchmark of the Foxglove bridge's cost: identifier latency with and without a bridge.

One identifier process is fed samples at 100 Hz by a driver, as in bench_graph.py's realtime
latency (latency = source timestamp of the estimate minus the sample's publication time, both
on this machine's system clock). Three phases of the same run, on the same identifier:

1. no bridge;
2. a foxglove_bridge process subscribed to every topic, with a WebSocket client subscribed to
   every channel (it reads all frames in a thread, as the app would);
3. no bridge again (the bridge stopped), so a drift of the machine shows up.

It prints p50 and p99 of each phase and the ratio of phase 2 against the mean of 1 and 3.
Run: ``tools/env.sh python bench/bench_foxglove.py``.
"""

import os
import pathlib
import sys
import threading

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / 'bench'))

from bench_graph import Driver  # noqa: E402
from bench_graph import samples  # noqa: E402
from bench_graph import SCENARIO  # noqa: E402
from ebf_identifier.io import topics  # noqa: E402
from ebf_identifier.nodes.foxglove_bridge import CHANNELS  # noqa: E402
from ebf_identifier.nodes.foxglove_bridge import REFERENCE_TOPIC  # noqa: E402
from ebf_identifier.ros.ros2run import get_executable_path  # noqa: E402
from tests.integration.foxglove_client import FoxgloveClient  # noqa: E402
from tests.integration.foxglove_client import free_port  # noqa: E402
from ebf_identifier.graph.harness import node_env  # noqa: E402
from ebf_identifier.graph.harness import Processes  # noqa: E402
from ebf_identifier.graph.harness import RclpyGraph  # noqa: E402
from ebf_identifier.graph.harness import scratch  # noqa: E402
from ebf_identifier.graph.harness import wait_until  # noqa: E402
import benchdoc  # noqa: E402

DOMAIN = 78
PHASE = 1000   # samples per phase (10 s at 100 Hz)


def _reader(client, stop):
    """Read every frame until ``stop`` is set (a client that keeps up, as the app)."""
    while not stop.is_set():
        client.pump(0.1)


def main():
    from ebf_identifier_msgs.msg import IdentifierEstimate
    tmp = scratch('bench_foxglove_')
    procs = Processes(tmp, node_env(DOMAIN))
    graph = RclpyGraph(DOMAIN, 'bench_driver')
    msgs = samples(3 * PHASE)
    phases = {}
    try:
        procs.start('identifier', [str(get_executable_path('ebf_identifier', 'identifier')),
                                   '--ros-args', '--params-file', str(SCENARIO)])
        driver = Driver(graph, topics.SAMPLE, topics.ESTIMATE, IdentifierEstimate)
        driver.wait_ready()
        phases['without bridge'] = driver.realtime(msgs[:PHASE])

        port = free_port()
        procs.start('foxglove_bridge', [
            str(get_executable_path('ebf_identifier', 'foxglove_bridge')), '--ros-args',
            '-p', f'port:={port}'])
        assert wait_until(lambda: 'Foxglove WebSocket server on' in procs.log('foxglove_bridge'),
                          60.0), procs.log('foxglove_bridge')
        with FoxgloveClient(f'ws://127.0.0.1:{port}') as client:
            wanted = set(CHANNELS) | {REFERENCE_TOPIC}
            assert client.wait_for(
                lambda: wanted <= {c['topic'] for c in client.channels.values()}, 30.0)
            client.subscribe(*sorted(wanted))
            # the bridge's subscriptions matched: samples and estimates reach it
            assert graph.spin_until(lambda: driver.pub.get_subscription_count() >= 2 and
                                    graph.node.count_subscribers(topics.ESTIMATE) >= 2, 30.0)
            graph.spin_until(lambda: False, 1.0)
            stop = threading.Event()
            reader = threading.Thread(target=_reader, args=(client, stop))
            reader.start()
            try:
                phases['with bridge + client'] = driver.realtime(msgs[PHASE:2 * PHASE])
            finally:
                stop.set()
                reader.join()
            forwarded = len(client.received(topics.ESTIMATE))
        procs.stop('foxglove_bridge')
        graph.spin_until(lambda: driver.pub.get_subscription_count() < 2, 10.0)
        graph.spin_until(lambda: False, 1.0)
        phases['without bridge, again'] = driver.realtime(msgs[2 * PHASE:])
    finally:
        graph.close()
        procs.close()
    # Driver.realtime gives each answered sample's latency (ms)
    phases = {name: (np.percentile(lat, 50), np.percentile(lat, 99), len(lat))
              for name, lat in phases.items()}
    print('identifier latency at 100 Hz, sample publication -> estimate publication (ms)')
    for name, (p50, p99, count) in phases.items():
        print(f'  {name:24s} p50 {p50:6.3f}  p99 {p99:6.3f}  ({count} samples)')
    base50 = (phases['without bridge'][0] + phases['without bridge, again'][0]) / 2
    base99 = (phases['without bridge'][1] + phases['without bridge, again'][1]) / 2
    p50, p99, _ = phases['with bridge + client']
    print(f'  the client received {forwarded} of {PHASE} estimates over the WebSocket')
    print(f'  ratio with / without bridge: p50 {p50 / base50:.2f}, p99 {p99 / base99:.2f}')


if __name__ == '__main__':
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    sys.exit(benchdoc.run(main, __file__))
