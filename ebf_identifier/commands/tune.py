"""``ebf_identifier tune SCENARIO_OR_BAG``: gains from data by CMA-ES (docs/tuning.md)."""

import time

from ebf_identifier.core.errors import UserError

HELP = ('tune the gains of the varying elements (and C) by CMA-ES on a scenario or a bag, '
        'in-process or on a Dask cluster; write a scenario fragment and a report')


def positive_pair(text: str) -> tuple[float, float]:
    """``'LO,HI'`` -> (lo, hi), both positive numbers."""
    try:
        lo, hi = (float(v) for v in text.split(','))
    except ValueError:
        raise UserError(f'{text!r}: expected LOW,HIGH, e.g. 0.01,10000') from None
    return lo, hi


def add_source_arguments(parser) -> None:
    """The options that say what the data are (shared with ``sweep``)."""
    parser.add_argument('--scenario', default=None,
                        help="for a bag: the scenario to use instead of the bag's own")
    parser.add_argument('--set', action='append', metavar='NAME=VALUE', dest='set',
                        help="change a scenario parameter (YAML value); repeatable")
    parser.add_argument('--horizon', type=float, default=1.0,
                        help='free-run horizon, s (default 1.0)')
    parser.add_argument('--drift-weight', type=float, default=0.1,
                        help='weight of the drift penalty in the objective (default 0.1)')
    parser.add_argument('--scheduler', default=None, metavar='tcp://HOST:8786',
                        help='run the batches on this Dask scheduler (default: in-process)')


def add_arguments(parser):
    """Options of ``tune``."""
    from ebf_identifier.studies.tuning.problem import OBJECTIVES
    parser.add_argument('source', metavar='SCENARIO_OR_BAG',
                        help='scenario name (see config/) or file, or a bag (folder or .mcap)')
    parser.add_argument('--vary', default=None, metavar='ELEMENTS',
                        help="elements whose gains are tuned, comma-separated, e.g. 'g21,g22' "
                             "(default: the scenario's varying elements)")
    parser.add_argument('--tune-c', action='store_true', help='also tune C = c I (c < 0)')
    parser.add_argument('--objective', choices=sorted(OBJECTIVES), default='free_run',
                        help='what is minimised (default free_run; see docs/tuning.md)')
    parser.add_argument('--budget', type=int, default=200,
                        help='member evaluations at most (default 200)')
    parser.add_argument('--seed', type=int, default=1, help='CMA-ES seed, >= 1 (default 1)')
    parser.add_argument('--popsize', type=int, default=None,
                        help="members per generation (default cma's 4 + 3 ln d)")
    parser.add_argument('--gain-bounds', type=positive_pair, default=(1e-2, 1e4),
                        metavar='LO,HI', help='gain bounds (default 0.01,10000)')
    parser.add_argument('--c-bounds', type=positive_pair, default=(0.5, 200.0),
                        metavar='LO,HI', help='bounds of |c|, 1/s (default 0.5,200)')
    parser.add_argument('--train', type=float, default=0.5,
                        help='fraction of the samples fitted on; the rest validates '
                             '(default 0.5)')
    parser.add_argument('--validate', default=None, metavar='SCENARIO_OR_BAG',
                        help='a second run to validate on (instead of the later part)')
    parser.add_argument('--out', default='runs/tune', help='output folder')
    add_source_arguments(parser)


def prepared(src, elements, space_kwargs):
    """``(source, space)``: the source with the tuned elements varying, their schedules
    removed and the search's starting gains in place, and the gain space."""
    from ebf_identifier.core.config import ConfigError
    from ebf_identifier.core.scenario import from_parameters
    from ebf_identifier.studies.tuning.problem import without_schedules
    from ebf_identifier.studies.tuning.search import GainSpace
    params = without_schedules(src.parameters, elements)
    params['identifier.vary'] = list(elements)
    space = GainSpace(elements=tuple(elements), base=params, **space_kwargs)
    params.update(space.member(space.start()))
    try:
        from_parameters(params)
    except ConfigError as exc:
        raise UserError(f'{src.name}: {exc}') from None
    return src.with_parameters(params), GainSpace(elements=tuple(elements), base=params,
                                                  **space_kwargs)


def main(args) -> int:
    """Tune, validate, write the fragment and the report."""
    from ebf_identifier.core.scenario import from_parameters
    from ebf_identifier.io.paths import OutputGroup
    from ebf_identifier.io.paths import atomic_write
    from ebf_identifier.io.paths import fresh_dir
    from ebf_identifier.io.paths import output_dir
    from ebf_identifier.offline.replay import parse_set
    from ebf_identifier.studies.tuning.problem import check_elements
    from ebf_identifier.studies.tuning.problem import load_source
    from ebf_identifier.studies.tuning.runners import make_runner
    from ebf_identifier.studies.tuning.search import cma_search
    from ebf_identifier.studies.tuning import output as o

    changes = parse_set(args.set)
    src = load_source(args.source, scenario=args.scenario, changes=changes)
    own = from_parameters(src.parameters).identifier.varying()
    elements = check_elements(src.parameters, args.vary.split(',') if args.vary else own)
    kwargs = {'tune_c': args.tune_c, 'gain_bounds': args.gain_bounds,
              'c_bounds': args.c_bounds}
    tsrc, space = prepared(src, elements, kwargs)
    pk = {'objective': args.objective, 'horizon': args.horizon,
          'drift_weight': args.drift_weight}
    fit = tsrc.problem(args.train, **pk)
    if args.validate:
        vsrc = load_source(args.validate, scenario=args.scenario, changes=changes)
        check_elements(vsrc.parameters, elements)
        own_val = vsrc.whole(**pk)
        tuned_val = prepared(vsrc, elements, kwargs)[0].whole(**pk)
        held_out = f'the second run {vsrc.name}, scored whole after the start-up'
    else:
        own_val = src.validation(args.train, **pk)
        tuned_val = tsrc.validation(args.train, **pk)
        held_out = (f'the later {100 * (1 - args.train):.0f} % of the samples (the identifier '
                    'runs over every sample; only these are scored)')
    out = fresh_dir(output_dir(args.out, '--out') / f'{src.name}-tune')
    t0 = time.perf_counter()
    with make_runner(args.scheduler) as runner:
        result = cma_search(lambda members: runner.map([fit], [members])[0], space,
                            args.budget, args.seed, args.popsize)
        search_s = time.perf_counter() - t0
        best_values, best = result.best
        problems = [src.problem(args.train, **pk), fit]
        batches = [[{}], [best.member]]
        if own_val is not None:
            problems += [own_val, tuned_val]
            batches += [[{}], [best.member]]
        checks = [b[0] for b in runner.map(problems, batches, metrics='all')]
        where = runner.where
    rows_fit = [("the scenario's own", checks[0].scores | {'objective': checks[0].objective}),
                ('tuned', checks[1].scores | {'objective': checks[1].objective})]
    rows_val = [] if own_val is None else [
        ("the scenario's own", checks[2].scores | {'objective': checks[2].objective}),
        ('tuned', checks[3].scores | {'objective': checks[3].objective})]
    frag = o.fragment(src.parameters, best.member, elements)
    tuned_flat = dict(tsrc.parameters) | best.member
    gains = ', '.join(f'{k} = {v:.4g}' for k, v in best_values.items())
    command = ' '.join(['ebf_identifier tune', args.source,
                        f'--vary {",".join(elements)}', f'--objective {args.objective}',
                        f'--budget {args.budget}', f'--seed {args.seed}']
                       + (['--tune-c'] if args.tune_c else [])
                       + ([f'--validate {args.validate}'] if args.validate else [])
                       + ([f'--train {args.train:g}'] if args.train != 0.5 else []))
    md = [f'# {src.name}: tuned gains', '',
          f'`{command}`', '',
          f'Objective: **{args.objective}** ({pk["horizon"]:g} s horizon for free_run), plus '
          f'{100:g} % per divergence-guard restart and {args.drift_weight:g} x drift '
          f'(ebf_identifier/studies/tuning/objectives.py). Fitted on the first '
          f'{100 * args.train:.0f} % of the {len(src.samples["t_ns"])} samples, scored from '
          f't = {fit.samples["t"][fit.score_from]:.2f} s; held out: {held_out}.', '',
          f'CMA-ES: {result.evaluations} members in {len(result.generations)} generations of '
          f'{result.popsize}, seed {args.seed}, {where}, {search_s:.1f} s. Gains searched on a '
          f'log scale within {args.gain_bounds[0]:g}..{args.gain_bounds[1]:g}'
          + (f', |c| within {args.c_bounds[0]:g}..{args.c_bounds[1]:g} 1/s' if args.tune_c
             else '') + '.', '',
          f'Tuned: {gains} (best of generation '
          f'{next(g for g, v, r in result.evaluated() if r is best)}).', '',
          '## On the fitted part', ''] + o.score_table(rows_fit) + [
          '', '## Held out', ''] + (o.score_table(rows_val) if rows_val else
                                    ['(nothing held out: --train 1)']) + [
          '', "\"The scenario's own\" are its gains as shipped (with their schedules); scores in "
          '%, divergences a count.', '',
          '## Landscape', '', '![objective against each gain](landscape.png)', '',
          '## Convergence', '', '![objective over the generations](convergence.png)', '',
          'Files: `tuned.yaml` (the fragment: give it after the scenario, `--params-file '
          'SCENARIO --params-file tuned.yaml`), `tuned_scenario.yaml` (the whole scenario: '
          '`run`, `offline`), `evaluations.csv` (every member).', '']
    with OutputGroup() as group:
        with atomic_write(out / 'tuned.yaml', 'w', group=group) as fh:
            fh.write(o.fragment_yaml(frag, [f'{src.name}: gains tuned by `{command}`',
                                            f'objective {args.objective} = {best.objective:.4g} %'
                                            ' on the fitted part; see report.md']))
        with atomic_write(out / 'tuned_scenario.yaml', 'w', group=group) as fh:
            fh.write(o.fragment_yaml(tuned_flat, [f'{src.name} with the gains of `{command}`']))
        o.evaluations_csv(out / 'evaluations.csv', result, group=group)
        o.save_figure(o.landscape_figure(result, f'{src.name}: objective against each gain'),
                      out / 'landscape.png', group=group)
        o.save_figure(o.convergence_figure(result, f'{src.name}: convergence'),
                      out / 'convergence.png', group=group)
        with atomic_write(out / 'report.md', 'w', group=group) as fh:
            fh.write('\n'.join(md))
    print(f'{src.name}: {result.evaluations} members, {len(result.generations)} generations, '
          f'{where}, {search_s:.1f} s')
    print(f'tuned: {gains}')
    print(f'{args.objective}: fitted {checks[1].objective:.4g} % (own gains '
          f'{checks[0].objective:.4g} %)' + ('' if own_val is None else
                                             f'; held out {checks[3].objective:.4g} % (own '
                                             f'{checks[2].objective:.4g} %)'))
    print(f'fragment: {out / "tuned.yaml"}')
    print(f'report:   {out / "report.md"}')
    return 0
