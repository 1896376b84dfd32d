"""Flood benchmark: good samples lost, and identifier memory, under a flood of rogue samples.

    tools/env.sh python bench/bench_flood.py                  # ~5 min (2 busy cores)
    tools/env.sh python bench/bench_flood.py --seconds 6 --rates 1000 5000 --huge-rate 0

A real plant simulator (realtime, 100 Hz: ebf_sinusoid shortened to ``--seconds``) feeds the
identifier node; beside it a flood process publishes rogue samples on the same topic at
1, 5 and 10 kHz: ``nan`` (x of NaN) or ``shape`` (x of 64 values, ``PlantSample.MAX_STATES``:
the biggest wrong length the identifier's reader lets through). The rogue samples carry the
plant's run id (read from its latched description), so they reach the checks an attacker on
the graph would reach. A last case, ``huge``: x of 1e6 values (8 MB a sample, raw CDR beyond
the type's bounds, as a publisher of an unbounded definition sends it) at ``--huge-rate``,
from ``--lead`` s *before* the plant starts (so before the first good sample and before any
description; run id 0) until 2 s after it ends: Fast DDS refuses it in the identifier's
reader (``nodes/sample_memory.py``), so the node never sees it. Baseline, measured in the
same run: the same without a flood. Printed per case: the flood rate achieved, good samples
lost (samples of the run without an estimate, per cent; ``missed``: of those, the ones the
identifier never received, its ``samples_missed``), the samples the node rejected
(``rejected``, every ``rejected_<reason>`` of its diagnostics), the identifier's RSS idle
(before any flood), its peak before the plant starts (``pre``), its peak while it runs, its
RSS 2 s after the flood has ended (``after``: does the memory return?), and the peak's
growth over idle. Goals (issue 11): no good sample lost at 5 kHz, RSS within 16 MiB of idle
under any flood. A benchmark, not a test: it prints, and exits 0.
"""

import argparse
import pathlib
import struct
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import benchdoc  # noqa: E402  (bench/ is the script's folder)

DOMAIN = 59
KINDS = ('nan', 'shape', 'huge')
#: values in x of a ``huge`` rogue sample (8 MB)
HUGE = 10**6
#: offset of the index in the CDR of a sample whose frame_id is ''
_INDEX_AT = 20


def flood(kind: str, rate: float, seconds: float, wait: float = 30.0) -> None:
    """Publish rogue samples of ``kind`` at ``rate`` Hz for ``seconds`` (the flood process)."""
    import math
    import numpy as np
    import rclpy
    from ebf_identifier_msgs.msg import PlantDescription
    from ebf_identifier_msgs.msg import PlantSample

    from ebf_identifier.io import topics
    from ebf_identifier.ros.conversions import stamp_from_ns
    from ebf_identifier.io.cdr import serialize
    from ebf_identifier.nodes import qos

    rclpy.init()
    node = rclpy.create_node('bench_flood')
    desc = []
    node.create_subscription(PlantDescription, topics.DESCRIPTION, desc.append, qos.LATCHED)
    pub = node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    msg, raw = PlantSample(), None
    if kind == 'huge':     # before the plant: no description, no run id; x_abs of length 2
        # raw CDR: beyond PlantSample.MAX_STATES, which the message class cannot serialize
        raw = bytearray(serialize(0, 0, '', np.zeros(HUGE), [0.0], [0.0, 0.0], [0.0]))
    else:
        deadline = time.monotonic() + wait
        while not desc and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        d = desc[-1]
        msg.run_id = d.run_id
        msg.header.frame_id = d.scenario
        msg.x = [math.nan] * d.n if kind == 'nan' else [0.0] * PlantSample.MAX_STATES
        msg.u = [0.0] * d.m
        msg.x_abs, msg.u_abs = list(msg.x), list(msg.u)
    sent, t0 = 0, time.monotonic()
    while (now := time.monotonic()) - t0 < seconds:
        while sent < (now - t0) * rate:
            if raw is not None:
                struct.pack_into('<Q', raw, _INDEX_AT, sent)   # frame_id '': index at 20
                pub.publish(bytes(raw))
            else:
                msg.index = sent
                msg.header.stamp = stamp_from_ns(sent)
                pub.publish(msg)
            sent += 1
        time.sleep(0.0005)
    print(f'flood: {sent} {kind} samples in {time.monotonic() - t0:.2f} s', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def measure(kind, rate, scenario_path, total, seconds, log_dir, lead=0.0) -> dict:
    """One case: identifier, (flood,) plant simulator; estimates counted here.

    :param lead: s the flood runs before the plant simulator starts (0: it starts with the
        plant, once its description is there).
    """
    import psutil
    from diagnostic_msgs.msg import DiagnosticArray
    from ebf_identifier_msgs.msg import IdentifierEstimate

    from ebf_identifier.graph.harness import node_env
    from ebf_identifier.graph.harness import Processes
    from ebf_identifier.graph.harness import RclpyGraph
    from ebf_identifier.io import topics
    from ebf_identifier.nodes import qos
    from ebf_identifier.ros.ros2run import get_executable_path

    procs = Processes(log_dir, node_env(DOMAIN))
    graph = RclpyGraph(DOMAIN, 'bench_flood_monitor')
    seen, diag = set(), {}
    graph.node.create_subscription(IdentifierEstimate, topics.ESTIMATE,
                                   lambda m: seen.add(int(m.index)), qos.STREAM_DEEP)

    def on_diag(msg):
        for st in msg.status:
            if st.name.endswith(': identifier'):
                diag.update({kv.key: kv.value for kv in st.values})
    graph.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag,
                                   qos.DIAGNOSTICS)
    name = f'{kind}-{int(rate)}'
    rss, pre, flood_proc = [], [], None

    def spin(t, into=None):
        end = time.monotonic() + t
        while time.monotonic() < end:
            graph.spin(0.05)
            if into is not None:
                into.append(mem.memory_info().rss)

    try:
        ident = procs.start(f'identifier-{name}', [
            str(get_executable_path('ebf_identifier', 'identifier')), '--ros-args',
            '--params-file', scenario_path])
        mem = psutil.Process(ident.pid)
        deadline = time.monotonic() + 60.0
        while not diag and time.monotonic() < deadline:   # up: its first /diagnostics
            spin(0.25)
        spin(1.0)
        idle = mem.memory_info().rss
        if rate:
            flood_proc = procs.start(f'flood-{name}', [
                sys.executable, __file__, 'flood', '--kind', kind, '--rate', str(rate),
                '--seconds', str(lead + seconds + 3)])
        spin(lead, pre)
        sim = procs.start(f'plant-{name}', [
            str(get_executable_path('ebf_identifier', 'plant_simulator')), '--ros-args',
            '--params-file', scenario_path, '-p', 'mode:=realtime',
            '-p', 'wait_for_estimate_subscribers:=1'])
        while sim.poll() is None:
            spin(0.25)
            rss.append(mem.memory_info().rss)
        if flood_proc is not None:
            while flood_proc.poll() is None:
                spin(0.25)
                rss.append(mem.memory_info().rss)
        spin(2.0)
        after = mem.memory_info().rss
        rss.append(after)
    finally:
        procs.close()
        graph.close()
    achieved = 0.0
    if flood_proc is not None:
        text = (log_dir / f'flood-{name}.log').read_text().split()
        achieved = int(text[1]) / float(text[5]) if len(text) > 5 else 0.0
    got = len(seen & set(range(total)))
    return {'kind': kind, 'rate': rate, 'achieved': achieved, 'lost': total - got,
            'missed': int(diag.get('samples_missed', -1)),
            'rejected': sum(int(v) for k, v in diag.items() if k.startswith('rejected_')),
            'reasons': {k[9:]: int(v) for k, v in diag.items()
                        if k.startswith('rejected_') and v.isdigit() and int(v)},
            'unaccounted': int(diag.get('unaccounted', -1)), 'total': total, 'idle': idle,
            'pre': max(pre, default=idle), 'peak': max(rss + pre), 'after': after}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command')
    f = sub.add_parser('flood', help='only publish rogue samples (the flood process)')
    f.add_argument('--kind', choices=KINDS, default='nan')
    f.add_argument('--rate', type=float, default=1000.0)
    f.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--seconds', type=float, default=6.0, help='s of plant run per case')
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 5000.0, 10000.0])
    parser.add_argument('--kinds', nargs='+', choices=KINDS, default=list(KINDS),
                        help='floods to run (the baseline always runs)')
    parser.add_argument('--huge-rate', type=float, default=50.0,
                        help='Hz of the huge (8 MB) rogue samples (0: no such case)')
    parser.add_argument('--lead', type=float, default=3.0,
                        help='s the huge flood runs before the plant starts')
    parser.add_argument('--logs', help='folder to keep the processes\' logs in (default: none)')
    args = parser.parse_args(argv)
    if args.command == 'flood':
        flood(args.kind, args.rate, args.seconds)
        return 0
    import yaml
    doc = yaml.safe_load((REPO / 'config' / 'ebf_sinusoid.yaml').read_text())
    params = doc['/**']['ros__parameters']
    params['simulation']['duration'] = float(args.seconds)
    mib = 2.0 ** 20
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        if args.logs:                      # the processes' logs kept there
            tmp = pathlib.Path(args.logs)
            tmp.mkdir(parents=True, exist_ok=True)
        path = tmp / 'ebf_sinusoid_short.yaml'
        path.write_text(yaml.safe_dump(doc))
        total = int(round(args.seconds / params['simulation']['dt'])) + 1
        cases = [('none', 0.0, 0.0)] + [(k, r, 0.0) for k in KINDS[:2] for r in args.rates
                                        if k in args.kinds]
        if args.huge_rate and 'huge' in args.kinds:
            cases.append(('huge', args.huge_rate, args.lead))
        print('bench_flood.py ' + ' '.join(argv if argv is not None else sys.argv[1:]))
        print(f'{"flood":>6} {"rate":>7} {"achieved":>9} {"lost":>11} {"missed":>6} '
              f'{"rejected":>8} '
              f'{"RSS idle":>9} {"pre":>8} {"peak":>8} {"after":>8} {"growth":>8}')
        for kind, rate, lead in cases:
            r = measure(kind, rate, str(path), total, args.seconds, tmp, lead)
            print(f'{kind:>6} {rate:7.0f} {r["achieved"]:9.0f} '
                  f'{r["lost"]:5d} {100 * r["lost"] / r["total"]:4.1f}% {r["missed"]:6d} '
                  f'{r["rejected"]:8d} '
                  f'{r["idle"] / mib:8.1f}M {r["pre"] / mib:7.1f}M {r["peak"] / mib:7.1f}M '
                  f'{r["after"] / mib:7.1f}M {(r["peak"] - r["idle"]) / mib:7.1f}M', flush=True)
            if r['reasons']:
                print('       rejected: ' + ', '.join(f'{k} {v}' for k, v in r['reasons'].items()),
                      flush=True)
            if r['unaccounted'] not in (0, -1):
                print(f'       the identifier\'s counters do not add up: {r["unaccounted"]} '
                      'samples unaccounted', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__, helpers=('flood',)))
