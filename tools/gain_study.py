"""Which spring gains reproduce the thesis's G0 = 0 claims? A plain loop (docs/scenarios.md).

For the spring with g21, g22 starting at 0 (``spring_stiffness_G0_zero_step`` and
``spring_stiffness_damping_G0_zero_step``) the thesis reports an x2 error peak of about 3 %
within 3 s, then < 0.1 % (sec. III.D, Fig. 5), and g21 (and g22) following their references;
it gives no gains. This script runs a coarse grid of Gamma21, Gamma22 and C = c I with the
joint integration (the thesis's set-up), shortened to ``--duration`` s, and judges each point
by the claims of ``config/claims/thesis.yaml``. It prints one Markdown table row per point.

    tools/env.sh python tools/gain_study.py [--duration 10]
"""
import argparse
import itertools

import numpy as np

from ebf_identifier.studies.reproduce.runner import claims_table
from ebf_identifier.studies.reproduce.runner import run_offline
from ebf_identifier.io.scenario_file import load_scenario

SCENARIOS = ('spring_stiffness_G0_zero_step', 'spring_stiffness_damping_G0_zero_step')
GAMMAS = (10.0, 100.0, 1000.0)
CS = (-5.0, -20.0, -50.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=10.0, help='s (default 10)')
    args = ap.parse_args()
    table = claims_table()
    print('| scenario | Gamma21 | Gamma22 | C | peak x2 error (eq. 49) | claims held |')
    print('|---|---|---|---|---|---|')
    for name in SCENARIOS:
        for g21, g22, c in itertools.product(GAMMAS, GAMMAS, CS):
            sc = load_scenario(name).with_parameters(**{
                'simulation.duration': args.duration,
                'identifier.Gamma': [0.0, 0.0, g21, g22],
                'identifier.C': [c, 0.0, 0.0, c]})
            run = run_offline(sc)
            outcomes = [cl.apply(run, {}) for cl in table[name]]
            p = np.abs(run.data['percent_error'][:, 1])
            k = int(np.nanargmax(p))
            held = ', '.join(f'({i}) {"yes" if o.ok else "no"}'
                             for i, o in enumerate(outcomes, 1))
            print(f'| {name} | {g21:g} | {g22:g} | {c:g} | {p[k]:.3g} % at '
                  f'{run.data["t"][k]:.2f} s | {held} |', flush=True)


if __name__ == '__main__':
    main()
