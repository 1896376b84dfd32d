"""The convergence study of docs/reproduction.md (issue 27): every reported number against
the integrator tolerance and against scipy's Radau at rtol 1e-10.

For every scenario of config/: the joint system (plant + identifier + linear model) solved by
Radau (``ebf_identifier.studies.reproduce.convergence.joint_radau``, one solve_ivp per sample
interval, the gains held over it as the project holds them), and by the project's own joint
integration: the HPCG scenarios at each tolerance of ``TOLERANCES``, the fixed-step ones
(RK4, Hamming) once. Every scenario is judged by the claims table at each setting, and every
reported number (the claims' values and the experiment tables) compared with Radau's. A
Radau run at rtol 1e-9 of one transition checks that 1e-10 has converged.

Writes config/claims/convergence.yaml, which `make reproduce` reads (the converged numbers
and this sweep) to put the convergence table into docs/reproduction.md. About 20 minutes on
the shared 2-core machine.

    tools/env.sh python tools/convergence_study.py            # or: make convergence
"""

import argparse
import datetime
import pathlib
import subprocess
import sys
import time

import numpy as np
import yaml

from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.studies.reproduce.claims import CLAIMS_FILE
from ebf_identifier.studies.reproduce.claims import load_claims
from ebf_identifier.studies.reproduce.claims import load_extras
from ebf_identifier.studies.reproduce.convergence import CONVERGENCE_FILE
from ebf_identifier.studies.reproduce.convergence import deviations
from ebf_identifier.studies.reproduce.convergence import numbers
from ebf_identifier.studies.reproduce.convergence import RADAU_RTOL
from ebf_identifier.studies.reproduce.convergence import TOLERANCES
from ebf_identifier.studies.reproduce.convergence import worst
from ebf_identifier.studies.reproduce.runner import judge
from ebf_identifier.studies.reproduce.runner import run_offline


def _judged(runs: dict, claims, extras) -> dict:
    return {r['name']: r for r in judge(runs, claims, extras)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # the source tree's config/ (the build installs it beside the claims table)
    ap.add_argument('--out', default=str(pathlib.Path(__file__).resolve().parents[1]
                                         / 'config' / CONVERGENCE_FILE))
    ap.add_argument('--names', nargs='*', default=None)
    ap.add_argument('--reuse-radau', metavar='FILE', default=None,
                    help='take the converged numbers (and the Radau check) from FILE, a '
                         'previous output, and run only the project\'s integrations')
    ap.add_argument('--save-runs', metavar='FILE', default=None,
                    help='only run the project\'s integrations and save their numbers to FILE')
    ap.add_argument('--reuse-runs', metavar='FILE', default=None,
                    help='take the project\'s numbers from FILE (of --save-runs)')
    args = ap.parse_args(argv)
    t_start = time.monotonic()
    try:   # the commit whose code runs (taken now, not at the end)
        commit = subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True,
                                text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = 'unknown'
    names = args.names or list_scenarios()
    claims, extras = load_claims(config_dir() / CLAIMS_FILE), load_extras(
        config_dir() / CLAIMS_FILE)
    scenarios = {n: load_scenario(n) for n in names}
    controlled = [n for n, sc in scenarios.items() if sc.identifier.integrator == 'hpcg']

    reused = None
    if args.save_runs:
        saved = {}
        fixed = {n: run_offline(sc, None, 'joint') for n, sc in scenarios.items()
                 if n not in controlled}
        for tol in TOLERANCES:
            runs = dict(fixed)
            for name in controlled:
                t0 = time.monotonic()
                sc = scenarios[name].with_parameters(
                    **{'identifier.integrator_tolerance': tol})
                runs[name] = run_offline(sc, None, 'joint')
                print(f'hpcg {tol:g} {name}: {time.monotonic() - t0:.0f} s', flush=True)
            saved[f'{tol:g}'] = {n: {'numbers': numbers(r), 'verdict': r['verdict']} for n, r
                                 in _judged({n: runs[n] for n in names}, claims,
                                            extras).items()}
        pathlib.Path(args.save_runs).write_text(yaml.safe_dump(saved, width=100))
        return 0
    if args.reuse_radau:
        reused = yaml.safe_load(pathlib.Path(args.reuse_radau).read_text())
        converged = {n: reused['converged'][n] for n in names}
        verdicts = {n: {'radau': reused['verdicts'][n]['radau']} for n in names}
    else:
        radau = {}
        for name, sc in scenarios.items():
            t0 = time.monotonic()
            radau[name] = run_offline(sc, None, 'radau')
            print(f'radau {name}: {time.monotonic() - t0:.0f} s', flush=True)
        judged = _judged(radau, claims, extras)
        converged = {n: numbers(r) for n, r in judged.items()}
        verdicts = {n: {'radau': r['verdict']} for n, r in judged.items()}

    sweep = {n: {'integrator': scenarios[n].identifier.integrator, 'deviation': {}}
             for n in names}
    if args.reuse_runs:
        saved = yaml.safe_load(pathlib.Path(args.reuse_runs).read_text())
        for tol in TOLERANCES:
            for name in names:
                entry = saved[f'{tol:g}'][name]
                key, dev = worst(deviations(entry['numbers'], converged[name]))
                sweep[name]['deviation'][f'{tol:g}'] = {'worst': key, 'relative': float(dev)}
                verdicts[name][f'{tol:g}'] = entry['verdict']
    fixed = {}
    for name, sc in scenarios.items():
        if name not in controlled and not args.reuse_runs:
            fixed[name] = run_offline(sc, None, 'joint')
    for tol in (() if args.reuse_runs else TOLERANCES):
        runs = dict(fixed)
        for name in controlled:
            t0 = time.monotonic()
            sc = scenarios[name].with_parameters(**{'identifier.integrator_tolerance': tol})
            runs[name] = run_offline(sc, None, 'joint')
            print(f'hpcg {tol:g} {name}: {time.monotonic() - t0:.0f} s', flush=True)
        for name, row in _judged({n: runs[n] for n in names}, claims, extras).items():
            key, dev = worst(deviations(numbers(row), converged[name]))
            sweep[name]['deviation'][f'{tol:g}'] = {'worst': key, 'relative': float(dev)}
            verdicts[name][f'{tol:g}'] = row['verdict']
    check_name = next((n for n in controlled if n == 'ebf_transition_rows'), None)
    check = None if reused is None else reused['made']['radau_check']
    if check_name and reused is None:
        t0 = time.monotonic()
        loose = run_offline(scenarios[check_name], None, 'radau_1e-9')
        rows = _judged({**radau, check_name: loose}, claims, extras)
        key, dev = worst(deviations(numbers(rows[check_name]), converged[check_name]))
        check = {'scenario': check_name, 'rtol': 1e-9, 'worst': key, 'relative': float(dev)}
        print(f'radau 1e-9 {check_name}: {time.monotonic() - t0:.0f} s, worst {dev:.2g}')
    doc = {
        'made': {'command': 'tools/env.sh python tools/convergence_study.py',
                 'date': datetime.datetime.now().astimezone().isoformat(timespec='seconds'),
                 'commit': commit or 'unknown', 'radau_rtol': RADAU_RTOL,
                 'tolerances': [float(t) for t in TOLERANCES],
                 'runtime_s': round(time.monotonic() - t_start, 1)
                 + (reused['made']['runtime_s'] if reused else 0.0),
                 'radau_reused_from': None if reused is None else reused['made']['date'],
                 'radau_check': check},
        'sweep': sweep,
        'verdicts': verdicts,
        'converged': {n: {k: float(v) for k, v in c.items() if np.isfinite(v)}
                      for n, c in converged.items()},
    }
    out = pathlib.Path(args.out)
    out.write_text('# Written by tools/convergence_study.py; read by `ebf_identifier reproduce`.'
                   ' Do not edit by hand.\n' + yaml.safe_dump(doc, sort_keys=False, width=100))
    print(f'wrote {out} in {time.monotonic() - t_start:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
