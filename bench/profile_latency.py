"""Where a realtime sample's latency goes: the identifier node against the bare relay.

    tools/env.sh python bench/profile_latency.py              # 1000 samples each, at 100 Hz
    tools/env.sh python bench/profile_latency.py --pin 1      # both nodes on CPU 1 only

Both run as their own processes with each sample timed inside (``latency_stages_node.py``),
and take turns, 250 samples at a time, driven as ``bench_graph.py`` drives them. Per sample
(system clock, ms): transport (DDS source timestamp -> receive timestamp), wait (receive ->
the callback starts: the executor, or the identifier's own wait set), work (callback ->
``publish`` of the answer: for the relay nothing, its decoding is in its wait), and the
whole (source -> publish). Then the identifier's parts, in us: decoding, the core update,
the estimate's bytes, and what comes now and then (diagnostics, the monitor's report,
garbage collection, once the first sample has come).
At 100 Hz every sample meets a cold cache (the process slept, others
ran), and each part costs several times what a loop of it costs (docs/graph_performance.md).
``--pin CPU`` keeps the relay and the identifier on that CPU (``os.sched_setaffinity``), the
driver on the others: a process that wakes on the other CPU than it slept on finds its cache
there cold, which made one sample in five 0.7 ms slower on this 2-core machine.
"""

import argparse

import json
import os
import pathlib
import sys
import tempfile

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / 'bench'))

from bench_graph import Driver  # noqa: E402
from bench_graph import SCENARIO  # noqa: E402
from bench_graph import samples  # noqa: E402
from bench_graph import take_turns  # noqa: E402
from ebf_identifier.io import topics  # noqa: E402
from ebf_identifier.graph.harness import node_env  # noqa: E402
from ebf_identifier.graph.harness import Processes  # noqa: E402
from ebf_identifier.graph.harness import RclpyGraph  # noqa: E402

DOMAIN = 79
NODE = str(REPO / 'bench' / 'latency_stages_node.py')


def stages(rows) -> dict:
    src, rcv, start, pub = np.array(rows, dtype=float).T
    return {'transport': rcv - src, 'wait': start - rcv, 'work': pub - start,
            'whole': pub - src}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--pin', type=int, metavar='CPU',
                        help='run the relay and the identifier on this CPU only')
    args = parser.parse_args(argv)
    pin = {}
    if args.pin is not None:
        cpu = args.pin
        pin = {'preexec_fn': lambda: os.sched_setaffinity(0, {cpu})}
        others = set(os.sched_getaffinity(0)) - {cpu}
        if others:
            os.sched_setaffinity(0, others)
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='profile_latency_'))
    env = node_env(DOMAIN)
    procs = Processes(tmp, env)
    graph = RclpyGraph(DOMAIN, 'latency_driver')
    out = {'relay': tmp / 'relay.json', 'identifier': tmp / 'identifier.json'}
    try:
        procs.start('relay', [sys.executable, NODE, 'relay'], **pin,
                    env=dict(env, STAGES_OUT=str(out['relay'])))
        procs.start('identifier', [sys.executable, NODE, 'identifier', '--ros-args',
                                   '--params-file', str(SCENARIO)],
                    env=dict(env, STAGES_OUT=str(out['identifier'])), **pin)
        drivers = (Driver(graph, '/bench/in', '/bench/out', PlantSample),
                   Driver(graph, topics.SAMPLE, topics.ESTIMATE, IdentifierEstimate))
        for d in drivers:
            d.wait_ready()
        take_turns(drivers, samples(1000))
    finally:
        graph.close()
        procs.close()
    where = '' if args.pin is None else f'; relay and identifier on CPU {args.pin}'
    print(f'load average {os.getloadavg()[0]:.2f}{where}; per sample, ms: p50 / p90 / p99')
    data = {k: json.loads(v.read_text()) for k, v in out.items()}
    table = {k: stages(d['samples']) for k, d in data.items()}
    print(f'  {"stage":10s} {"bare relay":>24s} {"identifier":>24s}')
    for name in ('transport', 'wait', 'work', 'whole'):
        cells = ['{:6.3f} {:6.3f} {:6.3f}'.format(*np.percentile(table[k][name] * 1e-6,
                                                                 (50, 90, 99)))
                 for k in ('relay', 'identifier')]
        print(f'  {name:10s} {cells[0]:>24s} {cells[1]:>24s}')
    print('the identifier\'s parts, us: count, p50 / p90 / max')
    for name, values in data['identifier']['parts'].items():
        v = np.array(values) * 1e-3
        print(f'  {name:38s} {len(v):5d}  {np.percentile(v, 50):8.1f} '
              f'{np.percentile(v, 90):8.1f} {v.max():8.1f}')
    return 0


if __name__ == '__main__':
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    sys.exit(main())
