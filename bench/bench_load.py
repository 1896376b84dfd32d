"""Load benchmark: the identifier node fed at 10x its nominal rate; memory after warm-up.

    tools/env.sh python bench/bench_load.py                 # 100 Hz baseline, then 1 kHz, 60 s
    tools/env.sh python bench/bench_load.py --seconds 20
    tools/env.sh python bench/bench_load.py publish --rate 1000 --seconds 20   # the feeder only

A publisher process sends ebf_sinusoid's samples (index k, stamp k dt, the plant's x and u,
wrapping round the 10001 samples) on /ebf/plant/sample at the given wall-clock rate; the
identifier node (its installed executable) identifies them. Every second the node's resident
memory is sampled (psutil). The node's /diagnostics say what it could not keep up with:
``samples_missed`` (samples the reader queue dropped show as index gaps) and ``lag_max_ms``
(receive minus source time).

Baseline, measured in the same run: the same for 15 s at the nominal 100 Hz. Printed: rate
achieved, samples in / missed, RSS at warm-up (10 s) and at the end, growth after warm-up
and its ratio to the baseline's. The bound: growth after warm-up at 1 kHz must stay below
``RSS_GROWTH_BOUND`` (16 MiB) -- a leak of even 300 bytes per sample would exceed it in 60 s;
the exit code is 1 if it does not.
"""

import argparse
import json
import pathlib
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import benchdoc  # noqa: E402  (bench/ is the script's folder)

#: Largest RSS growth after warm-up accepted at 1 kHz for 60 s, bytes.
RSS_GROWTH_BOUND = 16 * 2**20
WARM_UP = 10.0
DOMAIN = 58


def publish(rate: float, seconds: float, scenario_path: str, report: str | None,
            wait: float = 30.0) -> dict:
    """Publish samples at ``rate`` Hz for ``seconds`` once a subscriber is there."""
    import rclpy
    from ebf_identifier_msgs.msg import PlantSample

    from ebf_identifier.io import topics
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.core.simulate import PlantSimulation
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.ros.conversions import stamp_from_ns
    from ebf_identifier.core.clock import dt_ns

    scenario = load_scenario(scenario_path)
    msgs = [sample_msg(s, scenario.name) for s in PlantSimulation(scenario)]
    rclpy.init()
    node = rclpy.create_node('load_publisher')
    pub = node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    deadline = time.monotonic() + wait
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    dt = scenario.dt
    period = 1.0 / rate
    k = 0
    t0 = time.monotonic()
    end = t0 + seconds
    while True:
        now = time.monotonic()
        if now >= end:
            break
        due = int((now - t0) / period) + 1
        while k < due:
            msg = msgs[k % len(msgs)]
            msg.index = k
            msg.header.stamp = stamp_from_ns(k * dt_ns(dt))
            pub.publish(msg)
            k += 1
        time.sleep(max(0.0, t0 + k * period - time.monotonic()))
    elapsed = time.monotonic() - t0
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
    node.destroy_node()
    rclpy.try_shutdown()
    out = {'published': k, 'elapsed': elapsed, 'rate_achieved': k / elapsed}
    if report:
        pathlib.Path(report).write_text(json.dumps(out))
    return out


def measure(rate: float, seconds: float, scenario_path: str, log_dir: pathlib.Path) -> dict:
    """Identifier node + publisher process; RSS every second; the node's last diagnostics."""
    import psutil
    from diagnostic_msgs.msg import DiagnosticArray

    from ebf_identifier.graph.harness import node_env
    from ebf_identifier.graph.harness import Processes
    from ebf_identifier.graph.harness import RclpyGraph
    from ebf_identifier.io import topics
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.ros2run import get_executable_path

    procs = Processes(log_dir, node_env(DOMAIN))
    graph = RclpyGraph(DOMAIN, 'bench_load_monitor')
    diag = {}

    def on_diag(msg):
        for s in msg.status:
            if s.name.endswith(': identifier'):
                diag.update({kv.key: kv.value for kv in s.values}, level=s.level)
    graph.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag,
                                   qos.DIAGNOSTICS)
    report = log_dir / f'publisher-{int(rate)}.json'
    try:
        ident = procs.start(f'identifier-{int(rate)}', [
            str(get_executable_path('ebf_identifier', 'identifier')), '--ros-args',
            '--params-file', scenario_path])
        pub = procs.start(f'publisher-{int(rate)}', [
            sys.executable, __file__, 'publish', '--rate', str(rate), '--seconds',
            str(seconds), '--scenario', scenario_path, '--report', str(report)])
        proc = psutil.Process(ident.pid)
        rss, started = [], None
        while pub.poll() is None:
            t_end = time.monotonic() + 1.0
            while time.monotonic() < t_end:
                graph.spin(0.1)
            if started is None and diag.get('samples_in', '0') != '0':
                started = time.monotonic()
            if started is not None:
                rss.append((time.monotonic() - started, proc.memory_info().rss))
        t_end = time.monotonic() + 2.5
        while time.monotonic() < t_end:
            graph.spin(0.1)
        alive = ident.poll() is None
    finally:
        procs.close()
        graph.close()
    sent = json.loads(report.read_text())
    warm = next((r for t, r in rss if t >= WARM_UP), rss[0][1])
    return {'rate': rate, 'seconds': seconds, **sent, 'alive': alive,
            'samples_in': int(diag.get('samples_in', 0)),
            'samples_missed': int(diag.get('samples_missed', 0)),
            'lag_max_ms': float(diag.get('lag_max_run_ms', 0.0)),
            'rss_warm': warm, 'rss_end': rss[-1][1], 'growth': rss[-1][1] - warm}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command')
    p = sub.add_parser('publish', help='only publish samples (the feeder process)')
    p.add_argument('--rate', type=float, default=1000.0)
    p.add_argument('--seconds', type=float, default=20.0)
    p.add_argument('--scenario', default=str(REPO / 'config' / 'ebf_sinusoid.yaml'))
    p.add_argument('--report')
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--rate', type=float, default=1000.0)
    args = parser.parse_args(argv)
    if args.command == 'publish':
        out = publish(args.rate, args.seconds, args.scenario, args.report)
        print(json.dumps(out))
        return 0
    scenario = str(REPO / 'config' / 'ebf_sinusoid.yaml')
    with tempfile.TemporaryDirectory() as tmp:
        base = measure(100.0, 15.0, scenario, pathlib.Path(tmp))
        load = measure(args.rate, args.seconds, scenario, pathlib.Path(tmp))
    mib = 2.0 ** 20
    for r in (base, load):
        print(f'{r["rate"]:6.0f} Hz x {r["seconds"]:.0f} s: published {r["published"]} at '
              f'{r["rate_achieved"]:.1f} Hz; identifier in {r["samples_in"]}, missed '
              f'{r["samples_missed"]} ({100.0 * r["samples_missed"] / max(r["published"], 1):.2f}'
              f' %), lag max {r["lag_max_ms"]:.1f} ms; RSS {r["rss_warm"] / mib:.1f}'
              f' MiB at warm-up, {r["rss_end"] / mib:.1f} MiB at end (growth '
              f'{r["growth"] / mib:+.2f} MiB); alive: {r["alive"]}')
    ratio = (f'{load["growth"] / base["growth"]:.2f}' if base['growth'] > 0
             else 'n/a (no growth at 100 Hz)')
    print(f'RSS growth after warm-up, 1 kHz / 100 Hz baseline: {ratio}; 1 kHz RSS / 100 Hz '
          f'RSS at the end: {load["rss_end"] / base["rss_end"]:.3f}; bound '
          f'{RSS_GROWTH_BOUND / mib:.0f} MiB')
    ok = load['alive'] and load['growth'] <= RSS_GROWTH_BOUND
    print('PASS' if ok else 'FAIL')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__, helpers=('publish',)))
