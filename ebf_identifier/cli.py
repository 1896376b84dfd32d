"""The project's one command line: ``python -m ebf_identifier <subcommand> ...``.

Each subcommand is a module in :mod:`ebf_identifier.commands` with ``HELP`` (one line),
``add_arguments(parser)`` and ``main(args) -> int`` (the ros2cli verb shape). Every failure
ends as one line on stderr, ``ebf_identifier <command>: error: ...``, never a traceback:

- errors that users cause (bad scenario, bad bag, bad path) are
  :class:`ebf_identifier.core.errors.UserError`: exit code 2 (or the error's ``exit_code``, e.g.
  128 + signal for a run a signal stopped);
- the last line of defence: an :class:`OSError` that reached here (a full disk, a read-only
  file system, a path that vanished, permission) names the path and the reason: exit code
  :data:`EXIT_OS_ERROR` (74, ``EX_IOERR`` of sysexits.h), so a script can tell "the system
  refused" from "the input is wrong";
- Ctrl-C anywhere else ends with 130;
- anything else is a bug of ours: one line ``internal error (a bug): <type>: <message>``
  and exit code :data:`EXIT_BUG` (70, ``EX_SOFTWARE``); ``EBF_TRACEBACK=1`` shows the
  traceback instead.
"""

import argparse
import errno
import importlib
import os
import pkgutil
import sys

from ebf_identifier import commands
from ebf_identifier.core.errors import UserError

#: Exit code of an OSError that reached the command line (sysexits.h EX_IOERR).
EXIT_OS_ERROR = 74
#: Exit code of an unexpected exception, a bug (sysexits.h EX_SOFTWARE).
EXIT_BUG = 70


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


def os_error_line(exc: OSError) -> str:
    """One line for an OSError: the path(s) and the reason (``'out/a.png: No space left on
    device (ENOSPC)'``)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.errno in errno.errorcode:
        reason = f'{reason} ({errno.errorcode[exc.errno]})'
    paths = [os.fsdecode(p) for p in (exc.filename, exc.filename2) if p is not None]
    line = f'{" -> ".join(paths)}: {reason}' if paths else reason
    return one_line(line)


def one_line(text: str) -> str:
    """``text`` with line breaks and other control characters shown escaped."""
    return ''.join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def main(argv=None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    where = f'ebf_identifier {args.command}'
    try:
        return int(args._main(args) or 0)
    except UserError as exc:
        _say(f'{where}: error: {one_line(exc)}')
        return int(getattr(exc, 'exit_code', 2))
    except KeyboardInterrupt:
        _say(f'{where}: interrupted')
        return 130
    except OSError as exc:
        _say(f'{where}: error: {os_error_line(exc)}')
        return EXIT_OS_ERROR
    except Exception as exc:  # noqa: BLE001 -- the last line of defence, see the docstring
        if os.environ.get('EBF_TRACEBACK'):
            raise
        _say(f'{where}: internal error (a bug): {type(exc).__name__}: '
             f'{one_line(str(exc)[:300])}')
        return EXIT_BUG


def _say(line: str) -> None:
    """Print one line on stderr, unless stderr is gone (a closed terminal)."""
    try:
        print(line, file=sys.stderr, flush=True)
    except OSError:
        pass


if __name__ == '__main__':
    sys.exit(main())
