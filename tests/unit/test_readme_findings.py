"""The README's "What the thesis finds" section says only what docs/reproduction.md shows.

The section lists the experiments by verdict (``- **reproduced**: `name`, ...``). This test
reads the claims table and the generated verdicts (the joint column of the reproduction's
results table) and fails when the README calls an experiment reproduced that the document
does not, lists one under another verdict, or leaves a claimed experiment out.
"""

import pathlib
import re

from ebf_identifier.studies.reproduce.runner import claims_table

ROOT = pathlib.Path(__file__).resolve().parents[2]
VERDICTS = ('reproduced', 'partly', 'not reproduced')


def _section() -> list[str]:
    """The section's paragraphs and bullets, each joined into one line."""
    text = (ROOT / 'README.md').read_text().splitlines()
    start = next(i for i, line in enumerate(text) if line.startswith('## What the thesis finds'))
    end = next(i for i in range(start + 1, len(text)) if text[i].startswith('## '))
    out = []
    for line in text[start + 1:end]:
        if out and line.startswith('  ') and out[-1]:
            out[-1] += ' ' + line.strip()
        elif out and line and not line.startswith('- ') and out[-1] and not out[-1].startswith('- '):
            out[-1] += ' ' + line
        else:
            out.append(line)
    return out


def _documented() -> dict[str, str]:
    """The joint verdict of each experiment in docs/reproduction.md."""
    out = {}
    for line in (ROOT / 'docs' / 'reproduction.md').read_text().splitlines():
        if line.startswith('| ['):
            cells = re.split(r'(?<!\\)\|', line)[1:-1]
            name = re.match(r'\s*\[([^\]]+)\]', cells[0]).group(1)
            m = re.match(r'\s*\*\*([a-z ]+)\*\*', cells[4])
            out[name] = m.group(1) if m else 'extra'
    return out


def _listed() -> dict[str, str]:
    """Scenario -> the verdict the README lists it under."""
    out = {}
    for line in _section():
        m = re.match(r'- \*\*(reproduced|partly|not reproduced)\*\*', line)
        if m:
            for name in re.findall(r'`([A-Za-z0-9_]+)`', line):
                assert name not in out, f'README lists {name} twice'
                out[name] = m.group(1)
    return out


def test_every_claimed_experiment_is_listed_once_under_its_documented_verdict():
    documented, listed = _documented(), _listed()
    claimed = set(claims_table())
    assert set(listed) == claimed, sorted(claimed ^ set(listed))
    for name, verdict in listed.items():
        assert documented[name] == verdict, (name, verdict, documented[name])


def test_no_line_of_the_section_calls_an_experiment_reproduced_that_is_not():
    documented = _documented()
    for line in _section():
        words = re.sub(r'not reproduced', '', line)
        if 'reproduced' not in words:
            continue
        for name in re.findall(r'`([A-Za-z0-9_]+)`', line):
            if name in documented and not line.startswith(('- **partly**',
                                                           '- **not reproduced**')):
                assert documented[name] == 'reproduced', (name, line)
