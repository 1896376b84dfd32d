"""Flood benchmark: good samples lost, and identifier memory, under a flood of rogue samples.

    tools/env.sh python bench/bench_flood.py                  # ~1.5 min
    tools/env.sh python bench/bench_flood.py --seconds 6 --rates 1000 5000

A real plant simulator (realtime, 100 Hz: ebf_sinusoid shortened to ``--seconds``) feeds the
identifier node; beside it a flood process publishes rogue samples on the same topic at
1, 5 and 10 kHz: ``nan`` (x of NaN) or ``shape`` (x of 1000 values). The rogue samples
carry the plant's run id (read from its latched description), so they reach the checks an
attacker on the graph would reach. Baseline, measured in the same run: the same without a
flood. Printed per case: the flood rate achieved, good samples lost (samples of the run
without an estimate, per cent), the identifier's RSS idle (before the run) and peak (during
it) and their difference. Goals (issue 11): no good sample lost at 5 kHz, RSS within 16 MiB
of idle under any flood. A benchmark, not a test: it prints, and exits 0.
"""

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

DOMAIN = 59
KINDS = ('nan', 'shape')


def flood(kind: str, rate: float, seconds: float, wait: float = 30.0) -> None:
    """Publish rogue samples of ``kind`` at ``rate`` Hz for ``seconds`` (the flood process)."""
    import math
    import rclpy
    from ebf_identifier_msgs.msg import PlantDescription
    from ebf_identifier_msgs.msg import PlantSample

    from ebf_identifier import topics
    from ebf_identifier.conversions import stamp_from_ns
    from ebf_identifier.nodes import qos

    rclpy.init()
    node = rclpy.create_node('bench_flood')
    desc = []
    node.create_subscription(PlantDescription, topics.DESCRIPTION, desc.append, qos.LATCHED)
    pub = node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    deadline = time.monotonic() + wait
    while not desc and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    d = desc[-1]
    msg = PlantSample()
    msg.run_id = d.run_id
    msg.header.frame_id = d.scenario
    msg.x = [math.nan] * d.n if kind == 'nan' else [0.0] * 1000
    msg.u = [0.0] * d.m
    msg.x_abs, msg.u_abs = list(msg.x), list(msg.u)
    sent, t0 = 0, time.monotonic()
    while (now := time.monotonic()) - t0 < seconds:
        while sent < (now - t0) * rate:
            msg.index = sent
            msg.header.stamp = stamp_from_ns(sent)
            pub.publish(msg)
            sent += 1
        time.sleep(0.0005)
    print(f'flood: {sent} {kind} samples in {time.monotonic() - t0:.2f} s', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def measure(kind, rate, scenario_path, total, seconds, log_dir) -> dict:
    """One case: identifier, (flood,) plant simulator; estimates counted here."""
    import psutil
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from ebf_identifier_msgs.msg import IdentifierEstimate

    from ebf_identifier import topics
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros2run import get_executable_path

    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN, args=[])
    node = rclpy.create_node('bench_flood_monitor', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    seen = set()
    node.create_subscription(IdentifierEstimate, topics.ESTIMATE,
                             lambda m: seen.add(int(m.index)), qos.STREAM_DEEP)
    name = f'{kind}-{int(rate)}'
    procs, rss, flood_proc = [], [], None

    def start(what, argv):
        with open(log_dir / f'{what}-{name}.log', 'wb') as log:
            p = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT)
        procs.append(p)
        return p

    def spin(t):
        end = time.monotonic() + t
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)

    try:
        ident = start('identifier', [str(get_executable_path('ebf_identifier', 'identifier')),
                                     '--ros-args', '--params-file', scenario_path])
        spin(3.0)
        mem = psutil.Process(ident.pid)
        idle = mem.memory_info().rss
        if rate:
            flood_proc = start('flood', [sys.executable, __file__, 'flood', '--kind', kind,
                                         '--rate', str(rate), '--seconds', str(seconds + 3)])
        sim = start('plant', [str(get_executable_path('ebf_identifier', 'plant_simulator')),
                              '--ros-args', '--params-file', scenario_path,
                              '-p', 'mode:=realtime', '-p', 'wait_for_estimate_subscribers:=1'])
        while sim.poll() is None:
            spin(0.25)
            rss.append(mem.memory_info().rss)
        spin(2.0)
        rss.append(mem.memory_info().rss)
        if flood_proc is not None:
            flood_proc.wait(30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    achieved = 0.0
    if flood_proc is not None:
        text = (log_dir / f'flood-{name}.log').read_text().split()
        achieved = int(text[1]) / float(text[5]) if len(text) > 5 else 0.0
    got = len(seen & set(range(total)))
    return {'kind': kind, 'rate': rate, 'achieved': achieved, 'lost': total - got,
            'total': total, 'idle': idle, 'peak': max(rss)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command')
    f = sub.add_parser('flood', help='only publish rogue samples (the flood process)')
    f.add_argument('--kind', choices=KINDS, default='nan')
    f.add_argument('--rate', type=float, default=1000.0)
    f.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--seconds', type=float, default=6.0, help='s of plant run per case')
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 5000.0, 10000.0])
    args = parser.parse_args(argv)
    if args.command == 'flood':
        flood(args.kind, args.rate, args.seconds)
        return 0
    import yaml
    doc = yaml.safe_load((REPO / 'config' / 'ebf_sinusoid.yaml').read_text())
    params = doc['/**']['ros__parameters']
    params['simulation']['duration'] = float(args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        path = tmp / 'ebf_sinusoid_short.yaml'
        path.write_text(yaml.safe_dump(doc))
        total = int(round(args.seconds / params['simulation']['dt'])) + 1
        cases = [('none', 0.0)] + [(k, r) for k in KINDS for r in args.rates]
        print(f'{"flood":>6} {"rate":>7} {"achieved":>9} {"lost":>11} {"RSS idle":>9} '
              f'{"RSS peak":>9} {"growth":>8}')
        for kind, rate in cases:
            r = measure(kind, rate, str(path), total, args.seconds, tmp)
            print(f'{kind:>6} {rate:7.0f} {r["achieved"]:9.0f} '
                  f'{r["lost"]:5d} {100 * r["lost"] / r["total"]:4.1f}% '
                  f'{r["idle"] / 2**20:8.1f}M {r["peak"] / 2**20:8.1f}M '
                  f'{(r["peak"] - r["idle"]) / 2**20:7.1f}M', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
