"""``ebf_identifier info BAG``: what ``ros2 bag info`` shows, for the project's MCAP bags."""

import argparse
import sys

from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import format_info

NAME = 'info'
HELP = 'print a summary of a bag (like ros2 bag info), checking every chunk'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``info``.

    :param parser: The sub-parser.
    """
    parser.add_argument('bag', help='bag directory (with metadata.yaml or <name>_0.mcap) '
                                    'or an .mcap file')
    parser.add_argument('--check-types', action='store_true',
                        help='fail if a topic type is not installed here (as replay would)')


def main(args: argparse.Namespace) -> int:
    """Print the summary; a damaged or unreadable bag raises BagError (one line, exit 2).

    :param args: Parsed arguments.
    """
    reader = BagReader(args.bag)
    reader.verify()
    if args.check_types:
        reader.require_types()
    for warning in reader.warnings:
        print(f'ebf_identifier info: warning: {warning}', file=sys.stderr)
    print(format_info(reader))
    return 0
