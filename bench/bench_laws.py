"""Benchmark of the robust adaptive laws and the identifiability monitor per sample.

On the EBF/STOL sinusoid (n = 4, m = 3, Hamming, Table 2 schedules), in one run so that only
ratios mean something on a shared machine:

1. the mean microseconds per sample of ``Identifier.update`` with the thesis law (the
   baseline), and with each modification of ``core.laws`` (sigma, e1, dead zone, projection,
   normalisation, all of them at once), as ratios to the baseline;
2. the identifiability monitor alone (``Monitor.add`` per sample, plus ``Monitor.report`` at
   its rate (2 Hz of sample time by default), amortised over the samples), against the update itself: the
   monitor must cost less than the update. It prints whether it does.

Costs are means over all samples (what a run pays, reports included). Each variant is timed
over the same samples, interleaved in rounds (the median of the rounds),
so a change of the machine's load hits every variant alike.

Run: ``tools/env.sh python bench/bench_laws.py``.
"""

import sys
import time

import numpy as np

from ebf_identifier.core.identifiability import Monitor
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario
import benchdoc

DURATION = 10.0
ROUNDS = 5

LAWS = {
    'plain (thesis)': {},
    'sigma': {'identifier.law.leakage.kind': 'sigma', 'identifier.law.leakage.rate': 0.01},
    'e1': {'identifier.law.leakage.kind': 'e1', 'identifier.law.leakage.rate': 0.1},
    'dead zone': {'identifier.law.dead_zone.threshold': 1e-6},
    'projection': {'identifier.law.projection.names': ['g11', 'g22', 'g32'],
                   'identifier.law.projection.min': [-1.0, -5.0, 0.0],
                   'identifier.law.projection.max': [1.0, 5.0, 50.0]},
    'normalise': {'identifier.law.normalise.enabled': True},
}
LAWS['all at once'] = {**LAWS['sigma'], **LAWS['dead zone'], **LAWS['projection'],
                       **LAWS['normalise']}


def per_sample_update(sc, s) -> float:
    """Mean us per sample of Identifier.update over the samples ``s``."""
    ident = sc.make_identifier()
    t, X, U = s['t_ns'], s['x'], s['u']
    t0 = time.perf_counter()
    for k in range(len(t)):
        ident.update(int(t[k]), X[k], U[k], index=k)
    return (time.perf_counter() - t0) / len(t) * 1e6


def per_sample_monitor(sc, s) -> float:
    """Mean us per sample of the monitor (add each sample, report when due)."""
    cfg = sc.identifier
    mon = Monitor(cfg.monitor, cfg.n, cfg.m, cfg.varying())
    t, X, U = s['t_ns'], s['x'], s['u']
    t0 = time.perf_counter()
    for k in range(len(t)):
        tk = int(t[k])
        mon.add(tk, X[k], U[k])
        if mon.due(tk):
            mon.report(k, tk)
    return (time.perf_counter() - t0) / len(t) * 1e6


def main():
    base = load_scenario('ebf_sinusoid').with_parameters(**{
        'simulation.duration': DURATION, 'identifier.monitor.enabled': False})
    s = simulate_plant(base)
    variants = {name: base.with_parameters(**changes) for name, changes in LAWS.items()}
    with_monitor = base.with_parameters(**{'identifier.monitor.enabled': True})
    times = {name: [] for name in variants}
    times['update with the monitor'] = []
    times['monitor alone'] = []
    for _ in range(ROUNDS):
        for name, sc in variants.items():
            times[name].append(per_sample_update(sc, s))
        times['update with the monitor'].append(per_sample_update(with_monitor, s))
        times['monitor alone'].append(per_sample_monitor(with_monitor, s))
    med = {k: float(np.median(v)) for k, v in times.items()}
    ref = med['plain (thesis)']
    print(f'EBF/STOL sinusoid, {len(s["t_ns"])} samples, median of {ROUNDS} rounds')
    print(f'{"variant":28s} {"us/sample":>10s} {"ratio to plain":>15s}')
    for name, v in med.items():
        print(f'{name:28s} {v:10.1f} {v / ref:15.2f}')
    cheaper = med['monitor alone'] < ref
    print(f'monitor / update = {med["monitor alone"] / ref:.2f}: the monitor costs '
          f'{"less" if cheaper else "MORE"} than the update itself')


if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
