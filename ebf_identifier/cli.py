"""The project's command line: ``python -m ebf_identifier <subcommand>``."""

import sys


def main(argv=None) -> int:
    print('ebf_identifier: subcommands come with the core issue', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
