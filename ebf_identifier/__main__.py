"""``python -m ebf_identifier``: the project's command line."""

import sys

from ebf_identifier.cli import main

sys.exit(main())
