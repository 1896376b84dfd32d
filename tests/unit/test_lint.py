"""Static checks: no unused imports, undefined names or dead assignments (pyflakes)."""

import pathlib
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_pyflakes_clean():
    paths = [str(REPO / p) for p in ('ebf_identifier', 'tests', 'bench', 'tools', 'setup.py')]
    out = subprocess.run([sys.executable, '-m', 'pyflakes', *paths], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
