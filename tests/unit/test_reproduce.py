"""``ebf_identifier reproduce``: the committed docs/reproduction.md is what the command writes.

The command is run here on every scenario with durations scaled by 0.1 (numbers and verdicts
then differ from the committed full-length document), and the *structure* of its document is
compared with the committed one: the same headings, the same experiments in the same order,
the same table columns, the same thesis quotes and criteria, the same figures. A change to
the command without regenerating the document (or an edit by hand) fails here.
"""

import pathlib
import re
import subprocess
import sys

import pytest

from tests.unit.test_report import HEIGHT
from tests.unit.test_report import png_size
from tests.unit.test_report import WIDTH

#: the module's fixture runs every scenario (a few minutes on a loaded 2-core machine): more
#: than pytest.ini's 300 s per test; the bound only ends a hang
pytestmark = pytest.mark.timeout(1200)

COMMITTED = pathlib.Path(__file__).resolve().parents[2] / 'docs' / 'reproduction.md'


def structure(text: str) -> dict:
    """What must not drift: headings, table shapes, quotes, criteria, figure names."""
    lines = text.splitlines()
    rows = [line for line in lines if line.startswith('| [')]
    cells = [re.split(r'(?<!\\)\|', row)[1:-1] for row in rows]
    return {
        'headings': [line for line in lines if line.startswith('#')],
        'table_headers': [line for line, after in zip(lines, lines[1:])
                          if line.startswith('| ') and after.startswith('|---')],
        'experiments': [c[0].strip() for c in cells],
        'thesis': [c[1].strip() for c in cells],
        'criteria': [c[2].strip() for c in cells],
        'claims': [c[3].count('<br>') for c in cells],
        'figures': re.findall(r'\]\((figures/[^)]+\.png)\)', text),
        'bullets': [line.split(':')[0] for line in lines if line.startswith('- ')],
    }


@pytest.fixture(scope='module')
def short_doc(tmp_path_factory):
    """The document of a reproduce run with every duration scaled by 0.1 (the real command)."""
    root = tmp_path_factory.mktemp('reproduce')
    doc = root / 'docs' / 'reproduction.md'
    proc = subprocess.run(
        [sys.executable, '-m', 'ebf_identifier', 'reproduce', '--out', str(root / 'runs'),
         '--doc', str(doc), '--duration-scale', '0.1'],
        capture_output=True, text=True, timeout=1200, cwd=root)
    assert proc.returncode == 0, proc.stderr
    return doc


def test_committed_document_exists():
    assert COMMITTED.is_file(), 'run `make reproduce` and commit docs/reproduction.md'


@pytest.mark.parametrize('part', ['headings', 'table_headers', 'experiments', 'thesis',
                                  'criteria', 'claims', 'figures', 'bullets'])
def test_structure_matches_the_committed_document(short_doc, part):
    want = structure(COMMITTED.read_text())[part]
    got = structure(short_doc.read_text())[part]
    assert got == want


def test_every_scenario_is_an_experiment(short_doc):
    from ebf_identifier.io.scenario_file import list_scenarios
    names = [re.match(r'\[(\w+)\]', e).group(1)
             for e in structure(short_doc.read_text())['experiments']]
    assert names == list_scenarios()


def test_verdicts_are_the_documented_ones(short_doc):
    rows = [line for line in short_doc.read_text().splitlines() if line.startswith('| [')]
    for row in rows:
        verdict = re.split(r'(?<!\\)\|', row)[-3]
        assert re.match(r' (\*\*(reproduced|partly|not reproduced)\*\*|\*extra \(no thesis '
                        r'claim\)\*)', verdict), verdict


def test_figures_are_copied_and_small(short_doc):
    figures = structure(short_doc.read_text())['figures']
    assert figures
    for rel in figures:
        path = short_doc.parent / rel
        assert png_size(path) == (WIDTH, HEIGHT)
        assert path.stat().st_size < 150_000


def test_committed_figures_exist_and_stay_small():
    figures = structure(COMMITTED.read_text())['figures']
    total = 0
    for rel in figures:
        path = COMMITTED.parent / rel
        assert png_size(path) == (WIDTH, HEIGHT), rel
        total += path.stat().st_size
    assert total < 3_000_000


def test_sampled_core_and_sources_are_stated():
    text = COMMITTED.read_text()
    assert 'offline sampled core' in text and 'run_sampled' in text and 'run_joint' in text
    assert 'OCR' in text and 'git commit:' in text and '- date:' in text
    assert 'A Scheme for Identification of a Set of Nonlinear Equations' in text
    assert '`thesis_tables.yaml`' in text and '`config/claims/thesis.yaml`' in text


@pytest.mark.parametrize('args,match', [
    (['--duration-scale', '0'], '--duration-scale: expected 0 < F <= 1'),
    (['--duration-scale', '2'], '--duration-scale: expected 0 < F <= 1'),
    (['--doc', 'x.txt'], 'must be a .md file'),
    (['--jobs', '0'], '--jobs: expected a whole number >= 1, got 0')],
    ids=['zero', 'above-one', 'not-md', 'no-jobs'])
def test_cli_errors_are_one_line(tmp_path, args, match):
    proc = subprocess.run([sys.executable, '-m', 'ebf_identifier', 'reproduce', '--out',
                           str(tmp_path / 'runs'), *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode != 0 and 'Traceback' not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], proc.stderr


def test_reports_drawn_in_workers_are_the_same_bytes(tmp_path):
    """The reports' figures drawn in worker processes (``jobs`` 2) are the bytes drawn in
    this process (``jobs`` 1): the document and its figures do not depend on ``jobs``."""
    from ebf_identifier.studies.reproduce import reproduce
    docs = {}
    for jobs in (1, 2):
        docs[jobs] = reproduce(tmp_path / f'runs{jobs}', tmp_path / f'doc{jobs}' / 'r.md',
                               duration_scale=0.02, names=['spring_stiffness_input_step'],
                               echo=lambda *a: None, jobs=jobs)
    figures = {jobs: sorted((doc.parent / 'figures').iterdir()) for jobs, doc in docs.items()}
    assert figures[1] and [f.name for f in figures[1]] == [f.name for f in figures[2]]
    for a, b in zip(figures[1], figures[2]):
        assert a.read_bytes() == b.read_bytes(), a.name
