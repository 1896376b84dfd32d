"""Benchmark of the node graph against a bare rclpy relay on the same machine, same run.

1. Realtime latency: samples published at 100 Hz; latency = source timestamp of the answer
   (the estimate, or the relayed message) minus the sample's publication time, both on the
   system clock of this machine. p50 and p99, identifier node against the bare relay, and an
   identifier with the compiled kernels (``EBF_COMPILED=1``, in a namespace of its own). The
   three take turns, 250 samples at a time, so that a neighbour's load falls on all three.
   On a machine of two CPUs or more, the same again with the three on the last CPU only and
   the driver on the others (``taskset -c`` style pinning, the realtime deployment's usual
   setting): that keeps a process from waking on the other CPU than it slept on.
2. Fast throughput: a flow-controlled driver (8 samples in flight, as the plant simulator's
   fast mode) pushes samples through the identifier node and through the relay; samples per
   second, and the whole graph (plant_simulator + identifier + monitor, no recorder) from
   the orchestrator.
3. Resident memory of each node against the bare relay (a bare rclpy node).

4. The 100 s flight (``ebf_sinusoid``) with the recorder, fast mode, from the orchestrator:
   the flight (first to last estimate) and the whole run (start-up and stop included).

Goals, each printed as a ratio measured in this run: p50 latency at most 1.3x the relay's and
p99 at most 1.2x; whole-graph fast-mode throughput at least 0.6x the relay's; the 100 s
flight with the recorder in under 6 s (issue 17; the earlier goals were p50 within 1.5x and
the identifier node's throughput at least 0.5x). Run: ``tools/env.sh python
bench/bench_graph.py``; where the identifier's time goes: ``bench/profile_identifier.py``;
the whole graph's, process by process: ``bench/profile_graph.py`` (docs/graph_performance.md).
"""

import os
import pathlib
import sys
import time

import numpy as np
import psutil

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ebf_identifier.io import topics  # noqa: E402
from ebf_identifier.io.scenario_file import load_scenario  # noqa: E402
from ebf_identifier.core.simulate import simulate_plant  # noqa: E402
from ebf_identifier.graph.orchestrate import run_scenario  # noqa: E402
from ebf_identifier.ros.ros2run import get_executable_path  # noqa: E402
from ebf_identifier.graph.harness import node_env  # noqa: E402
from ebf_identifier.graph.harness import Processes  # noqa: E402
from ebf_identifier.graph.harness import RclpyGraph  # noqa: E402
from ebf_identifier.graph.harness import scratch  # noqa: E402
import benchdoc  # noqa: E402

DOMAIN = 77
SCENARIO = REPO / 'config' / 'ebf_sinusoid.yaml'
#: the namespace of the identifier with the compiled kernels
COMPILED_NS = '/compiled'


def samples(n):
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.core.simulate import PlantSample
    sc = load_scenario(SCENARIO).with_parameters(**{'simulation.duration': n * 0.01})
    s = simulate_plant(sc)
    return [sample_msg(PlantSample(index=int(i), t_ns=int(t), x_abs=xa, u_abs=ua, x=x, u=u),
                       'bench') for i, t, xa, ua, x, u in zip(
        s['index'], s['t_ns'], s['x_abs'], s['u_abs'], s['x'], s['u'])]


class Driver:
    """Publishes samples on ``out_topic`` and listens for answers on ``in_topic``."""

    def __init__(self, graph, out_topic, in_topic, in_type):
        from ebf_identifier_msgs.msg import PlantSample
        from ebf_identifier.nodes import qos
        self.graph = graph
        self.pub = graph.node.create_publisher(PlantSample, out_topic, qos.STREAM)
        self.sent = {}
        self.latency = {}
        self.acked = -1
        self.sub = graph.node.create_subscription(in_type, in_topic, self.on_answer, qos.STREAM)

    def on_answer(self, msg, info):
        self.latency[msg.index] = (info['source_timestamp'] - self.sent[msg.index]) * 1e-9
        self.acked = max(self.acked, msg.index)

    def wait_ready(self, timeout=30.0):
        assert self.graph.spin_until(lambda: self.pub.get_subscription_count() >= 1, timeout)
        self.graph.spin_until(lambda: False, 1.0)

    def publish(self, msg):
        self.sent[msg.index] = time.time_ns()
        self.pub.publish(msg)

    def realtime(self, msgs, rate=100.0):
        """Publish ``msgs`` at ``rate``; the latencies of their answers (ms)."""
        t0 = time.monotonic()
        for k, msg in enumerate(msgs):
            while time.monotonic() < t0 + k / rate:
                self.graph.spin(0.0005)
            self.publish(msg)
        self.graph.spin_until(lambda: all(m.index in self.latency for m in msgs), 5.0)
        return [self.latency[m.index] * 1e3 for m in msgs if m.index in self.latency]

    def fast(self, msgs, window=8):
        self.latency.clear()
        self.acked = msgs[0].index - 1
        k = 0
        t0 = time.monotonic()
        while k < len(msgs) or self.acked < msgs[-1].index:
            while k < len(msgs) and msgs[k].index - self.acked <= window:
                self.publish(msgs[k])
                k += 1
            self.graph.spin(0.01)
            if time.monotonic() - t0 > 120:
                break
        return len(self.latency) / (time.monotonic() - t0)


def take_turns(drivers, msgs, block=250):
    """Each driver in turn publishes the next ``block`` of ``msgs`` in realtime:
    ``[(p50, p99, answers)]`` of each (ms)."""
    lat = [[] for _ in drivers]
    for start in range(0, len(msgs), block):
        for k, d in enumerate(drivers):
            lat[k] += d.realtime(msgs[start:start + block])
    return [(np.percentile(v, 50), np.percentile(v, 99), len(v)) for v in lat]


def start_trio(procs, graph, cpu=None):
    """The relay, the identifier and the compiled identifier, and a driver of each, ready:
    ``(processes, drivers)``. ``cpu``: all three on that CPU only (the identifiers by their
    ``cpu_affinity``; the relay from its start, as ``taskset -c`` does)."""
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    exe = str(get_executable_path('ebf_identifier', 'identifier'))
    pin = {} if cpu is None else {'preexec_fn': lambda: os.sched_setaffinity(0, {cpu})}
    affinity = [] if cpu is None else ['-p', f'cpu_affinity:=[{cpu}]']
    processes = (
        procs.start('relay', [sys.executable, str(REPO / 'bench' / 'relay.py')], **pin),
        procs.start('identifier', [exe, '--ros-args', '--params-file', str(SCENARIO),
                                   *affinity]),
        procs.start('identifier_compiled', [
            exe, '--ros-args', '-r', f'__ns:={COMPILED_NS}', '--params-file', str(SCENARIO),
            *affinity], env=dict(procs.env, EBF_COMPILED='1')))
    drivers = (Driver(graph, '/bench/in', '/bench/out', PlantSample),
               Driver(graph, topics.SAMPLE, topics.ESTIMATE, IdentifierEstimate),
               Driver(graph, topics.in_namespace(topics.SAMPLE, COMPILED_NS),
                      topics.in_namespace(topics.ESTIMATE, COMPILED_NS), IdentifierEstimate))
    for d in drivers:
        d.wait_ready()
    return processes, drivers


def pinned_latency(msgs, cpu):
    """The realtime part again with the relay and both identifiers on CPU ``cpu`` only and
    this driver on the others: their ``take_turns`` results. A process woken on the other
    CPU than it slept on finds a cold cache there; pinned, none migrates
    (docs/graph_performance.md)."""
    mine = os.sched_getaffinity(0)
    procs = Processes(scratch('bench_graph_pinned_'), node_env(DOMAIN + 1))
    os.sched_setaffinity(0, mine - {cpu})
    graph = RclpyGraph(DOMAIN + 1, 'bench_driver_pinned')
    try:
        return take_turns(start_trio(procs, graph, cpu)[1], msgs)
    finally:
        graph.close()
        procs.close()
        os.sched_setaffinity(0, mine)


def print_latency(results, where=''):
    (r50, r99, rn), (i50, i99, inn), (c50, c99, cn) = results
    print(f'realtime latency at 100 Hz, sample publication -> answer publication (ms){where}')
    print(f'  bare relay   p50 {r50:6.3f}  p99 {r99:6.3f}  ({rn} samples)')
    print(f'  identifier   p50 {i50:6.3f}  p99 {i99:6.3f}  ({inn} samples)')
    print(f'  compiled     p50 {c50:6.3f}  p99 {c99:6.3f}  ({cn} samples; EBF_COMPILED=1)')
    print(f'  ratio identifier / relay: p50 {i50 / r50:.2f} (goal <= 1.3), '
          f'p99 {i99 / r99:.2f} (goal <= 1.2)')
    print(f'  ratio compiled / relay:   p50 {c50 / r50:.2f} (goal <= 1.3), '
          f'p99 {c99 / r99:.2f} (goal <= 1.2)')


def rss_mb(proc):
    return psutil.Process(proc.pid).memory_info().rss / 2 ** 20


def main():
    tmp = scratch('bench_graph_')
    procs = Processes(tmp, node_env(DOMAIN))
    graph = RclpyGraph(DOMAIN, 'bench_driver')
    msgs = samples(3000)
    try:
        (relay, ident, compiled), (d_relay, d_ident, d_comp) = start_trio(procs, graph)
        latency = take_turns((d_relay, d_ident, d_comp), msgs[:1000])
        mem = {'bare relay (bare rclpy node)': rss_mb(relay), 'identifier': rss_mb(ident),
               'identifier, compiled kernels': rss_mb(compiled)}
        procs.stop('identifier_compiled')
        r_rate = d_relay.fast(msgs[1000:])
        i_rate = d_ident.fast(msgs[1000:])
        procs.stop('identifier')
        procs.stop('relay')
        sim = procs.start('plant_simulator', [
            str(get_executable_path('ebf_identifier', 'plant_simulator')), '--ros-args',
            '--params-file', str(SCENARIO), '-p', 'wait_timeout:=1000.0'])
        rec = procs.start('recorder', [str(get_executable_path('ebf_identifier', 'recorder')),
                                       '--ros-args', '-p', f'output:={tmp}/bag'])
        time.sleep(4.0)
        mem['plant_simulator'] = rss_mb(sim)
        mem['recorder'] = rss_mb(rec)
    finally:
        graph.close()
        procs.close()
    result = run_scenario('ebf_sinusoid', mode='fast', out_root=tmp / 'runs', domain_id=DOMAIN,
                          record=False, echo=lambda *a: None)
    times = result.estimate_times
    g_rate = (len(times) - 1) / (times[-1] - times[0])
    recorded = run_scenario('ebf_sinusoid', mode='fast', out_root=tmp / 'runs',
                            domain_id=DOMAIN, record=True, echo=lambda *a: None)
    flight = recorded.estimate_times[-1] - recorded.estimate_times[0]
    cpus = sorted(os.sched_getaffinity(0))
    pinned = pinned_latency(msgs[:1000], cpus[-1]) if len(cpus) > 1 else None
    print_latency(latency)
    if pinned is not None:
        print_latency(pinned, f'; relay and identifiers on CPU {cpus[-1]} only, the driver '
                              'on the others')
    print('fast mode throughput (samples/s, 8 in flight)')
    print(f'  bare relay                 {r_rate:8.0f}')
    print(f'  identifier node            {i_rate:8.0f}   ratio {i_rate / r_rate:.2f}')
    print(f'  whole graph (orchestrator) {g_rate:8.0f}   ratio {g_rate / r_rate:.2f} '
          f'(goal >= 0.6)')
    print(f'the 100 s flight with the recorder, fast mode ({recorded.estimates} estimates)')
    print(f'  flight (first to last estimate) {flight:6.2f} s   ratio to the goal of 6 s '
          f'{flight / 6.0:.2f} (goal < 1)')
    print(f'  whole run (start-up, stop)      {recorded.elapsed:6.2f} s')
    print('resident memory (MiB)')
    base = mem['bare relay (bare rclpy node)']
    for name, mb in mem.items():
        print(f'  {name:30s} {mb:7.1f}   ratio {mb / base:.2f}')


if __name__ == '__main__':
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    sys.exit(benchdoc.run(main, __file__))
