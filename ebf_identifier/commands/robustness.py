"""``ebf_identifier robustness``: the noise experiment of the adaptive laws, docs/robustness.md."""

from ebf_identifier.studies.robustness import DURATION
from ebf_identifier.studies.robustness import robustness

HELP = ('run the EBF/STOL sinusoid and the spring with measurement noise, with the thesis law '
        'and each robust modification, and write the robustness document')


def add_arguments(parser):
    """Options of ``robustness``."""
    parser.add_argument('--out', default='runs/robustness',
                        help='folder for the run (a copy of the document goes there)')
    parser.add_argument('--doc', default='docs/robustness.md',
                        help='the Markdown document to (re)write; its figures go to figures/ '
                             'beside it (default: docs/robustness.md)')
    parser.add_argument('--duration', type=float, default=DURATION,
                        help=f'length of every run, s (default {DURATION:g})')


def main(args) -> int:
    """Run and write; print one line per run."""
    command = (f'ebf_identifier robustness --out {args.out} --doc {args.doc}'
               + (f' --duration {args.duration:g}' if args.duration != DURATION else ''))
    doc = robustness(args.out, args.doc, duration=args.duration, command=command)
    print(f'document: {doc}')
    return 0
