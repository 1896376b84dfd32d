"""``ebf_identifier compare``: every estimator on every thesis scenario; docs/comparison.md.

Runs the Lyapunov identifier, RLS with forgetting, the Kalman filter on the parameters and
the normalised gradient on the same samples of each scenario of ``config/`` and
``config/noisy/`` (:mod:`ebf_identifier.studies.compare`), writes each scenario's scores and traces
into ``--out`` (``<scenario>.json``, ``<scenario>.npz``), then the document with its
figures (:mod:`ebf_identifier.studies.compare_doc`). ``--doc-only`` writes the document again from
the files of an earlier ``--out`` without running anything.
"""

import json
import pathlib

import numpy as np

from ebf_identifier.core.errors import UserError

HELP = ('run every estimator (lyapunov, rls, kalman, gradient) on every thesis scenario and '
        'its noisy variants, score them on the same samples and write docs/comparison.md')


def add_arguments(parser):
    """Options of ``compare``."""
    parser.add_argument('--out', default='runs/compare', help='folder for the scores and '
                        'traces of each scenario (default: runs/compare)')
    parser.add_argument('--doc', default='docs/comparison.md', help='the Markdown document to '
                        '(re)write; its figures go to figures/ beside it')
    parser.add_argument('--duration-scale', type=float, default=1.0,
                        help='factor on every scenario duration, 0 < F <= 1 (short runs)')
    parser.add_argument('--only', action='append', metavar='SCENARIO',
                        help='only this scenario (file stem); repeatable')
    parser.add_argument('--doc-only', action='store_true',
                        help='write the document from the files already in --out')


def save_scenario(out: pathlib.Path, result: dict) -> None:
    """``<name>.json`` (scores, settings) and ``<name>.npz`` (traces, every 5th sample)."""
    from ebf_identifier.core.config import element_index
    from ebf_identifier.core.metrics import reference_coefficients
    sc = result['scenario']
    x_abs, u_abs, plant, J_A, J_B = result['truth']
    names = sc.identifier.varying()
    n, m = plant.n, plant.m
    every = slice(None, None, 5)
    arrays = {'t': next(iter(result['runs'].values())).history.t[every],
              'reference': reference_coefficients(plant, x_abs[every], u_abs[every], names)}
    jac = []
    for name in names:
        which, r, c = element_index(name, n, m)
        jac.append((J_A if which == 'G' else J_B)[every, r, c])
    arrays['jacobian'] = np.array(jac).T.reshape(len(arrays['t']), len(names))
    for method, run in result['runs'].items():
        h = run.history
        cols = []
        for name in names:
            which, r, c = element_index(name, n, m)
            cols.append((h.G if which == 'G' else h.H)[every, r, c])
        arrays[method] = np.array(cols).T.reshape(len(arrays['t']), len(names))
    np.savez_compressed(out / f'{sc.name}.npz', **arrays)
    meta = {'name': sc.name, 'description': sc.description, 'noisy': result['noisy'],
            'program': sc.program_kind, 'dt': sc.dt, 'duration': sc.duration,
            'samples': int(len(result['samples']['t_ns'])), 'elements': names,
            'variation_time': result['variation_time'],
            'methods': {k: {'scores': r.scores, 'settings': r.settings}
                        for k, r in result['runs'].items()}}
    (out / f'{sc.name}.json').write_text(json.dumps(meta, indent=1, default=float) + '\n')


def main(args) -> int:
    """Run (unless ``--doc-only``), then write the document."""
    from ebf_identifier.studies.compare import compare_scenario
    from ebf_identifier.studies.compare import scenario_files
    from ebf_identifier.studies.compare_doc import write_comparison
    from ebf_identifier.io.paths import output_dir
    if not 0.0 < args.duration_scale <= 1.0:
        raise UserError(f'--duration-scale: expected 0 < F <= 1, got {args.duration_scale}')
    files = scenario_files()
    if args.only:
        unknown = sorted(set(args.only) - {f.stem for f in files})
        if unknown:
            raise UserError(f'--only: unknown scenario(s) {unknown}')
        files = [f for f in files if f.stem in args.only]
    out = output_dir(args.out, '--out')
    if not args.doc_only:
        for f in files:
            result = compare_scenario(f, args.duration_scale)
            save_scenario(out, result)
            best = min(result['runs'].values(), key=lambda r: r.scores['coef_jacobian'])
            print(f'{f.stem}: {len(result["samples"]["t_ns"])} samples; lowest coefficient '
                  f'error {best.method} ({best.scores["coef_jacobian"]:.3g} %)', flush=True)
    names = [f.stem for f in files]
    missing = [n for n in names if not (out / f'{n}.json').is_file()]
    if missing:
        raise UserError(f'{out}: no results for {missing}; run without --doc-only')
    doc = write_comparison(out, names, pathlib.Path(args.doc),
                           duration_scale=args.duration_scale)
    print(f'document: {doc}')
    return 0
