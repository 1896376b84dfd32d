"""A sweep of 16 batches on Dask with 2 local workers against in-process, in the same run.

The sweep: the spring G0 = 0 step (20 s, 1001 samples), 16 batches of 4 gain sets each
(g21, g22 on a log grid, C = -20 I), every batch one task
(:func:`ebf_identifier.studies.tuning.batch.evaluate_batch`). In-process runs them one after the
other; Dask runs them on a ``distributed.LocalCluster`` of 2 single-threaded worker
processes on this machine (started before the clock starts; the problem is scattered once
inside the timed part, as ``sweep --scheduler`` does). Prints both wall times, their ratio
(in-process / Dask: above 1 the cluster is faster; at most 2 on 2 cores) and whether the
results are identical (they must be).

Run: ``tools/env.sh python bench/bench_sweep.py``.
"""

import itertools
import math
import sys
import time

from ebf_identifier.studies.tuning.problem import load_source
from ebf_identifier.studies.tuning.runners import DaskRunner
from ebf_identifier.studies.tuning.runners import InProcess
from ebf_identifier.studies.tuning.search import GainSpace
import benchdoc

BATCHES = 16
PER_BATCH = 4
ROUNDS = 2


def sweep():
    src = load_source('spring_stiffness_G0_zero_step', changes={'simulation.duration': 20.0})
    problem = src.whole()
    space = GainSpace(elements=('g21', 'g22'), base=src.parameters)
    values = [10 ** (1 + 2 * i / 7) for i in range(8)]          # 10 .. 1000
    members = [space.member([math.log10(a), math.log10(b)])
               for a, b in itertools.product(values, values)]
    batches = [members[i:i + PER_BATCH] for i in range(0, len(members), PER_BATCH)]
    assert len(batches) == BATCHES
    return problem, batches


def timed(runner, problem, batches):
    t0 = time.perf_counter()
    out = runner.map([problem] * len(batches), batches)
    return time.perf_counter() - t0, out


def main():
    from distributed import LocalCluster
    problem, batches = sweep()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, host='127.0.0.1') as cluster:
        here_s, there_s = [], []
        for _ in range(ROUNDS):
            t, here = timed(InProcess(), problem, batches)
            here_s.append(t)
            with DaskRunner(cluster.scheduler_address) as runner:
                t, there = timed(runner, problem, batches)
            there_s.append(t)
    a, b = min(here_s), min(there_s)
    print(f'sweep: {BATCHES} batches x {PER_BATCH} members, {len(problem.samples["t_ns"])} '
          f'samples each, best of {ROUNDS}')
    print(f'  in-process          {a:7.2f} s')
    print(f'  Dask, 2 workers     {b:7.2f} s')
    print(f'  ratio in-process / Dask: {a / b:.2f} (ideal 2 on 2 idle cores)')
    print(f'  identical results: {here == there}')


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
