"""``ebf_identifier report SOURCE``: figures and summary of one run, from a bag or results."""

import pathlib

HELP = 'write the report of a run (figures, summary.md, summary.json) from a bag or results .npz'


def add_arguments(parser):
    """Options of ``report``."""
    parser.add_argument('source', help='bag directory, .mcap file or results .npz of a run')
    parser.add_argument('--out', default=None,
                        help="output folder (default: <source's folder>/report); existing "
                             'report files are never overwritten')
    parser.add_argument('--train', type=float, default=0.5,
                        help='a mapped system\'s bag (docs/own_system.md): fraction of the '
                             'samples its linear model is fitted on (default 0.5)')
    parser.add_argument('--horizon', type=float, default=1.0,
                        help='a mapped system\'s bag: free-run prediction horizon, s '
                             '(default 1.0)')


def main(args) -> int:
    """Write the report and print where it is."""
    from ebf_identifier.offline.report import write_report
    source = pathlib.Path(args.source)
    out = pathlib.Path(args.out) if args.out else source.parent / 'report'
    md = write_report(source, out, train=args.train, horizon=args.horizon)
    print(f'report: {md}')
    return 0
