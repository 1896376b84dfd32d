"""The tuner's search with each generation as one ensemble against single identifiers.

The search of ``ebf_identifier tune spring_stiffness_G0_zero_step --budget 60 --seed 1``
(g21, g22; free-run objective; fitted on the first half of the 50 s run, 1250 samples;
10 generations of 6), in-process, run twice in the same process: once with
:func:`~ebf_identifier.studies.tuning.batch.evaluate_batch`'s default engine (the batch's members
as one :class:`~ebf_identifier.core.ensemble.Ensemble`) and once with ``engine='single'``
(one :class:`~ebf_identifier.core.identifier.Identifier` per member, the path before),
alternately, ``--rounds`` times each (the best of each counts: on a shared machine the
other jobs come and go). Prints both wall times, their ratio, how much of the ensemble's time the scoring takes, and
whether the two searches evaluated the same members with the same objectives (they must:
a member of the ensemble is its single identifier bit for bit).

Run: ``tools/env.sh python bench/bench_tune.py [--budget N]``.
"""

import argparse
import os
import sys
import time

from ebf_identifier.commands.tune import prepared
from ebf_identifier.studies.tuning import batch
from ebf_identifier.studies.tuning.batch import evaluate_batch
from ebf_identifier.studies.tuning.problem import load_source
from ebf_identifier.studies.tuning.search import cma_search
import benchdoc

SOURCE = 'spring_stiffness_G0_zero_step'


def search(fit, space, budget, engine):
    t0 = time.perf_counter()
    result = cma_search(lambda members: evaluate_batch(fit, members, engine=engine), space,
                        budget, seed=1)
    return time.perf_counter() - t0, result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--budget', type=int, default=60)
    ap.add_argument('--rounds', type=int, default=2)
    args = ap.parse_args(argv)
    src = load_source(SOURCE)
    tsrc, space = prepared(src, ['g21', 'g22'], {})
    fit = tsrc.problem(0.5)
    # the time the ensemble engine spends in the scores (objectives.scores), not the runs
    scored = [0.0]
    real = batch.scores

    def timed_scores(*a, **kw):
        t = time.perf_counter()
        out = real(*a, **kw)
        scored[0] += time.perf_counter() - t
        return out
    ens_s, one_s, score_s = [], [], []
    for _ in range(args.rounds):
        scored[0] = 0.0
        batch.scores = timed_scores
        t, ens = search(fit, space, args.budget, 'ensemble')
        batch.scores = real
        ens_s.append(t)
        score_s.append(scored[0])
        t, one = search(fit, space, args.budget, 'single')
        one_s.append(t)
    best = min(range(args.rounds), key=lambda r: ens_s[r])
    ens_s, one_s, scored = ens_s[best], min(one_s), score_s[best]
    same = [(v, r.objective) for _, v, r in ens.evaluated()] == \
        [(v, r.objective) for _, v, r in one.evaluated()]
    print(f'tune {SOURCE} --budget {args.budget} --seed 1 (search only, in-process): '
          f'{ens.evaluations} members in {len(ens.generations)} generations of {ens.popsize}, '
          f'{fit.stop - fit.start} samples; load average {os.getloadavg()[0]:.1f} on '
          f'{os.cpu_count()} CPUs; best of {args.rounds}')
    print(f'  single identifiers   {one_s:7.2f} s')
    print(f'  one ensemble a generation {ens_s:7.2f} s  (of which scoring {scored:.2f} s)')
    print(f'  ratio single / ensemble: {one_s / ens_s:.2f}')
    print(f'  same members and objectives: {same}')


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
