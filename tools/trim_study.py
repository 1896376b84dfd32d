"""How the EBF/STOL transition results depend on the unpublished trim target (docs/scenarios.md).

The thesis does not publish the 120 ft/s equilibrium its transition program ends on; the
shipped scenarios use delta_f = 45 deg (``ebf_stol.transition_target``). This script trims
the same steady descent (V = 120 ft/s, gamma = -4 deg, q = 0) at a few flap angles, runs the
four transition scenarios to each target with the sampled core, and prints, per target, the
``rows`` q error (typical and max |eq. 49|) and the ``row1`` rms V errors (t >= 5 s).

    tools/env.sh python tools/trim_study.py [--duration S]
"""
import argparse
import math

import numpy as np

from ebf_identifier.core.linearize import trim
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.studies.reproduce.measures import AFTER_STARTUP
from ebf_identifier.io.scenario_file import load_scenario

FLAPS = (45.0, 47.5, 50.0)     # deg
ROW1 = ('ebf_transition_row1_six', 'ebf_transition_row1_four', 'ebf_transition_row1_two')


def target(plant, flap: float):
    """(u1, delta_e, delta_f) of the 120 ft/s, -4 deg descent at flap angle ``flap``."""
    x_guess = np.array([120.0, math.radians(-4.0), 0.0, 0.06258])
    u_guess = np.array([0.2529, -11.331, flap])
    _, u = trim(plant, x_guess, u_guess, free_states=['q', 'theta'],
                free_inputs=['u1', 'delta_e'])
    return [float(v) for v in u]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=100.0, help='s (default 100)')
    args = ap.parse_args()
    print('| delta_f (deg) | target u1, delta_e | rows: typical / max |eq. 49| of q (%) '
          '| row1 rms V error six / four / two (ft/s, t >= 5 s) |')
    print('|---|---|---|---|')
    for flap in FLAPS:
        base = load_scenario('ebf_transition_rows')
        u = target(base.make_plant(), flap)
        out = {}
        for name in ('ebf_transition_rows',) + ROW1:
            sc = load_scenario(name).with_parameters(**{'program.target': u,
                                                        'simulation.duration': args.duration})
            with np.errstate(all='ignore'):
                out[name] = run_sampled(sc)
        h = out['ebf_transition_rows']
        xq = np.abs(h.x[:, 2])
        pq = np.abs(h.percent_error[:, 2])
        typ = float(np.median(pq[xq >= 0.1 * xq.max()]))
        late = h.t >= AFTER_STARTUP
        rms = [float(np.sqrt(np.mean(out[n].e[late, 0] ** 2))) for n in ROW1]
        print(f'| {flap:g} | {u[0]:.4f}, {u[1]:.3f} | {typ:.3g} / {np.nanmax(pq):.3g} '
              f'| {" / ".join(f"{v:.3g}" for v in rms)} |', flush=True)


if __name__ == '__main__':
    main()
