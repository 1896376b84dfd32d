"""The project's one command line: ``python -m ebf_identifier <subcommand> ...``.

Each subcommand is a module in :mod:`ebf_identifier.commands` with ``HELP`` (one line),
``add_arguments(parser)`` and ``main(args) -> int`` (the ros2cli verb shape). Errors that
users cause (bad scenario, bad bag, bad path) are :class:`ebf_identifier.errors.UserError`
and end as one line on stderr with exit code 2 (or the error's ``exit_code``, e.g. 128 +
signal for a run a signal stopped), never a traceback; Ctrl-C anywhere else ends with 130.
"""

import argparse
import importlib
import pkgutil
import sys

from ebf_identifier import commands
from ebf_identifier.errors import UserError


def build_parser() -> argparse.ArgumentParser:
    """Build the parser with one sub-parser per module of ebf_identifier.commands."""
    parser = argparse.ArgumentParser(
        prog='ebf_identifier',
        description='Online identification of nonlinear dynamics (Narendra Lyapunov scheme) '
                    'on a ROS 2 graph, after the EBF/STOL thesis.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f'{commands.__name__}.{info.name}')
        name = getattr(module, 'NAME', info.name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_main=module.main)
    return parser


def main(argv=None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._main(args) or 0)
    except UserError as exc:
        print(f'ebf_identifier {args.command}: error: {exc}', file=sys.stderr)
        return int(getattr(exc, 'exit_code', 2))
    except KeyboardInterrupt:
        print(f'ebf_identifier {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
