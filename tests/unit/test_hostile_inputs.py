"""Hostile inputs through the command line: one line, the right exit code, never a traceback.

The corpus is ``tests/data/hostile/``: ``cases.yaml`` (files given to commands, each with the
one-line error it must produce) and ``samples.yaml`` (samples the identifier must refuse).
Files that cannot be stored (a FIFO, a symlink loop, a file over the size bound, crafted
results files) are made here, by the ``make`` name of the case.
"""

import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.core.admission import REJECT_REASONS
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.studies.reproduce.runner import scaled
from ebf_identifier.io.results import KEYS
from ebf_identifier.io.results import from_history
from ebf_identifier.io.results import save_results
from ebf_identifier.io.scenario_file import MAX_BYTES
from ebf_identifier.io.scenario_file import load_scenario

HOSTILE = pathlib.Path(__file__).resolve().parents[1] / 'data' / 'hostile'
CASES = yaml.safe_load((HOSTILE / 'cases.yaml').read_text())['cases']
SAMPLES = yaml.safe_load((HOSTILE / 'samples.yaml').read_text())


@pytest.fixture(scope='module')
def good_results(tmp_path_factory) -> pathlib.Path:
    """A valid results .npz of a short spring run, to craft broken ones from."""
    scenario = scaled(load_scenario('spring_stiffness_step'), 0.01)
    plant = scenario.make_plant()
    data = from_history(run_sampled(scenario), plant.x_ref, plant.u_ref)
    return save_results(tmp_path_factory.mktemp('good') / 'results.npz', data,
                        scenario_yaml(scenario), 'offline-sampled')


def _rewrite(good: pathlib.Path, path: pathlib.Path, change) -> pathlib.Path:
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    with open(path, 'wb') as fh:
        np.savez(fh, **arrays)
    return path


def _three_states(arrays: dict) -> None:
    """Consistent arrays of n = 3 states, m = 1 input (the spring scenario has n = 2)."""
    N = len(arrays['t'])
    arrays.update(x=np.zeros((N, 3)), x_abs=np.zeros((N, 3)))
    arrays.update({spec.name: np.zeros((N,) + spec.dims(3, 1)) for spec in FIELDS})


def _make(kind: str, where: pathlib.Path, good: pathlib.Path) -> pathlib.Path:
    """Make the case file ``kind`` in ``where``; return its path."""
    path = where / 'case'
    if kind == 'fifo':
        os.mkfifo(path)
    elif kind == 'dir':
        path.mkdir()
    elif kind == 'symlink_loop':
        (where / 'other').symlink_to(path)
        path.symlink_to(where / 'other')
    elif kind == 'dangling':
        path.symlink_to(where / 'nothing')
    elif kind == 'missing':
        pass
    elif kind == 'non_utf8_name':
        path = pathlib.Path(os.fsdecode(os.fsencode(str(where)) + b'/caf\xe9.yaml'))
    elif kind == 'huge':
        path = where / 'huge.yaml'
        path.write_text('/**:\n  ros__parameters:\n' + '# padding\n' * (MAX_BYTES // 10 + 1))
    elif kind in ('plain_file', 'under_a_file'):
        path.write_text('a file, not a folder\n')
        if kind == 'under_a_file':
            path = path / 'sub'
    elif kind == 'empty_npz':
        path = where / 'r.npz'
        path.write_bytes(b'')
    elif kind == 'text_npz':
        path = where / 'r.npz'
        path.write_text('not numpy\n')
    elif kind == 'npy_as_npz':
        path = where / 'r.npz'
        with open(path, 'wb') as fh:
            np.save(fh, np.zeros(3))
    elif kind == 'npz_corrupt':
        path = where / 'r.npz'
        blob = bytearray(good.read_bytes())
        blob[len(blob) // 2:len(blob) // 2 + 64] = bytes(64)
        path.write_bytes(bytes(blob[:len(blob) - 30]))
    else:
        changes = {
            'npz_missing_keys': lambda a: [a.pop(k) for k in ('G', 'H', 'lyapunov')],
            'npz_wrong_shape': lambda a: a.update(G=a['G'][:, :1]),
            'npz_strings': lambda a: a.update(x=np.full(a['x'].shape, 'x')),
            'npz_no_samples': lambda a: a.update({k: a[k][:0] for k in KEYS}),
            'npz_alias_scenario': lambda a: a.update(scenario_yaml=np.array(
                'a: &a [1]\n/**:\n  ros__parameters: *a\n')),
            'npz_other_plant': _three_states,
        }
        path = _rewrite(good, where / 'r.npz', changes[kind])
    return path


def _argv(command: str, case: pathlib.Path, tmp: pathlib.Path) -> list:
    return {'offline': ['offline', case, '--out', tmp / 'out'],
            'run': ['run', case, '--out', tmp / 'out', '--no-report'],
            'report': ['report', case, '--out', tmp / 'report'],
            'out': ['offline', 'spring_stiffness_step', '--out', case],
            'reproduce_out': ['reproduce', '--out', case, '--duration-scale', '0.01'],
            'reproduce_doc': ['reproduce', '--doc', case / 'x.md', '--out', tmp / 'rep'],
            }[command]


def _cli(argv: list, timeout: float = 120) -> subprocess.CompletedProcess:
    # bytes, so a non-UTF-8 name passes through unchanged
    return subprocess.run([os.fsencode(sys.executable), b'-m', b'ebf_identifier',
                           *map(os.fsencode, argv)], capture_output=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def assert_one_line(proc: subprocess.CompletedProcess, command: str, pattern: str,
                    code: int) -> str:
    """Exactly one line on stderr, the command's error prefix, ``pattern``, exit ``code``."""
    err = proc.stderr.decode('utf-8', 'replace')
    lines = [line for line in err.splitlines() if line.strip()]
    assert 'Traceback' not in err, err
    assert len(lines) == 1, err
    assert re.match(rf'ebf_identifier {command}: error: ', lines[0]), lines[0]
    assert 'internal error' not in lines[0], lines[0]
    assert re.search(pattern, lines[0]), (pattern, lines[0])
    assert proc.returncode == code, (proc.returncode, lines[0])
    return lines[0]


PARAMS = [pytest.param(case, command, id=f'{case["id"]}-{command}')
          for case in CASES for command in case['commands']]


@pytest.mark.parametrize(('case', 'command'), PARAMS)
def test_hostile_input_gives_one_line(case, command, tmp_path, good_results):
    """Each corpus case, through each of its commands: one line, the expected error."""
    if 'file' in case:
        path = HOSTILE / case['file']
    else:
        path = _make(case['make'], tmp_path, good_results)
    proc = _cli(_argv(command, path, tmp_path))
    name = {'out': 'offline', 'reproduce_out': 'reproduce',
            'reproduce_doc': 'reproduce'}.get(command, command)
    assert_one_line(proc, name, case['error'], case['exit'])
    # nothing was written for a refused input
    assert not any((tmp_path / 'out').glob('**/*.npz'))
    assert not (tmp_path / 'report').exists() or not any((tmp_path / 'report').iterdir())


def test_corpus_covers_every_command_and_file_exists():
    """Every stored case file exists; every command of the manifest is known."""
    for case in CASES:
        assert ('file' in case) != ('make' in case), case['id']
        if 'file' in case:
            assert (HOSTILE / case['file']).is_file(), case['file']
        assert set(case['commands']) <= {'offline', 'run', 'report', 'out', 'reproduce_out',
                                         'reproduce_doc'}, case['id']
    assert len({c['id'] for c in CASES}) == len(CASES)


# ---------------------------------------------------------------------------- samples
def _vector(spec: dict, key: str) -> list:
    return [0.0] * spec[f'{key}_len'] if f'{key}_len' in spec else spec[key]


def _stamp(spec, dt_ns: int) -> int:
    t = spec['t_ns']
    return int(t.split('*')[1]) * dt_ns if isinstance(t, str) else int(t)


@pytest.mark.parametrize('case', SAMPLES['cases'], ids=[c['id'] for c in SAMPLES['cases']])
def test_hostile_sample_is_rejected_and_changes_nothing(case):
    """The identifier refuses each hostile sample with its reason and takes the next good one."""
    scenario = load_scenario('spring_stiffness_step')
    core = scenario.make_identifier()
    dt_ns = round(scenario.dt * 1e9)
    good = SAMPLES['good']
    for spec in good[:case['before']]:
        core.update(_stamp(spec, dt_ns), spec['x'], spec['u'], index=spec['index'])
    spec = case['sample']
    assert case['reason'] in REJECT_REASONS
    with pytest.raises(SampleRejected) as info:
        core.update(_stamp(spec, dt_ns), _vector(spec, 'x'), _vector(spec, 'u'),
                    index=spec['index'])
    assert info.value.reason == case['reason']
    assert '\n' not in str(info.value)
    after = case.get('after', good[case['before']])
    est = core.update(_stamp(after, dt_ns), after['x'], after['u'], index=after['index'])
    assert est.index == after['index']
