"""No absolute path of a machine in the package, its docs, its scenarios or its tests.

Shared references are cited by their file names (``thesis_tables.yaml``), the thesis by its
title and section. ``/opt/ros/<distro>`` in the README's instructions and the build tools'
``/opt/python`` are not paths of one machine and are not searched (tools/ is left out).
"""

import pathlib
import re

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

#: A path rooted in a home or work folder of some machine.
MACHINE_PATH = re.compile(r'(?<![\w.~$])/(work|home|root|Users|mnt)/\w')

FILES = sorted(p for d in ('ebf_identifier', 'docs', 'config', 'tests', 'bench')
               for p in (REPO / d).rglob('*')
               if p.suffix in ('.py', '.md', '.yaml', '.json', '.cfg', '.txt')
               and p != pathlib.Path(__file__).resolve()) + [REPO / 'README.md', REPO / 'setup.py']


@pytest.mark.parametrize('path', FILES, ids=[str(p.relative_to(REPO)) for p in FILES])
def test_no_machine_path(path):
    lines = [f'{path.relative_to(REPO)}:{k}: {line.strip()}'
             for k, line in enumerate(path.read_text(errors='replace').splitlines(), 1)
             if MACHINE_PATH.search(line)]
    assert not lines, '\n'.join(lines)
