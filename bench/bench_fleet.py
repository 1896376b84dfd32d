"""Benchmark of a fleet on this machine: how many plant/identifier pairs hold 100 Hz.

    tools/env.sh python bench/bench_fleet.py                  # realtime up to the break, fast
    tools/env.sh python bench/bench_fleet.py --seconds 5 --fast-sizes 1,2

Each point is one ``run --fleet N`` (:func:`ebf_identifier.graph.fleet.run_fleet`) of the EBF/STOL
sinusoid (``ebf_sinusoid``, dt = 10 ms: 100 Hz), recorded, on a private ROS domain.

1. Realtime, N = 1, 2, 3, ... until it breaks: samples missed (published without an
   estimate, all members), the latency p99 of the worst member (a sample's publication to
   its estimate's, the bag's publish times, this machine's clock) and the plant's lateness
   p99 against its own schedule, worst member. N *holds 100 Hz* when no sample is missed and
   the estimates keep the samples' pace: at p99 an estimate is published at most
   ``--bound-ms`` after its sample (default 50 ms, 5 samples behind) and a sample at most as
   late against its schedule. Not one dt: the plant's own timer, alone on a loaded 2-core
   machine, is late by more than 10 ms at p99; the strict real-time margin (p99 below
   10 ms) is read off the p99 column. The p99 of every N is also printed as a ratio to
   N = 1's, measured in the same run. The sweep stops at the first N that does not hold
   (``--max`` at most).
2. Fast mode: the total throughput (estimates per second of all members together, first
   to last at the monitor) against N, and its ratio to N = 1's; and the CPU time this
   process (the orchestrator: the fleet's monitor, then reading the bag) spent on the
   point, per estimate.

The largest N that holds 100 Hz is printed last. A machine shared with other work breaks
earlier: the numbers are this machine's at the time of the run (docs/benchmarks.md has the
last run's, with its date and load average).
"""

import argparse
import os
import pathlib
import sys
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ebf_identifier.graph.fleet import run_fleet  # noqa: E402
from ebf_identifier.graph.harness import scenario_copy  # noqa: E402
from ebf_identifier.graph.harness import scratch  # noqa: E402
import benchdoc  # noqa: E402

DOMAIN = 79
SCENARIO = 'ebf_sinusoid'
DT_MS = 10.0


def point(tmp, n, mode, seconds):
    """One fleet run of ``n`` members for ``seconds`` of simulated time: its FleetResult."""
    path = scenario_copy(tmp, SCENARIO, **{'simulation.duration': float(seconds)})
    return run_fleet(path, n, mode=mode, out_root=tmp / 'runs', domain_id=DOMAIN,
                     echo=lambda *a: None)


def realtime_row(result) -> dict:
    members = result.members
    return {'n': len(members), 'missed': sum(m.missed for m in members),
            'problems': [m.problem for m in members if m.problem],
            'p99': max(m.latency_p99 for m in members),
            'p50': float(np.median([m.latency_p50 for m in members])),
            'late': max(m.lateness_p99 for m in members)}


def holds(row, bound_ms: float) -> bool:
    """No sample missed, p99 latency and p99 lateness below the bound (see the docstring)."""
    return (row['missed'] == 0 and not row['problems'] and row['p99'] < bound_ms
            and row['late'] < bound_ms)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='s of simulated time of each realtime point (default 10)')
    parser.add_argument('--max', type=int, default=16, help='largest realtime N tried')
    parser.add_argument('--bound-ms', type=float, default=5 * DT_MS,
                        help='p99 latency and lateness that still hold 100 Hz (default 50 ms)')
    parser.add_argument('--fast-sizes', default='1,2,4,8',
                        help='fleet sizes of the fast-mode sweep (default 1,2,4,8)')
    parser.add_argument('--fast-seconds', type=float, default=20.0,
                        help='s of simulated time of each fast-mode point (default 20)')
    args = parser.parse_args(argv)
    tmp = scratch('bench_fleet_')
    print(f'realtime, 100 Hz, {args.seconds:g} s of {SCENARIO} per member; latency = sample '
          f'publication -> estimate publication (ms), worst member')
    print(f'  {"N":>3} {"missed":>6} {"p50 ms":>7} {"p99 ms":>7} {"p99/N=1":>7} '
          f'{"late p99":>8}  holds (p99 < {args.bound_ms:g} ms, none missed)')
    largest, base = 0, None
    for n in range(1, args.max + 1):
        row = realtime_row(point(tmp, n, 'realtime', args.seconds))
        base = base or row['p99']
        ok = holds(row, args.bound_ms)
        print(f'  {n:3d} {row["missed"]:6d} {row["p50"]:7.2f} {row["p99"]:7.2f} '
              f'{row["p99"] / base:7.2f} {row["late"]:8.2f}  {"yes" if ok else "no"}'
              + (f'  ({"; ".join(row["problems"])})' if row['problems'] else ''), flush=True)
        if not ok:
            break
        largest = n
    sizes = [int(s) for s in args.fast_sizes.split(',')]
    print(f'fast mode, {args.fast_seconds:g} s of {SCENARIO} per member: total throughput')
    print(f'  {"N":>3} {"estimates/s":>11} {"ratio to N=1":>12} {"per member":>10} '
          f'{"orchestrator CPU us/estimate":>28}')
    base = None
    for n in sizes:
        cpu = time.process_time()
        result = point(tmp, n, 'fast', args.fast_seconds)
        cpu = time.process_time() - cpu
        rate = result.throughput
        base = base or rate
        per = cpu / max(len(result.estimate_times), 1) * 1e6
        print(f'  {n:3d} {rate:11.0f} {rate / base:12.2f} {rate / n:10.0f} {per:28.0f}'
              + ('' if result.ok else '  (incomplete)'), flush=True)
    print(f'largest N that holds 100 Hz on this machine: {largest}'
          + ('' if largest < args.max else f' (the largest tried; --max {args.max})'))
    return 0


if __name__ == '__main__':
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    sys.exit(benchdoc.run(main, __file__))
