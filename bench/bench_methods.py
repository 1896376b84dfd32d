"""Per-sample cost of each estimator beside the Lyapunov update, in the same run.

For two plants (the spring, n = 2, m = 1, one varying element; the EBF/STOL, n = 4, m = 3,
the sinusoid's varying elements) every method takes the same samples through ``update()``
(one call per sample, as the node does), interleaved in rounds so that a load change on the
shared machine affects them alike. Prints the median microseconds per sample of each round
and the ratio to the Lyapunov identifier's (only ratios mean something on a shared machine).
Where the time of a discrete method goes: the ZOH conversion (two matrix exponentials and
one eigendecomposition per sample), measured apart as ``zoh``.

Run: ``tools/env.sh python bench/bench_methods.py``.
"""

import statistics
import sys
import time

from ebf_identifier.core.estimators.zoh import continuous
from ebf_identifier.core.estimators.zoh import discrete
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario
import benchdoc

METHODS = ('lyapunov', 'rls', 'kalman', 'gradient')
ROUNDS = 5


def per_sample(scenario, samples, method) -> float:
    """Microseconds per sample of ``update()`` over the samples."""
    est = scenario.with_parameters(**{'identifier.method': method}).make_identifier()
    t_ns, X, U = samples['t_ns'], samples['x'], samples['u']
    t0 = time.perf_counter()
    for k in range(len(t_ns)):
        est.update(int(t_ns[k]), X[k], U[k], index=k)
    return 1e6 * (time.perf_counter() - t0) / len(t_ns)


def zoh_cost(scenario, repeat=2000) -> float:
    """Microseconds of one discretisation and one conversion back."""
    G, H = scenario.A, scenario.B
    t0 = time.perf_counter()
    for _ in range(repeat):
        Phi, Gd = discrete(G, H, scenario.dt)
        continuous(Phi, Gd, scenario.dt)
    return 1e6 * (time.perf_counter() - t0) / repeat


def main():
    for name, duration in (('spring_stiffness_step', 10.0), ('ebf_sinusoid', 5.0)):
        sc = load_scenario(name).with_parameters(**{'simulation.duration': duration})
        samples = simulate_plant(sc)
        times = {m: [] for m in METHODS}
        for _ in range(ROUNDS):
            for m in METHODS:
                times[m].append(per_sample(sc, samples, m))
        base = statistics.median(times['lyapunov'])
        print(f'{name} (n = {sc.identifier.n}, m = {sc.identifier.m}, '
              f'{len(samples["t_ns"])} samples, {ROUNDS} rounds):')
        for m in METHODS:
            med = statistics.median(times[m])
            print(f'  {m:9s} {med:8.1f} us/sample   x{med / base:5.2f} of lyapunov')
        z = zoh_cost(sc)
        print(f'  {"zoh":9s} {z:8.1f} us         x{z / base:5.2f} of lyapunov '
              f'(discretise + convert back, in every discrete update)')
    return 0


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
