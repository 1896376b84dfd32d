"""The report of one run: figures, ``summary.md`` and ``summary.json`` from a bag or results.

:func:`write_report` reads a run -- a bag (directory or ``.mcap``) recorded by the graph, or a
results ``.npz`` (:mod:`ebf_identifier.io.results`: live, bag or offline) -- and writes into
``out_dir``:

- the figures of :mod:`ebf_identifier.offline.figures` as PNGs (``controls.png``, ``states.png``,
  ``error_<state>.png`` for each state, ``coefficients.png``, ``lyapunov.png``);
- ``summary.json``: per state the max and RMS error of the identifier and the linear model
  and their ratios (:func:`~ebf_identifier.core.metrics.error_summary`), per varying element
  the initial, final and time-averaged estimate beside its reference
  (:func:`~ebf_identifier.core.metrics.coefficient_summary`), the Lyapunov term, and the
  scenario's parameters;
- ``summary.md``: the same tables, the parameters and the figures (relative links), so one
  file shows the run.

From a bag, the ``/ebf/plant/sample`` and ``/ebf/identifier/estimate`` messages are paired by
sample index (samples without an estimate are left out) into the arrays of a results file, and
the scenario is the bag's custom data ``scenario_yaml``.

References of the coefficients (spring: the exact secant coefficients; EBF/STOL: the local
Jacobian) are computed on every :data:`REFERENCE_STRIDE`-th sample and the last one; the
coefficient statistics (final, mean, largest deviation) are taken over those same samples.
Numbers that are not finite (an identifier that diverged; a ratio over an error that is
exactly 0) are written as ``null`` in the JSON and as ``inf``/``nan`` in the Markdown.

The bag of a mapped system (topics through ``topic_adapter``, or ``identify``'s bag) has no
plant model: its report is ``identify``'s ``summary.md`` (:mod:`ebf_identifier.offline.mapped_report`).

Nothing is overwritten: if any report file exists, nothing is written. The files are written
under temporary names and put in place when complete, all or none
(:class:`~ebf_identifier.io.paths.OutputGroup`): a failure (a full disk) leaves no report file. Files are only written
inside ``out_dir``: a path with ``..``, or a symlink in the way, is refused.
"""

import datetime
import json
import math
import os
import pathlib
import zipfile

import numpy as np

from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.identifiability import monitor_reports
from ebf_identifier.core.metrics import coefficient_summary
from ebf_identifier.core.metrics import error_summary
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.core.errors import UserError
from ebf_identifier.offline.mapped_report import bag_mapping
from ebf_identifier.offline.mapped_report import mapped_summary
from ebf_identifier.io.paths import OutputGroup
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.io.results import load_results
from ebf_identifier.io.scenario_file import scenario_from_text

__all__ = ['REFERENCE_STRIDE', 'captions', 'figure_names', 'identifiability_bands', 'load_run',
           'reference_kind',
           'reference_subsample', 'summarise', 'write_report']

#: Coefficient references are computed on every REFERENCE_STRIDE-th sample (and the last).
REFERENCE_STRIDE = 10


# ---------------------------------------------------------------------------- reading
def _scenario_from_yaml(text: str, where: str):
    # the one parse path of scenario files and bags (bounded, no aliases): a ConfigError,
    # which is a UserError, beginning with where the text came from
    return scenario_from_text(text, source=f'{where} (its scenario)')


def _from_bag(path: pathlib.Path) -> tuple[dict, str]:
    """Arrays as in a results file from a bag's sample and estimate messages."""
    reader = BagReader(path)
    if not reader.custom_data().get('scenario_yaml'):
        raise UserError(f'{path}: the bag has no scenario (custom data scenario_yaml); was it '
                        f'recorded by ebf_identifier?')
    run = history_from_bag(reader)
    return run.results(), run.scenario_yaml


def _matching_scenario(data: dict, text: str, path: pathlib.Path):
    """The scenario of ``text``, refused (one line) if its plant's n, m differ from the data's."""
    scenario = _scenario_from_yaml(text, str(path))
    plant = scenario.make_plant()
    got = (np.shape(data['x'])[1:], np.shape(data['u'])[1:])
    if got != ((plant.n,), (plant.m,)):
        raise UserError(f'{path}: the data have (n, m) = {got[0] + got[1]}, its scenario\'s '
                        f'plant {plant.name} has ({plant.n}, {plant.m})')
    if len(data['t']) == 0:
        raise UserError(f'{path}: no samples with an estimate; nothing to report')
    return scenario


def load_run(source) -> tuple[dict, object, str]:
    """``(data, scenario, kind)`` of a bag directory, ``.mcap`` file or results ``.npz``.

    :raises UserError: no such path, or not a bag / results file (one line, names the path).
    """
    path = pathlib.Path(source)
    if not path.exists():
        raise UserError(f'{path}: no such file or directory')
    if path.is_file() and path.suffix == '.npz':
        try:
            data, text, kind = load_results(path)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            why = str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc)
            # numpy's first sentence only (its advice to unpickle is not for this file)
            why = why.splitlines()[0].split('. ')[0] if why else 'unreadable'
            raise UserError(f'{path}: not a results file ({type(exc).__name__}: {why})') \
                from None
        return data, _matching_scenario(data, text, path), kind
    if path.is_dir() or path.suffix == '.mcap':
        data, text = _from_bag(path)
        return data, _matching_scenario(data, text, path), 'bag'
    raise UserError(f'{path}: not a results file (.npz) nor a bag (directory or .mcap)')


# ---------------------------------------------------------------------------- numbers
def reference_subsample(n_samples: int, stride: int = REFERENCE_STRIDE) -> np.ndarray:
    """Indices 0, stride, 2 stride, ... and always the last sample."""
    sub = np.arange(0, n_samples, stride)
    if sub[-1] != n_samples - 1:
        sub = np.append(sub, n_samples - 1)
    return sub


def _finite(value):
    """JSON value: a finite float, else None."""
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.integer):
        return int(obj)
    return _finite(obj)


def summarise(data: dict, scenario, plant) -> dict:
    """The numbers of ``summary.json`` (non-finite values as they are; JSON turns them null).

    :returns: ``errors`` (:func:`~ebf_identifier.core.metrics.error_summary`), per state also
        ``max_abs_percent_id`` / ``_linear`` (largest |eq. 49| where defined) ;
        ``coefficients`` (:func:`~ebf_identifier.core.metrics.coefficient_summary` on the
        :func:`reference_subsample` samples); ``lyapunov`` (max, final); ``samples``,
        ``t_start``, ``t_end``; ``reference``: arrays ``sub`` and ``values`` for the figures.
    """
    errors = error_summary(data['e'], data['e_linear'], plant.state_names, plant.state_units)
    for i, row in enumerate(errors):
        for key, arr in (('max_abs_percent_id', data['percent_error']),
                         ('max_abs_percent_linear', data['percent_error_linear'])):
            col = np.abs(arr[:, i])
            col = col[~np.isnan(col)]
            row[key] = float(col.max()) if col.size else float('nan')
    names = scenario.identifier.varying()
    sub = reference_subsample(len(data['t']))
    ref = reference_coefficients(plant, data['x_abs'][sub], data['u_abs'][sub], names)
    coeffs = coefficient_summary(data['G'][sub], data['H'][sub], ref, names, plant.n, plant.m)
    lyap = np.asarray(data['lyapunov'], float)
    return {'samples': int(len(data['t'])), 't_start': float(data['t'][0]),
            't_end': float(data['t'][-1]), 'errors': errors, 'coefficients': coeffs,
            'lyapunov': {'max': float(np.max(lyap)), 'final': float(lyap[-1])},
            'reference': {'sub': sub, 'values': ref}}


def reference_kind(plant) -> str:
    """What the reference of the coefficients is for this plant."""
    return ('exact secant coefficient along the trajectory' if plant.name == 'spring'
            else 'local Jacobian along the trajectory')


def identifiability_bands(data: dict, scenario):
    """The identifiability monitor over the run's samples: ``(t (R,), status (R, k))`` for
    the k varying elements, and the last verdict; None when the monitor is off.

    The monitor is a function of the samples and its settings alone, so this is what the
    identifier published during the run (``/ebf/identifier/identifiability``), for a bag and
    for an offline run alike.
    """
    cfg = scenario.identifier.monitor
    if cfg is None or not cfg.enabled:
        return None
    ident = scenario.identifier
    reports = monitor_reports(cfg, ident.varying(), data['t_ns'], data['x'], data['u'],
                              data['index'],   # issue 27 hook: the gains of the relative floor
                              gains=(ident.gamma_base, ident.lambda_base))
    t = seconds(np.array([r.t_ns for r in reports], dtype=np.int64))
    status = np.array([r.status for r in reports]).reshape(len(reports), -1)
    return t, status, reports[-1].verdict


# ---------------------------------------------------------------------------- writing
def figure_names(plant) -> list[str]:
    """File names of the figures of a run of ``plant``, in report order."""
    return (['controls.png', 'states.png']
            + [f'error_{s}.png' for s in plant.state_names]
            + ['coefficients.png', 'lyapunov.png'])


def captions(plant, scenario) -> dict:
    """Caption of each figure file of a run."""
    caps = {'controls.png': 'Controls (absolute) vs. time; dashed: the reference input.',
            'states.png': 'States (absolute) of the nonlinear plant vs. time; dashed: the '
                          'linear model (A, B at the reference) under the same inputs; '
                          'dotted: the reference point.'}
    for s, u in zip(plant.state_names, plant.state_units):
        caps[f'error_{s}.png'] = (
            f'Error in {s} ({u}) of the identifier (y - x) and of the linear model '
            f'(x_lin - x). Top: |percent error| of eq. 49, 100 e / x, on a log axis; it is '
            f'undefined where x = 0, so it has gaps and spikes at zero crossings (and at '
            f't = 0). Bottom: |normalised error|, 100 e / (largest |x| so far), defined at '
            f'zero crossings.')
    caps['coefficients.png'] = (
        f'Varying elements of G and H ({", ".join(scenario.identifier.varying()) or "none"})'
        f' vs. time; dashed: the reference, the {reference_kind(plant)} (every '
        f'{REFERENCE_STRIDE}th sample). Band under each plot: the identifiability monitor '
        f'over its sliding window (green: supported by the data, red: unexcited, orange: '
        f'confounded with another varying element of its row).')
    caps['lyapunov.png'] = 'The Lyapunov term e^T P e vs. time (log axis).'
    return caps


def _checked_out_dir(out_dir, names) -> pathlib.Path:
    out = pathlib.Path(out_dir)
    if '..' in out.parts:
        raise UserError(f'{out}: output folder must not contain ".."; give it directly')
    if out.is_symlink():
        raise UserError(f'{out}: output folder is a symlink; give the real folder')
    if out.exists() and not out.is_dir():
        raise UserError(f'{out}: exists and is not a folder')
    root = out.resolve()
    for name in names:
        target = out / name
        if target.is_symlink():
            raise UserError(f'{target}: is a symlink; refusing to write through it')
        if target.exists():
            raise UserError(f'{target}: exists; report files are never overwritten '
                            f'(remove them or choose --out)')
        if target.resolve().parent != root:
            raise UserError(f'{target}: resolves outside the output folder {out}')
    return out


def _fmt(v, spec: str = '.3e') -> str:
    if isinstance(v, (int, np.integer)):
        return str(v)
    if isinstance(v, (float, np.floating)):
        return format(v, spec) if math.isfinite(v) else str(v)
    return str(v)


def _markdown(summary: dict, scenario, plant, kind: str, source, figures: list,
              caps: dict, bands=None) -> str:
    L = [f'# Run report: {scenario.name}', '',
         f'{scenario.description}', '',
         f'- thesis: {scenario.thesis or "-"}',
         f'- source: `{source}` ({kind})',
         f'- plant: {plant.name} {plant.parameters() if plant.name == "spring" else ""}'
         .rstrip(),
         f'- samples: {summary["samples"]}, t = {summary["t_start"]:g} .. '
         f'{summary["t_end"]:g} s (dt = {scenario.dt:g} s)',
         f'- varying elements: {", ".join(scenario.identifier.varying()) or "none"}',
         f'- written {datetime.datetime.now().isoformat(timespec="seconds")}', '',
         '## Errors', '',
         'Identifier error e = y - x beside the linear model error x_lin - x (units of the '
         'states); ratio = linear / identifier; max |eq. 49| where it is defined.', '',
         '| state | unit | max id | rms id | max linear | rms linear | ratio max | ratio rms '
         '| max abs % id | max abs % linear |',
         '|---|---|---|---|---|---|---|---|---|---|']
    for r in summary['errors']:
        L.append(f'| {r["state"]} | {r["unit"]} | {_fmt(r["max_id"])} | {_fmt(r["rms_id"])} '
                 f'| {_fmt(r["max_linear"])} | {_fmt(r["rms_linear"])} '
                 f'| {_fmt(r["ratio_max"], ".3g")} | {_fmt(r["ratio_rms"], ".3g")} '
                 f'| {_fmt(r["max_abs_percent_id"], ".3g")} '
                 f'| {_fmt(r["max_abs_percent_linear"], ".3g")} |')
    L += ['', '## Varying elements', '',
          f'Estimate beside the reference ({reference_kind(plant)}); mean and largest '
          f'deviation over every {REFERENCE_STRIDE}th sample and the last.', '',
          '| element | unit | initial | final | reference final | mean | reference mean '
          '| max abs deviation |', '|---|---|---|---|---|---|---|---|']
    from ebf_identifier.offline.figures import element_unit   # figures imports matplotlib: lazily
    for c in summary['coefficients']:
        L.append(f'| {c["element"]} | {element_unit(c["element"], plant)} '
                 f'| {_fmt(c["initial"], ".6g")} | {_fmt(c["final"], ".6g")} '
                 f'| {_fmt(c["reference_final"], ".6g")} | {_fmt(c["mean"], ".6g")} '
                 f'| {_fmt(c["reference_mean"], ".6g")} '
                 f'| {_fmt(c["max_abs_deviation"], ".3e")} |')
    if not summary['coefficients']:
        L.append('| (none) | | | | | | | |')
    if bands is not None:
        supported = (bands[1] == 0).mean(axis=0)
        L += ['', 'Identifiability (the monitor over its sliding window): supported by the '
              'data in ' + ', '.join(f'{k} {100 * v:.0f} %' for k, v in zip(
                  scenario.identifier.varying(), supported))
              + f' of the reports; at the end: {bands[2]}.']
    L += ['', f'Lyapunov term e^T P e: max {_fmt(summary["lyapunov"]["max"])}, final '
          f'{_fmt(summary["lyapunov"]["final"])}.', '', '## Figures', '']
    for name in figures:
        L += [f'![{name}]({name})', '', f'*{caps[name]}*', '']
    L += ['## Scenario parameters', '', '| parameter | value |', '|---|---|']
    for k, v in scenario.parameters.items():
        text = ', '.join(_fmt(x, 'g') for x in v) if isinstance(v, list) else _fmt(v, 'g')
        L.append(f'| {k} | {text.replace("|", "/")} |')
    return '\n'.join(L) + '\n'


def write_report(source, out_dir, *, train: float = 0.5, horizon: float = 1.0) -> pathlib.Path:
    """Write the report of a run into ``out_dir``; return the path of ``summary.md``.

    :param source: a bag directory, an ``.mcap`` file or a results ``.npz``.
    :param out_dir: the output folder (made if missing); no file in it is overwritten.
    :param train: the bag of a mapped system (no plant model): fraction of the samples its
        linear model is fitted on; ``horizon``: its free-run horizon, s
        (:mod:`ebf_identifier.offline.mapped_report`: ``summary.md`` as ``identify`` writes it).
    :raises UserError: unreadable source, existing report files, a path escaping ``out_dir``.
    """
    mapping = bag_mapping(source)
    if mapping is not None:
        out = _checked_out_dir(out_dir, ['summary.md'])
        text = mapped_summary(source, mapping, train, horizon)
        out.mkdir(parents=True, exist_ok=True)
        with atomic_write(out / 'summary.md') as fh:
            fh.write(text)
        return out / 'summary.md'
    from ebf_identifier.offline import figures as F   # matplotlib only when a report is drawn
    data, scenario, kind = load_run(source)
    plant = scenario.make_plant()
    names = figure_names(plant)
    out = _checked_out_dir(out_dir, names + ['summary.md', 'summary.json'])
    summary = summarise(data, scenario, plant)
    bands = identifiability_bands(data, scenario)
    if bands is not None:
        summary['identifiability'] = {'verdict_final': bands[2]}
    reference = summary.pop('reference')
    sub, ref = reference['sub'], reference['values']
    out.mkdir(parents=True, exist_ok=True)
    draw = {'controls.png': lambda: F.controls_figure(data, plant, scenario.name),
            'states.png': lambda: F.states_figure(data, plant, scenario.name),
            'coefficients.png': lambda: F.coefficients_figure(
                data, plant, scenario.name, scenario.identifier.varying(), sub, ref,
                reference_kind(plant), bands=None if bands is None else bands[:2]),
            'lyapunov.png': lambda: F.lyapunov_figure(data, plant, scenario.name)}
    for i, s in enumerate(plant.state_names):
        draw[f'error_{s}.png'] = (lambda i=i: F.error_figure(data, plant, scenario.name, i))
    caps = captions(plant, scenario)
    doc = {'scenario': {'name': scenario.name, 'description': scenario.description,
                        'thesis': scenario.thesis, 'plant_model': scenario.plant_model,
                        'parameters': scenario.parameters},
           'source': {'path': os.fspath(source), 'kind': kind},
           **summary,
           'reference_stride': REFERENCE_STRIDE,
           'figures': [{'file': n, 'caption': caps[n]} for n in names],
           'note': 'non-finite numbers (inf, nan) are written as null'}
    md = out / 'summary.md'
    # all files or none: a full disk half-way leaves nothing that blocks the retry
    with OutputGroup() as group, np.errstate(all='ignore'):
        for name in names:
            F.save(draw[name](), out / name, group=group)
        with atomic_write(out / 'summary.json', group=group) as fh:
            json.dump(_jsonable(doc), fh, indent=1, allow_nan=False)
            fh.write('\n')
        with atomic_write(md, group=group) as fh:
            fh.write(_markdown(summary, scenario, plant, kind, source, names, caps, bands))
    return md
