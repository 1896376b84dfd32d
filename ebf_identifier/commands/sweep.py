"""``ebf_identifier sweep SOURCE... --grid NAME=V1,V2,...``: a grid of gains over scenarios or
bags, in-process or on a Dask cluster (docs/tuning.md)."""

import csv
import io
import itertools
import math
import pathlib
import time

from ebf_identifier.commands.tune import add_source_arguments
from ebf_identifier.core.errors import UserError

HELP = ('evaluate a grid of gains (and C) on scenarios, bags or folders of bags, '
        'in-process or on a Dask cluster; write a table of every score')


def add_arguments(parser):
    """Options of ``sweep``."""
    from ebf_identifier.studies.tuning.problem import OBJECTIVES
    parser.add_argument('sources', nargs='+', metavar='SOURCE',
                        help='scenario names or files, bags (folder or .mcap), or folders of '
                             'bags (every bag directly inside)')
    parser.add_argument('--grid', action='append', required=True, metavar='NAME=V1,V2,...',
                        help="values of an element's gain ('g21=10,100,1000') or of C = c I "
                             "('C=-5,-20,-50'); repeatable, the grid is their product")
    parser.add_argument('--objective', choices=sorted(OBJECTIVES), default='free_run',
                        help='the score the table is sorted by (default free_run)')
    parser.add_argument('--claims', action='store_true',
                        help="also judge the thesis's claims about each scenario "
                             '(config/claims/thesis.yaml, as reproduce does) on every member')
    parser.add_argument('--batch-size', type=int, default=None,
                        help='members per batch, one task each (default: a whole grid per '
                             'source)')
    parser.add_argument('--out', default='runs/sweep', help='output folder')
    add_source_arguments(parser)


def parse_grid(items) -> list[tuple[str, list[float]]]:
    """``['g21=10,100', 'C=-5,-20']`` -> ``[('g21', [10.0, 100.0]), ('C', [-5.0, -20.0])]``.

    :raises UserError: a malformed item, a repeated name, a gain <= 0 or a c >= 0.
    """
    out, seen = [], set()
    for item in items:
        name, sep, text = item.partition('=')
        name = name.strip()
        if name.lower() == 'c':
            name = 'C'
        else:
            name = name.lower()
        try:
            values = [float(v) for v in text.split(',')]
        except ValueError:
            values = []
        if not sep or not name or not values:
            raise UserError(f'--grid {item!r}: expected NAME=V1,V2,..., e.g. g21=10,100,1000 '
                            'or C=-5,-20,-50')
        if name in seen:
            raise UserError(f'--grid {name}: given twice')
        seen.add(name)
        bad = [v for v in values if not math.isfinite(v) or (v >= 0 if name == 'C' else v <= 0)]
        if bad:
            want = 'negative (C = c I, c < 0)' if name == 'C' else 'positive gains'
            raise UserError(f'--grid {name}: expected {want}, got {bad}')
        out.append((name, values))
    return out


def expand_sources(sources) -> list[str]:
    """Each source, a folder of bags replaced by the bags directly inside it (sorted)."""
    from ebf_identifier.studies.tuning.problem import is_bag
    out = []
    for s in sources:
        p = pathlib.Path(s)
        if p.is_dir() and not is_bag(p):
            bags = sorted(str(c) for c in p.iterdir() if is_bag(c))
            if not bags:
                raise UserError(f'{p}: a folder with no bag in it (a bag is a folder with '
                                'metadata.yaml, or an .mcap file)')
            out += bags
        else:
            out.append(s)
    return out


def main(args) -> int:
    """Evaluate the grid on every source; write ``sweep.csv`` and ``sweep.md``."""
    from ebf_identifier.commands.tune import prepared
    from ebf_identifier.core.scenario import from_parameters
    from ebf_identifier.io.paths import OutputGroup
    from ebf_identifier.io.paths import atomic_write
    from ebf_identifier.io.paths import fresh_dir
    from ebf_identifier.io.paths import output_dir
    from ebf_identifier.offline.replay import parse_set
    from ebf_identifier.studies.tuning.output import score_table
    from ebf_identifier.studies.tuning.problem import check_elements
    from ebf_identifier.studies.tuning.problem import load_source
    from ebf_identifier.studies.tuning.runners import make_runner

    grid = parse_grid(args.grid)
    if args.batch_size is not None and args.batch_size < 1:
        raise UserError(f'--batch-size {args.batch_size}: expected >= 1')
    names = [n for n, _ in grid]
    changes = parse_set(args.set)
    pk = {'objective': args.objective, 'horizon': args.horizon,
          'drift_weight': args.drift_weight}
    problems, batches, owners = [], [], []
    labels = []
    for source in expand_sources(args.sources):
        src = load_source(source, scenario=args.scenario, changes=changes)
        own = from_parameters(src.parameters).identifier.varying()
        grid_elements = check_elements(src.parameters, [n for n in names if n != 'C'])
        elements = own + [e for e in grid_elements if e not in own]
        tsrc, space = prepared(src, elements, {'tune_c': 'C' in names})
        problem = tsrc.whole(**pk)
        members = []
        for combo in itertools.product(*[v for _, v in grid]):
            z = space.start()
            for name, v in zip(names, combo):
                z[space.names.index(name)] = math.log10(abs(v))
            members.append(space.member(z))
        size = args.batch_size or len(members)
        for i in range(0, len(members), size):
            problems.append(problem)
            batches.append(members[i:i + size])
            owners.append(len(labels))
        labels.append((src.name, list(itertools.product(*[v for _, v in grid]))))
    out = fresh_dir(output_dir(args.out, '--out') / 'sweep')
    t0 = time.perf_counter()
    with make_runner(args.scheduler) as runner:
        results = runner.map(problems, batches,
                             metrics=('all', 'claims') if args.claims else 'all')
        where = runner.where
    elapsed = time.perf_counter() - t0
    by_source = [[] for _ in labels]
    for owner, batch in zip(owners, results):
        by_source[owner] += batch
    keys = sorted({k for rs in by_source for r in rs for k in r.scores})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(['source'] + names + ['objective'] + keys + ['error', 'notes'])
    md = [f'# Sweep: {len(labels)} source(s) x {len(labels[0][1])} grid points, objective '
          f'{args.objective}', '',
          f'{len(batches)} batches, {where}, {elapsed:.1f} s. Grid: '
          + '; '.join(f'{n} in {{{", ".join(f"{v:g}" for v in vs)}}}' for n, vs in grid)
          + '. Scores in % over each whole run after the start-up (divergences a count).', '']
    for (name, combos), rs in zip(labels, by_source):
        rows = []
        for combo, r in zip(combos, rs):
            w.writerow([name] + [repr(v) for v in combo] + [repr(r.objective)]
                       + [repr(r.scores.get(k, '')) for k in keys]
                       + [r.error or '', ' | '.join(r.notes)])
            label = ', '.join(f'{n} = {v:g}' for n, v in zip(names, combo))
            extra = {'judged': ' '.join(note.split(':')[0] for note in r.notes)} \
                if r.notes else {}
            rows.append((label, r.scores | {'objective': r.objective} | extra))
        best = min(range(len(rs)), key=lambda i: rs[i].objective)
        md += [f'## {name}', '', f'Best: {rows[best][0]} ({args.objective} '
               f'{rs[best].objective:.4g} %).', ''] + score_table(rows) + ['']
        print(f'{name}: best {rows[best][0]}: {args.objective} {rs[best].objective:.4g} %')
    with OutputGroup() as group:
        with atomic_write(out / 'sweep.csv', 'w', group=group) as fh:
            fh.write(buf.getvalue())
        with atomic_write(out / 'sweep.md', 'w', group=group) as fh:
            fh.write('\n'.join(md))
    print(f'{sum(len(b) for b in batches)} members in {len(batches)} batches, {where}, '
          f'{elapsed:.1f} s')
    print(f'table: {out / "sweep.md"} and {out / "sweep.csv"}')
    return 0
