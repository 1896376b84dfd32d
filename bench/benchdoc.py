"""The benchmarks' one document, ``docs/benchmarks.md``: each benchmark writes its own section.

Every ``bench/bench_*.py`` ends in ``sys.exit(benchdoc.run(main, __file__))``: the benchmark
runs as before, printing its figures, and what it printed replaces its section of the
document, with the date (UTC), the machine (CPUs, system), the load average at its start and
at its end, the command and the exit code. A benchmark that raises writes nothing. The
figures are measured where the benchmark ran: the section says where and how busy the
machine was, nothing is edited by hand (docs/benchmarks.md says so at its top).

``EBF_BENCH_DOC``: another file to write (e.g. to try a benchmark without touching the
document), or ``off``: none. A helper invocation of a benchmark script (``bench_load.py
publish``: the feeder process it starts) writes nothing.
"""

import contextlib
import datetime
import fcntl
import io
import os
import pathlib
import platform
import re
import shlex
import sys
import tempfile

__all__ = ['DOC', 'run', 'write_section']

REPO = pathlib.Path(__file__).resolve().parents[1]
#: the document
DOC = REPO / 'docs' / 'benchmarks.md'

HEADER = '''# Benchmarks

The figures of the benchmarks in `bench/`, each section written by its benchmark when it
last ran (`make bench` runs them all; `tools/env.sh python bench/<name>.py` one). Nothing
here is edited by hand: run the benchmark again to renew its section. Each says when and on
what it ran and how busy the machine was (its load average at the start and at the end of
the run: on a shared machine timings are noisy, which is why every benchmark prints ratios
against a baseline measured in the same run). Goals and how each is measured: the README's
"Benchmarks" and the docstring of each script.
'''

_BEGIN = '<!-- bench:{} -->'
_END = '<!-- /bench:{} -->'


class _Tee(io.TextIOBase):
    """Writes to the terminal and keeps a copy."""

    def __init__(self, stream):
        self.stream, self.copy = stream, io.StringIO()

    def write(self, text):
        self.copy.write(text)
        return self.stream.write(text)

    def flush(self):
        self.stream.flush()

    def isatty(self):
        return self.stream.isatty()

    def fileno(self):
        return self.stream.fileno()


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f'{one:.2f}, {five:.2f}, {fifteen:.2f}'


def run(main, script: str, *, helpers=()) -> int:
    """Run benchmark ``main()`` and write what it printed to its section; its exit code.

    :param script: the benchmark's ``__file__`` (its section's name).
    :param helpers: first arguments that make the script a helper process (it then runs as
        it is, and writes nothing).
    """
    name = pathlib.Path(script).name
    if sys.argv[1:2] and sys.argv[1] in helpers:
        return int(main() or 0)
    target = os.environ.get('EBF_BENCH_DOC', str(DOC))
    started, load_before = datetime.datetime.now(datetime.timezone.utc), _load()
    tee = _Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        code = main()
    code = int(code or 0)
    if target != 'off':
        command = 'tools/env.sh python ' + ' '.join(
            shlex.quote(a) for a in [f'bench/{name}', *sys.argv[1:]])
        write_section(pathlib.Path(target), name, tee.copy.getvalue(), started=started,
                      load_before=load_before, load_after=_load(), command=command, code=code)
        print(f'({name}: figures written to {_shown(pathlib.Path(target))})')
    return code


def _shown(path: pathlib.Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def section_text(name: str, output: str, *, started, load_before: str, load_after: str,
                 command: str, code: int) -> str:
    """The section of benchmark ``name``: where, when and how it ran, then its output."""
    cpus = os.cpu_count()
    body = output.rstrip('\n').replace('```', "'''")
    return '\n'.join([
        _BEGIN.format(name), f'## {name}', '',
        f'Ran {started:%Y-%m-%d %H:%M} UTC on {cpus} CPUs ({platform.system()} '
        f'{platform.machine()}, Python {platform.python_version()}); load average '
        f'(1, 5, 15 min) {load_before} at the start, {load_after} at the end; exit code '
        f'{code}{" (a goal not met)" if code else ""}.', '',
        f'    {command}', '', '```text', body, '```', _END.format(name), ''])


def write_section(path: pathlib.Path, name: str, output: str, **how) -> None:
    """Replace (or add) the section of ``name`` in the document at ``path``, atomically;
    the sections stay in the order of their names."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(pathlib.Path(tempfile.gettempdir()) / 'ebf_identifier-benchdoc.lock', 'a') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)          # two benchmarks at once: one after the other
        text = path.read_text() if path.exists() else HEADER
        pattern = re.compile(r'<!-- bench:(\S+) -->\n.*?<!-- /bench:\1 -->\n', re.S)
        sections = {m.group(1): m.group(0) for m in pattern.finditer(text)}
        head = text[:m.start()] if (m := pattern.search(text)) else text.rstrip('\n') + '\n\n'
        sections[name] = section_text(name, output, **how)
        out = head + '\n'.join(sections[k] for k in sorted(sections))
        tmp = path.with_suffix(path.suffix + '.tmp')
        tmp.write_text(out)
        os.replace(tmp, path)
