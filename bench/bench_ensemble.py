"""Benchmark of the ensemble engine (core.ensemble) against single identifiers, in one run.

On the EBF/STOL sinusoid (n = 4, m = 3, Hamming, Table 2's schedules), K gain sets (Gamma and
Lambda of Table 2, each element scaled by a log-uniform factor in [1/10, 10], seeded):

1. the ensemble of K = 1000 members over 10,000 samples (100 s at dt = 0.01 s): wall and
   process CPU time against the goal of 10 s (the ratio goal / time; above 1 meets it), on
   the numpy path (the reference) and, if numba is installed, with the compiled kernels of
   ``core.compiled_ensemble`` (``compiled=True``; compiled or loaded from numba's cache on
   a short warm-up run first, not counted), and how far the two differ;
2. the cost per member-sample against K single updates: ``Identifier.run`` of one member
   over the first 2,000 of the same samples (numpy, the reference path, and with the
   compiled kernels if numba is installed), per sample, against the ensemble's time per
   member and sample.

On a shared machine the wall time depends on the load; the CPU time (``time.process_time``)
less so, and the ratios of item 2 are measured in the same run. The load average is printed.

Run: ``tools/env.sh python bench/bench_ensemble.py [--members K] [--samples N]``.
"""

import argparse
import os
import sys
import time

import numpy as np

from ebf_identifier.core.ensemble import Ensemble
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario
import benchdoc

GOAL_S = 10.0
SINGLE_SAMPLES = 2000


def gain_sets(base, K, seed=15):
    """K overrides of Gamma and Lambda: Table 2's, element by element times 10^U(-1, 1)."""
    rng = np.random.default_rng(seed)
    return [{'Gamma': base.Gamma * 10.0 ** rng.uniform(-1, 1, base.Gamma.shape),
             'Lambda': base.Lambda * 10.0 ** rng.uniform(-1, 1, base.Lambda.shape)}
            for _ in range(K)]


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--members', type=int, default=1000)
    ap.add_argument('--samples', type=int, default=10_000)
    args = ap.parse_args(argv)
    K, N = args.members, args.samples
    sc = load_scenario('ebf_sinusoid').with_parameters(
        **{'simulation.duration': N * 0.01})
    s = simulate_plant(sc)
    t, X, U = s['t_ns'][:N], s['x'][:N], s['u'][:N]
    base = sc.identifier
    overrides = gain_sets(base, K)
    ens, build_w, _ = timed(lambda: Ensemble.from_overrides(base, overrides, A=sc.A, B=sc.B,
                                                            compiled=False))
    res, ens_w, ens_c = timed(lambda: ens.run(t, X, U, keep=('e', 'G', 'H'), stride=100))
    load = os.getloadavg()[0]
    print(f'EBF/STOL sinusoid, n = 4, m = 3, Hamming, Table 2 schedules; load average '
          f'{load:.1f} on {os.cpu_count()} CPUs')
    print(f'ensemble of K = {K} gain sets over N = {N} samples '
          f'(built in {build_w:.2f} s, not counted), numpy:')
    print(f'  wall {ens_w:8.2f} s   goal {GOAL_S:.0f} s   goal / wall {GOAL_S / ens_w:5.2f}')
    print(f'  cpu  {ens_c:8.2f} s                goal / cpu  {GOAL_S / ens_c:5.2f}')
    print(f'  diverged members: {int(res.diverged.sum())}; e_rms of V over members: median '
          f'{np.median(res.e_rms[:, 0]):.2e} ft/s')
    try:
        Ensemble.from_overrides(base, overrides[:2], A=sc.A, B=sc.B, compiled=True).run(
            t[:10], X[:10], U[:10])
    except ImportError:
        print('compiled: numba is not installed')
    else:
        fast = Ensemble.from_overrides(base, overrides, A=sc.A, B=sc.B, compiled=True)
        res_c, w, c = timed(lambda: fast.run(t, X, U, keep=('e', 'G', 'H'), stride=100))
        print(f'the same, compiled (core.compiled_ensemble; load average '
              f'{os.getloadavg()[0]:.1f}):')
        print(f'  wall {w:8.2f} s   goal / wall {GOAL_S / w:5.2f}   numpy / compiled '
              f'{ens_w / w:5.2f}')
        print(f'  cpu  {c:8.2f} s   goal / cpu  {GOAL_S / c:5.2f}')
        dG = np.abs(res_c.G - res.G).max() / np.abs(res.G).max()
        print(f'  final G: max |compiled - numpy| / max |G| = {dG:.1e} (rounding; diverged '
              f'members {int(res_c.diverged.sum())})')
    per_member = ens_c / (K * N) * 1e6
    # K single updates: one member's Identifier.run on the first samples, per sample
    n1 = min(SINGLE_SAMPLES, N)
    cfg = base.replace(**overrides[0])
    rows = [('ensemble, per member-sample', per_member)]
    variants = [('single Identifier (numpy)', False)]
    try:
        Identifier(cfg, A=sc.A, B=sc.B, compiled=True).run(t[:10], X[:10], U[:10])
        variants.append(('single Identifier (compiled)', True))
    except ImportError:
        pass
    for name, compiled in variants:
        ident = Identifier(cfg, A=sc.A, B=sc.B, compiled=compiled)
        _, _, cpu = timed(lambda: ident.run(t[:n1], X[:n1], U[:n1]))
        rows.append((name, cpu / n1 * 1e6))
    print(f'cost per member and sample (cpu, us; singles over {n1} samples):')
    for name, us in rows:
        print(f'  {name:32s} {us:8.2f} us   K singles / ensemble: {us / per_member:6.1f}')


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
