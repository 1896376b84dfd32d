"""The run report: figures (real PNGs of the fixed size), summary numbers, refusals, the CLI.

The numbers of ``summary.json`` are recomputed here from the run's arrays with plain numpy
(:func:`expected_summary`), not with :mod:`ebf_identifier.core.metrics`; the integration test
``tests/integration/test_report_bag.py`` does the same from a recorded bag decoded by
``mcap_ros2``.
"""

import json
import math
import os
import pathlib
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest
import yaml

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io.scenario_file import flatten
from ebf_identifier.core.errors import UserError

WIDTH, HEIGHT = 900, 500
SPRING_FIGURES = ['controls.png', 'states.png', 'error_x1.png', 'error_x2.png',
                  'coefficients.png', 'lyapunov.png']
STRIDE = 10


# ---------------------------------------------------------------------------- helpers
def png_size(path: pathlib.Path) -> tuple[int, int]:
    """(width, height) of a PNG, after checking its signature, IHDR CRC and image data."""
    raw = path.read_bytes()
    assert raw[:8] == b'\x89PNG\r\n\x1a\n', f'{path}: not a PNG signature'
    pos, chunks, size = 8, [], None
    while pos < len(raw):
        (length,) = struct.unpack('>I', raw[pos:pos + 4])
        kind = raw[pos + 4:pos + 8]
        body = raw[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack('>I', raw[pos + 8 + length:pos + 12 + length])
        assert zlib.crc32(kind + body) == crc, f'{path}: bad CRC in {kind!r}'
        if kind == b'IHDR':
            size = struct.unpack('>II', body[:8])
        chunks.append((kind, body))
        pos += 12 + length
    assert chunks[0][0] == b'IHDR' and chunks[-1][0] == b'IEND'
    pixels = zlib.decompress(b''.join(b for k, b in chunks if k == b'IDAT'))
    assert len(pixels) > size[1], f'{path}: no image data'
    return size


def subsample(n: int) -> np.ndarray:
    """Every STRIDE-th sample and the last (the report's documented reference samples)."""
    idx = list(range(0, n, STRIDE))
    if idx[-1] != n - 1:
        idx.append(n - 1)
    return np.array(idx)


def expected_summary(t, x, x_abs, e, e_lin, pct, pct_lin, G, H, lyap, scenario_yaml) -> dict:
    """The numbers of summary.json for a spring run, from arrays, with numpy only.

    The spring's reference coefficients are written out here: g21 = -(1 + x1^2),
    g22 = -5 (1 + eps1 x1^2), h21 = 1 + eps2 x2^2 (docs/plants.md).
    """
    params = flatten(yaml.safe_load(scenario_yaml)['/**']['ros__parameters'])
    eps1, eps2 = params['plant.eps1'], params['plant.eps2']
    errors = []
    for i, (name, unit) in enumerate((('x1', '-'), ('x2', '-'))):
        mx, ml = np.max(np.abs(e[:, i])), np.max(np.abs(e_lin[:, i]))
        rm, rl = np.sqrt(np.mean(e[:, i] ** 2)), np.sqrt(np.mean(e_lin[:, i] ** 2))
        p, pl = np.abs(pct[:, i]), np.abs(pct_lin[:, i])
        errors.append({'state': name, 'unit': unit, 'max_id': mx, 'rms_id': rm,
                       'max_linear': ml, 'rms_linear': rl, 'ratio_max': ml / mx,
                       'ratio_rms': rl / rm, 'max_abs_percent_id': np.nanmax(p),
                       'max_abs_percent_linear': np.nanmax(pl)})
    sub = subsample(len(t))
    exact = {'g21': (G[:, 1, 0], -(1.0 + x_abs[:, 0] ** 2)),
             'g22': (G[:, 1, 1], -5.0 * (1.0 + eps1 * x_abs[:, 0] ** 2)),
             'h21': (H[:, 1, 0], 1.0 + eps2 * x_abs[:, 1] ** 2)}
    coeffs = []
    for name in params['identifier.vary']:
        est, ref = exact[name][0][sub], exact[name][1][sub]
        coeffs.append({'element': name, 'final': est[-1], 'mean': np.mean(est),
                       'reference_final': ref[-1], 'reference_mean': np.mean(ref),
                       'initial': est[0], 'max_abs_deviation': np.max(np.abs(est - ref))})
    return {'samples': len(t), 't_start': t[0], 't_end': t[-1], 'errors': errors,
            'coefficients': coeffs, 'lyapunov': {'max': np.max(lyap), 'final': lyap[-1]},
            'reference_stride': STRIDE, 'scenario': {'parameters': params}}


def assert_numbers_match(got, want, path='summary', rel=1e-12) -> int:
    """Every number in ``got`` has a twin in ``want`` (same path) within ``rel``; count them.

    Strings are compared where ``want`` has them; a number without a twin fails.
    """
    missing = isinstance(want, _Missing)
    if isinstance(got, dict):
        return sum(assert_numbers_match(
            v, want.get(k, _Missing()) if isinstance(want, dict) else _Missing(),
            f'{path}.{k}', rel) for k, v in got.items())
    if isinstance(got, list):
        if missing:
            return sum(assert_numbers_match(g, want, f'{path}[{k}]', rel)
                       for k, g in enumerate(got))
        assert len(got) == len(want), f'{path}: {len(got)} items, expected {len(want)}'
        return sum(assert_numbers_match(g, w, f'{path}[{k}]', rel)
                   for k, (g, w) in enumerate(zip(got, want)))
    if isinstance(got, (str, bool)):
        assert missing or got == want, f'{path}: {got!r} != {want!r}'
        return 0
    assert not missing, f'{path}: number {got!r} not recomputed by the test'
    if got is None:
        assert not math.isfinite(float(want)), f'{path}: null, expected {want!r}'
        return 1
    assert isinstance(got, (int, float)), f'{path}: {got!r}'
    assert got == pytest.approx(float(want), rel=rel, abs=0.0), f'{path}: {got!r} != {want!r}'
    return 1


class _Missing:
    """No expected value at this path."""


@pytest.fixture(scope='module')
def spring_results(tmp_path_factory):
    """A results .npz of a 10 s spring run (stiffness and damping, step) from the core."""
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.core.simulate import run_sampled
    from ebf_identifier.io.results import from_history
    from ebf_identifier.io.results import save_results
    scenario = load_scenario('spring_stiffness_damping_step').with_parameters(
        **{'simulation.duration': 10.0})
    plant = scenario.make_plant()
    data = from_history(run_sampled(scenario), plant.x_ref, plant.u_ref)
    path = tmp_path_factory.mktemp('run') / 'results.npz'
    save_results(path, data, scenario_yaml(scenario), 'offline-sampled')
    return path


@pytest.fixture(scope='module')
def spring_report(spring_results):
    """The report of the spring results, written once."""
    from ebf_identifier.offline.report import write_report
    md = write_report(spring_results, spring_results.parent / 'report')
    return md.parent


# ---------------------------------------------------------------------------- figures
@pytest.mark.parametrize('name', SPRING_FIGURES)
def test_figure_is_a_png_of_the_fixed_size(spring_report, name):
    path = spring_report / name
    assert path.is_file() and path.stat().st_size > 2000
    assert png_size(path) == (WIDTH, HEIGHT)
    import matplotlib.image
    img = matplotlib.image.imread(path)
    assert img.shape[:2] == (HEIGHT, WIDTH)
    assert float(np.std(img[..., :3])) > 0.05, 'blank image'


def test_figure_list_matches_what_was_written(spring_report):
    pngs = sorted(p.name for p in spring_report.glob('*.png'))
    assert pngs == sorted(SPRING_FIGURES)
    summary = json.loads((spring_report / 'summary.json').read_text())
    assert [f['file'] for f in summary['figures']] == SPRING_FIGURES
    md = (spring_report / 'summary.md').read_text()
    for name in SPRING_FIGURES:
        assert f']({name})' in md, f'summary.md does not embed {name}'
    assert 'undefined where x = 0' in md


def test_ebf_figures_have_one_error_figure_per_state(tmp_path):
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.core.simulate import run_sampled
    from ebf_identifier.offline.report import write_report
    from ebf_identifier.io.results import from_history
    from ebf_identifier.io.results import save_results
    scenario = load_scenario('ebf_sinusoid').with_parameters(**{'simulation.duration': 2.0})
    plant = scenario.make_plant()
    data = from_history(run_sampled(scenario), plant.x_ref, plant.u_ref)
    npz = save_results(tmp_path / 'ebf.npz', data, scenario_yaml(scenario), 'offline-sampled')
    out = write_report(npz, tmp_path / 'r').parent
    for state in ('V', 'gamma', 'q', 'theta'):
        assert png_size(out / f'error_{state}.png') == (WIDTH, HEIGHT)
    summary = json.loads((out / 'summary.json').read_text())
    assert [c['element'] for c in summary['coefficients']] == ['g11', 'g22', 'g32']


# ---------------------------------------------------------------------------- numbers
def test_summary_numbers_equal_an_independent_computation(spring_results, spring_report):
    with np.load(spring_results) as z:
        a = {k: z[k] for k in z.files}
    want = expected_summary(a['t'], a['x'], a['x_abs'], a['e'], a['e_linear'],
                            a['percent_error'], a['percent_error_linear'], a['G'], a['H'],
                            a['lyapunov'], str(a['scenario_yaml']))
    got = json.loads((spring_report / 'summary.json').read_text())
    count = assert_numbers_match(got, want)
    assert count > 40
    assert [c['element'] for c in got['coefficients']] == ['g21', 'g22']


def test_summary_markdown_has_the_tables(spring_report):
    md = (spring_report / 'summary.md').read_text()
    for heading in ('## Errors', '## Varying elements', '## Figures', '## Scenario parameters'):
        assert heading in md
    assert '| g22 |' in md and '| plant.eps1 | 0.2 |' in md


# ---------------------------------------------------------------------------- refusals
def test_refuses_to_overwrite(spring_results, spring_report):
    from ebf_identifier.offline.report import write_report
    before = (spring_report / 'summary.md').read_bytes()
    with pytest.raises(UserError, match='exists; report files are never overwritten'):
        write_report(spring_results, spring_report)
    assert (spring_report / 'summary.md').read_bytes() == before


def test_refuses_dotdot_in_out(spring_results, tmp_path):
    from ebf_identifier.offline.report import write_report
    with pytest.raises(UserError, match=r'must not contain "\.\."'):
        write_report(spring_results, tmp_path / 'a' / '..' / 'b')
    assert not (tmp_path / 'b').exists()


def test_refuses_symlink_escaping_out(spring_results, tmp_path):
    from ebf_identifier.offline.report import write_report
    out, outside = tmp_path / 'out', tmp_path / 'outside'
    out.mkdir()
    outside.mkdir()
    (out / 'states.png').symlink_to(outside / 'states.png')
    with pytest.raises(UserError, match='symlink'):
        write_report(spring_results, out)
    assert not list(outside.iterdir())
    assert not (out / 'summary.md').exists()


def test_refuses_symlinked_out_folder(spring_results, tmp_path):
    from ebf_identifier.offline.report import write_report
    (tmp_path / 'real').mkdir()
    (tmp_path / 'link').symlink_to(tmp_path / 'real')
    with pytest.raises(UserError, match='symlink'):
        write_report(spring_results, tmp_path / 'link')


# ---------------------------------------------------------------------------- command line
def _cli(*args, cwd):
    env = dict(os.environ)
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', 'report', *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=120)


def _assert_one_line_error(proc, match):
    assert proc.returncode != 0
    assert 'Traceback' not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith('ebf_identifier report: error: ') and match in lines[0], lines[0]


def test_cli_nonexistent_path(tmp_path):
    _assert_one_line_error(_cli(tmp_path / 'nope.npz', cwd=tmp_path), 'no such file')


@pytest.mark.parametrize('content,name', [(b'not an npz', 'junk.npz'),
                                          (b'hello', 'notes.txt')], ids=['bad-npz', 'txt'])
def test_cli_not_a_results_file(tmp_path, content, name):
    (tmp_path / name).write_bytes(content)
    _assert_one_line_error(_cli(tmp_path / name, cwd=tmp_path), 'not a results file')


def test_cli_npz_without_results_keys(tmp_path):
    np.savez(tmp_path / 'other.npz', a=np.zeros(3))
    _assert_one_line_error(_cli(tmp_path / 'other.npz', cwd=tmp_path), 'not a results file')


def test_cli_directory_that_is_not_a_bag(tmp_path):
    (tmp_path / 'empty').mkdir()
    proc = _cli(tmp_path / 'empty', cwd=tmp_path)
    assert proc.returncode != 0 and 'Traceback' not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_cli_out_escaping(spring_results, tmp_path):
    _assert_one_line_error(_cli(spring_results, '--out', 'x/../../escape', cwd=tmp_path),
                           'must not contain ".."')
    (tmp_path / 'o').mkdir()
    (tmp_path / 'o' / 'summary.md').symlink_to(tmp_path / 'elsewhere.md')
    _assert_one_line_error(_cli(spring_results, '--out', 'o', cwd=tmp_path), 'symlink')
    assert not (tmp_path / 'elsewhere.md').exists()


def test_cli_writes_default_out_beside_the_source(spring_results, tmp_path):
    src = tmp_path / 'copy' / 'results.npz'
    src.parent.mkdir()
    src.write_bytes(spring_results.read_bytes())
    proc = _cli(src, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (src.parent / 'report' / 'summary.md').is_file()
    assert str(src.parent / 'report' / 'summary.md') in proc.stdout
