"""The noise experiment: parameter drift of the thesis law and the robust modifications.

:func:`robustness` runs the EBF/STOL sinusoid and the spring step for :data:`DURATION` s
with white measurement noise of several levels, with the thesis law and with each
modification of :mod:`ebf_identifier.core.laws`, through the offline sampled core (the same
:meth:`~ebf_identifier.core.identifier.Identifier.update` the node calls), and writes
``docs/robustness.md`` with a table and figures.

The settings follow one rule, fixed before any run and stated in the document
(:func:`law_settings`); nothing is tuned to a result. The noise is the sensor model of
:mod:`ebf_identifier.core.sensors` with white noise only (the standard deviations of the
shipped noisy scenarios in ``config/noisy/`` times the level), applied to the published copy
of one noise-free simulation of the plant, so every law sees the same samples.

Measures, per run: the *drift rate*, the least-squares slope of ``|theta(t) - theta(0)|``
(Euclidean norm over the varying elements) over the second half of the run, per 1000 s; the
*final coefficient error*, ``|mean theta - mean theta_ref|`` over the last 10 s, against the
reference of the report (EBF/STOL: the local Jacobian along the true trajectory; spring: the
exact secant coefficient); the *rms of e*, ``sqrt(mean |e|^2)`` over the run (e = y - x with
the measured x, so it includes the noise).
"""

import datetime
import multiprocessing
import os
import pathlib
import pickle

import numpy as np

from ebf_identifier.core.clock import seconds
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.simulate import PlantSample
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.paths import atomic_write
from ebf_identifier.paths import output_dir
from ebf_identifier.scenario_io import load_scenario

__all__ = ['CASES', 'DURATION', 'LAWS', 'LEVELS', 'law_settings', 'robustness', 'run_case',
           'write_document']

#: Length of every run, s.
DURATION = 1000.0
#: Noise levels: factors on the standard deviations of the noisy scenario.
LEVELS = (0.0, 0.1, 1.0)
#: The laws compared.
LAWS = ('plain', 'sigma', 'e1', 'dead_zone', 'projection', 'normalise')
#: (scenario, its noisy variant whose sensors.x_sigma / u_sigma are level 1).
CASES = (('ebf_sinusoid', 'noisy/ebf_sinusoid_noisy'),
         ('spring_stiffness_step', 'noisy/spring_stiffness_step_noisy'))
_STRIDE = 10        # samples between stored points of the curves
_LEVEL_COLORS = ('tab:blue', 'tab:orange', 'tab:red', 'tab:purple')
_LAW_COLORS = ('black', 'tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple',
               'tab:brown')


def law_settings(law: str, scenario, x_sigma, level: float) -> dict:
    """The ``identifier.law.*`` parameters of ``law`` by the document's rule.

    :param scenario: the thesis scenario (its duration T0 and G0, H0 set the scales).
    :param x_sigma: the level-1 noise standard deviations of the states (n,).
    :param level: the noise level of the run (factor on ``x_sigma``).
    """
    sigma = 1.0 / scenario.duration        # leakage time constant: the thesis run's length
    cfg = scenario.identifier
    if law == 'plain':
        return {}
    if law == 'sigma':
        return {'identifier.law.leakage.kind': 'sigma', 'identifier.law.leakage.rate': sigma}
    if law == 'e1':
        # the same leakage as sigma when |e| is at the level-1 noise
        nu0 = sigma / float(np.linalg.norm(x_sigma))
        return {'identifier.law.leakage.kind': 'e1', 'identifier.law.leakage.rate': nu0}
    if law == 'dead_zone':
        return {'identifier.law.dead_zone.noise': [float(level * s) for s in x_sigma]}
    if law == 'projection':
        names = cfg.varying()
        init = [float(_value(cfg, name)) for name in names]
        # box: the initial value (the linearisation at the reference) +- 2 |initial|
        return {'identifier.law.projection.names': names,
                'identifier.law.projection.min': [v - 2.0 * abs(v) for v in init],
                'identifier.law.projection.max': [v + 2.0 * abs(v) for v in init]}
    if law == 'normalise':
        return {'identifier.law.normalise.enabled': True}
    raise ValueError(f'unknown law {law!r}')


def _value(cfg, name):
    which, r, c = element_index(name, cfg.n, cfg.m)
    return (cfg.G0 if which == 'G' else cfg.H0)[r, c]


def _noisy(samples: dict, sensors, plant) -> dict:
    """The published copy of noise-free ``samples`` through a sensor model."""
    rng = sensors.generator()
    out = {k: [] for k in ('t_ns', 'x', 'u')}
    N = len(samples['t_ns'])
    for k in range(N):
        s = PlantSample(index=k, t_ns=int(samples['t_ns'][k]), x_abs=samples['x_abs'][k],
                        u_abs=samples['u_abs'][k], x=samples['x'][k], u=samples['u'][k])
        m = sensors.measure(s, plant.x_ref, plant.u_ref, rng, keep=True)
        out['t_ns'].append(m.t_ns)
        out['x'].append(m.x)
        out['u'].append(m.u)
    return {k: np.array(v) for k, v in out.items()}


def _run(scenario, samples: dict, names) -> dict:
    """One identifier run over ``samples``: the curves and the per-sample errors."""
    ident = scenario.make_identifier()
    cfg = scenario.identifier
    where = [element_index(nm, cfg.n, cfg.m) for nm in names]
    theta, e2 = [], np.empty(len(samples['t_ns']))
    for k in range(len(samples['t_ns'])):
        est = ident.update(int(samples['t_ns'][k]), samples['x'][k], samples['u'][k], index=k)
        e2[k] = est.e @ est.e
        if k % _STRIDE == 0 or k == len(e2) - 1:
            theta.append([(est.G if w == 'G' else est.H)[r, c] for w, r, c in where])
    return {'theta': np.array(theta), 'e2': e2, 'divergences': ident.divergences}


def _say(text: str) -> None:
    print(text, flush=True)


def _measures(t, theta, ref, e2) -> dict:
    drift = np.linalg.norm(theta - theta[0], axis=1)
    half = t >= t[-1] / 2
    slope = np.polyfit(t[half], drift[half], 1)[0] * 1000.0
    last = t >= t[-1] - 10.0
    err = float(np.linalg.norm(theta[last].mean(axis=0) - ref[last].mean(axis=0)))
    return {'drift_rate': float(slope), 'final_error': err, 'rms_e': float(np.sqrt(e2.mean())),
            'drift': drift}


def run_case(name: str, noisy: str, duration: float, levels=LEVELS, laws=LAWS,
             progress=None) -> dict:
    """Every law at every level for one scenario: ``{(law, level): measures}`` and curves."""
    base = load_scenario(name)
    sigma_src = load_scenario(noisy).parameters
    x_sigma = np.array(sigma_src['sensors.x_sigma'], dtype=float)
    u_sigma = np.array(sigma_src['sensors.u_sigma'] or [0.0], dtype=float)
    long = base.with_parameters(**{'simulation.duration': duration,
                                   'identifier.monitor.enabled': False})
    plant = long.make_plant()
    truth = simulate_plant(long)
    names = long.identifier.varying()
    sub = np.append(np.arange(0, len(truth['t_ns']), _STRIDE), len(truth['t_ns']) - 1)
    sub = np.unique(sub)
    t = seconds(truth['t_ns'][sub])
    ref = reference_coefficients(plant, truth['x_abs'][sub], truth['u_abs'][sub], names)
    results = {}
    for level in levels:
        noise = {'sensors.x_sigma': [float(level * s) for s in x_sigma],
                 'sensors.u_sigma': [float(level * s) for s in u_sigma],
                 'sensors.seed': int(sigma_src['sensors.seed'])}
        measured = _noisy(truth, long.with_parameters(**noise).make_sensors(), plant)
        for law in laws:
            if level == 0.0 and law != 'plain':
                continue            # without noise: the thesis law alone, the baseline
            sc = long.with_parameters(**law_settings(law, base, x_sigma, level))
            run = _run(sc, measured, names)
            m = _measures(t, run['theta'], ref, run['e2'])
            m['theta'], m['divergences'] = run['theta'], run['divergences']
            results[(law, level)] = m
            (progress or _say)(f'{name}: {law:10s} level {level:g}: drift rate {m["drift_rate"]:.3g} '
                     f'/1000 s, final error {m["final_error"]:.3g}, rms e {m["rms_e"]:.3g}')
    return {'name': name, 'names': names, 't': t, 'ref': ref, 'results': results,
            'x_sigma': x_sigma, 'u_sigma': u_sigma, 'levels': tuple(levels), 'laws': tuple(laws)}


def _figures(case: dict, folder: pathlib.Path) -> list[tuple[str, str]]:
    """Two figures of a case: the plain law's coefficients per level, and the drift of
    every law at the highest level."""
    from matplotlib.figure import Figure
    from ebf_identifier.figures import DPI, FIGSIZE, save
    name, names, t = case['name'], case['names'], case['t']
    res, levels = case['results'], case['levels']
    top = max(levels)
    out = []
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout='constrained')
    axes = fig.subplots(1, len(names), squeeze=False)[0]
    for j, el in enumerate(names):
        ax = axes[j]
        # the noisiest first, so the quieter runs stay visible on top of it
        for level in sorted(levels, reverse=True):
            ax.plot(t, res[('plain', level)]['theta'][:, j], lw=0.6, alpha=0.8,
                    color=_LEVEL_COLORS[levels.index(level) % len(_LEVEL_COLORS)],
                    label=f'noise x{level:g}')
        ax.plot(t, case['ref'][:, j], color='black', ls='--', lw=0.8, label='reference')
        # the scale of the reference and of the noise-free estimate; a runaway goes off it
        base = np.concatenate((case['ref'][:, j], res[('plain', min(levels))]['theta'][:, j]))
        lo, hi = float(base.min()), float(base.max())
        pad = max(hi - lo, 1e-3 * max(abs(lo), abs(hi), 1.0))
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_title(el, fontsize=9)
        ax.set_xlabel('t (s)')
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f'{name}: the thesis law (eq. 30, 31) over {t[-1]:g} s with measurement '
                 f'noise', fontsize=10)
    path = folder / f'robustness_{name}_plain.png'
    save(fig, path)
    out.append((path.name, f'{name}: each varying element with the thesis law at noise levels '
                           f'{", ".join(f"x{v:g}" for v in levels)}; dashed: the reference. '
                           f'The axes span the reference and the noise-free estimate; a '
                           f'runaway leaves them.'))
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout='constrained')
    ax = fig.subplots()
    for k, law in enumerate(case['laws']):
        ax.plot(t, res[(law, top)]['drift'], lw=0.8, label=law,
                color=_LAW_COLORS[k % len(_LAW_COLORS)])
    ax.set_yscale('symlog', linthresh=1e-3)
    ax.set_xlabel('t (s)')
    ax.set_ylabel('|theta(t) - theta(0)|')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(f'{name}: parameter drift per law at noise level x{top:g}', fontsize=10)
    path = folder / f'robustness_{name}_drift.png'
    save(fig, path)
    out.append((path.name, f'{name}: distance of the varying elements from their initial '
                           f'values, per law, at noise level x{top:g} (symmetric log axis).'))
    return out


def _findings(case: dict) -> list[str]:
    """What the table says, computed from it: the thesis law against its noise-free run,
    and the laws whose drift rate at the highest level is below the thesis law's."""
    res, levels = case['results'], case['levels']
    top, clean = max(levels), res[('plain', min(levels))]
    plain = res[('plain', top)]
    size = float(np.linalg.norm(plain['theta'][0]))
    lines = [f'- The thesis law: drift rate {clean["drift_rate"]:.3g} /1000 s without noise, '
             f'{plain["drift_rate"]:.3g} at x{top:g} ({100 * plain["drift_rate"] / size:.2g} % '
             f'of |theta(0)| = {size:.3g} per 1000 s); final error {clean["final_error"]:.3g} '
             f'and {plain["final_error"]:.3g}; {plain["divergences"]} divergence-guard '
             f'interventions at x{top:g}.']
    for law in case['laws']:
        if law == 'plain' or (law, top) not in res:
            continue
        m = res[(law, top)]
        slower = abs(m['drift_rate']) < abs(plain['drift_rate'])
        lines.append(f'- {law} at x{top:g}: |drift rate| {"below" if slower else "not below"} '
                     f'the thesis law\'s ({_ratio(m["drift_rate"], plain["drift_rate"])} of it), '
                     f'final error {_ratio(m["final_error"], plain["final_error"])} of it, '
                     f'rms e {_ratio(m["rms_e"], plain["rms_e"])} of it.')
    return lines


def _ratio(a: float, b: float) -> str:
    return f'{a / b:.3g}' if b else '-'


def _doc(cases, figures, rel: str, command: str, duration: float) -> str:
    L = ['# Robustness of the adaptive laws to measurement noise', '',
         f'Generated by `{command}` on {datetime.date.today().isoformat()}; do not edit by '
         'hand. Laws: `ebf_identifier/core/laws.py` (the equations and the Lyapunov argument '
         'of each, after Ioannou & Sun, *Robust Adaptive Control*, ch. 8 and 4.11).', '',
         '## Set-up', '',
         f'- Runs of {duration:g} s of the EBF/STOL sinusoid (`config/ebf_sinusoid.yaml`) and '
         'of the spring step (`config/spring_stiffness_step.yaml`), through the offline '
         'sampled core (the `Identifier.update` the node calls).',
         '- Noise: white measurement noise on the published states and inputs (the sensor '
         'model of `core/sensors.py`), with the standard deviations of `config/noisy/` '
         f'times the level ({", ".join(f"x{v:g}" for v in cases[0]["levels"])}); no bias, quantisation, '
         'drops or jitter, so that drift has one cause. One noise-free plant simulation, so '
         'every law sees the same samples.',
         '', '## The settings rule (fixed before any run; nothing is tuned to a result)', '',
         '- sigma: `sigma = 1 / T0`, T0 the thesis run length of the scenario (100 s, 50 s): '
         'the leakage forgets on the time scale of the thesis experiment.',
         '- e1: `nu0 = sigma / |s|`, `s` the level-1 noise standard deviations of the states: '
         'the same leakage as sigma when |e| is at the level-1 noise.',
         '- dead zone: the threshold derived from the run\'s noise level, `4 sum_i P_ii '
         's_i^2` (`identifier.law.dead_zone.noise`, default factor); off without noise.',
         '- projection: each varying element in `[theta0 - 2 |theta0|, theta0 + 2 |theta0|]`, '
         'theta0 its initial value (the linearisation at the reference).',
         '- normalise: every varying element.',
         '- without noise only the thesis law is run: the baseline of the drift rate and of '
         'the final error (the reference is not exactly reachable: the identifier tracks a '
         'varying coefficient with a lag).', '',
         '## Measures', '',
         '- drift rate: least-squares slope of |theta(t) - theta(0)| (Euclidean over the '
         'varying elements) over the second half of the run, per 1000 s;',
         '- final error: |mean theta - mean theta_ref| over the last 10 s, against the '
         'reference (EBF/STOL: the local Jacobian along the true trajectory; spring: the '
         'exact secant coefficient);',
         '- rms e: sqrt(mean |e|^2) over the run (e with the measured x, so it includes the '
         'noise; mixed units for the EBF/STOL, where V in ft/s dominates).', '']
    for case in cases:
        sx = ', '.join(f'{v:g}' for v in case['x_sigma'])
        L += [f'## {case["name"]}', '',
              f'Varying elements: {", ".join(case["names"])}; level-1 noise s_x = [{sx}], '
              f's_u = [{", ".join(f"{v:g}" for v in case["u_sigma"])}].', '',
              'Ratios are to the thesis law (plain) at the same noise level; divergences: '
              'interventions of the divergence guard (`identifier.guard`).', '',
              '| law | noise level | drift rate (/1000 s) | final error | rms e | drift / plain '
              '| error / plain | rms e / plain | divergences |',
              '|---|---|---|---|---|---|---|---|---|']
        for level in case['levels']:
            plain = case['results'][('plain', level)]
            for law in case['laws']:
                if (law, level) not in case['results']:
                    continue
                m = case['results'][(law, level)]
                ratios = ' | '.join(_ratio(m[k], plain[k]) if law != 'plain' else '-'
                                    for k in ('drift_rate', 'final_error', 'rms_e'))
                L.append(f'| {law} | x{level:g} | {m["drift_rate"]:.3g} | '
                         f'{m["final_error"]:.3g} | {m["rms_e"]:.3g} | {ratios} | '
                         f'{m["divergences"]} |')
        L += [''] + _findings(case) + ['']
        for fname, cap in figures[case['name']]:
            L += [f'![{fname}]({rel}/{fname})', '', f'*{cap}*', '']
    return '\n'.join(L) + '\n'


def robustness(out, doc, *, duration: float = DURATION,
               command: str = 'ebf_identifier robustness') -> pathlib.Path:
    """Run the experiment; write the figures beside ``doc`` (``figures/``) and ``doc``.

    :param out: run folder (the numbers, ``robustness.pickle``, and a copy of the document).
    :param doc: the Markdown document to (re)write.
    """
    out = output_dir(out, '--out')
    # one process per case and noise level (the runs are independent), at most four; the
    # numbers are kept in the run folder before anything is drawn
    tasks = [(name, noisy, duration, (level,)) for name, noisy in CASES for level in LEVELS]
    with multiprocessing.get_context('spawn').Pool(min(4, len(tasks))) as pool:
        parts = pool.starmap(run_case, tasks)
    cases = []
    for name, _ in CASES:
        mine = [p for p in parts if p['name'] == name]
        case = dict(mine[0], levels=LEVELS, results={})
        for p in mine:
            case['results'].update(p['results'])
        cases.append(case)
    with open(out / 'robustness.pickle', 'wb') as fh:
        pickle.dump(cases, fh)
    return write_document(cases, doc, out, command, duration)


def write_document(cases, doc, out, command: str, duration: float) -> pathlib.Path:
    """Draw the figures of ``cases`` (:func:`run_case`) beside ``doc`` (``figures/``), write
    ``doc`` and a copy of it into the run folder ``out``."""
    doc = pathlib.Path(doc)
    out = output_dir(out, '--out')
    folder = doc.parent / 'figures'
    folder.mkdir(parents=True, exist_ok=True)
    figures = {}
    for case in cases:
        name = case['name']
        for stale in (folder / f'robustness_{name}_{k}.png' for k in ('plain', 'drift')):
            stale.unlink(missing_ok=True)
        figures[name] = _figures(case, folder)
    text = _doc(cases, figures, 'figures', command, duration)
    # a generated document is replaced whole: written beside it, then renamed over it
    tmp = doc.with_name(f'.{doc.name}.tmp')
    try:
        tmp.write_text(text)
        os.replace(tmp, doc)
    finally:
        tmp.unlink(missing_ok=True)
    with atomic_write(out / f'robustness-{datetime.datetime.now():%Y%m%d-%H%M%S}.md') as fh:
        fh.write(text)
    return doc
