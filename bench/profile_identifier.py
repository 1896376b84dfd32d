"""Where the identifier node's time goes in fast mode: cProfile of the node process.

    tools/env.sh python bench/profile_identifier.py                 # 5000 samples, top 25
    tools/env.sh python bench/profile_identifier.py --samples 3000 --top 40 --out prof.out

The identifier runs as its own process under ``python -m cProfile`` (its module
``ebf_identifier.nodes.identifier``, the EBF/STOL sinusoid's parameter file); the
flow-controlled driver of ``bench_graph.py`` (8 samples in flight, as the plant simulator's
fast mode) pushes the samples through it. SIGINT then stops it, and cProfile writes its
statistics. Printed: the node's throughput, the share of the profiled time in each part
of the per-sample path (inclusive times: the parts nest), and the functions with the
largest own time. The profiler slows Python code (not the C of DDS), so the shares are of
the node's Python work; compare changes with ``bench_graph.py``, which runs unprofiled.
"""

import argparse
import pathlib
import pstats
import signal
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / 'bench'))

from bench_graph import Driver  # noqa: E402
from bench_graph import samples  # noqa: E402
from bench_graph import SCENARIO  # noqa: E402
from ebf_identifier.io import topics  # noqa: E402
from ebf_identifier.graph.harness import node_env  # noqa: E402
from ebf_identifier.graph.harness import Processes  # noqa: E402
from ebf_identifier.graph.harness import RclpyGraph  # noqa: E402

DOMAIN = 78

#: parts of the per-sample path: (label, file suffix, function name); inclusive time
PARTS = (
    ('wait on the sample reader (own wait set)', 'drain.py', 'wait'),
    ('executor: its turn every 10 ms (rclpy)', 'rclpy/executors.py', '_wait_for_ready_callbacks'),
    ('  take, check and decode a sample', 'sample_reader.py', '_one'),
    ('    decode (one pass)', 'sample_reader.py', 'decode_sample'),
    ('    on_sample (whole)', 'identifier.py', 'on_sample'),
    ('      core update', 'core/identifier.py', 'update'),
    ('      estimate_cdr (numpy -> CDR bytes)', 'conversions.py', 'estimate_cdr'),
    ('      publish (DDS write)', 'rclpy/publisher.py', 'publish'),
    ('  diagnostics', 'identifier.py', 'publish_diagnostics'),
)


def inclusive(stats: pstats.Stats, suffix: str, name: str) -> float:
    """Cumulative time, s, of the functions ``name`` in files ending with ``suffix``."""
    return sum(entry[3] for (file, _, func), entry in stats.stats.items()
               if func == name and file.endswith(suffix))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--samples', type=int, default=5000, help='samples driven (5000)')
    parser.add_argument('--top', type=int, default=25, help='functions listed (25)')
    parser.add_argument('--out', default=None, help='keep the profile in this file')
    args = parser.parse_args(argv)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='profile_identifier_'))
    out = pathlib.Path(args.out) if args.out else tmp / 'identifier.prof'
    procs = Processes(tmp, node_env(DOMAIN))
    graph = RclpyGraph(DOMAIN, 'profile_driver')
    msgs = samples(args.samples + 200)
    from ebf_identifier_msgs.msg import IdentifierEstimate
    try:
        ident = procs.start('identifier', [
            sys.executable, '-m', 'cProfile', '-o', str(out), '-m',
            'ebf_identifier.nodes.identifier', '--ros-args', '--params-file', str(SCENARIO)])
        driver = Driver(graph, topics.SAMPLE, topics.ESTIMATE, IdentifierEstimate)
        driver.wait_ready()
        driver.fast(msgs[:200])          # warm-up: imports, first allocations
        rate = driver.fast(msgs[200:])
        ident.send_signal(signal.SIGINT)
        ident.wait(60)
    finally:
        graph.close()
        procs.close()
    stats = pstats.Stats(str(out))
    total = stats.total_tt
    print(f'identifier node under cProfile, fast mode, {args.samples} samples: '
          f'{rate:.0f} samples/s (profiled; unprofiled figures: bench_graph.py)')
    print(f'profiled time {total:.2f} s in all; inclusive time of each part, its share, '
          f'and per sample (us):')
    for label, suffix, name in PARTS:
        t = inclusive(stats, suffix, name)
        print(f'  {label:40s} {t:7.2f} s  {t / total:6.1%}  {t / args.samples * 1e6:8.1f}')
    print(f'largest own time (top {args.top}):')
    stats.sort_stats('tottime').print_stats(args.top)
    return 0


if __name__ == '__main__':
    sys.exit(main())
