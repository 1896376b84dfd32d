"""``ebf_identifier reproduce``: every thesis experiment offline, reports, docs/reproduction.md."""

from ebf_identifier.studies.reproduce import reproduce

HELP = ('run every scenario in config/ with the offline sampled core, write each report and '
        'the reproduction document (thesis results vs. measured, with verdicts)')


def add_arguments(parser):
    """Options of ``reproduce``."""
    parser.add_argument('--out', default='runs/reproduce',
                        help='folder for the runs; each call makes a new <date>-<time> folder '
                             'in it (default: runs/reproduce)')
    parser.add_argument('--doc', default='docs/reproduction.md',
                        help='the Markdown document to (re)write; its figures go to figures/ '
                             'beside it (default: docs/reproduction.md)')
    parser.add_argument('--duration-scale', type=float, default=1.0,
                        help='factor on every scenario duration, 0 < F <= 1 (default 1.0; '
                             'short runs for tests)')
    parser.add_argument('--jobs', type=int, default=None,
                        help='worker processes drawing the reports (default: one per CPU this '
                             'process may use; 1: none)')


def main(args) -> int:
    """Run, judge, write; print one verdict per experiment."""
    doc = reproduce(args.out, args.doc, duration_scale=args.duration_scale, jobs=args.jobs)
    print(f'document: {doc}')
    return 0
