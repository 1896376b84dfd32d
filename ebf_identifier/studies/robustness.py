"""The noise experiment: parameter drift of the thesis law and the robust modifications.

:func:`robustness` runs the two cases of :data:`CASES` for :data:`DURATION` s with white
measurement noise of several levels, with the thesis law and with each modification of
:mod:`ebf_identifier.core.laws`, through the offline sampled core (the same
:meth:`~ebf_identifier.core.identifier.Identifier.update` the node calls), and writes
``docs/robustness.md`` with tables and figures.

The cases are chosen for the mechanism of parameter drift (Ioannou & Sun, *Robust Adaptive
Control*, ch. 8.3): a disturbance with too little excitation. For an element ``g_ii``, whose
regressor is the measured ``x_i + nu_i`` while ``e_i = y_i - x_i - nu_i`` contains the same
noise, the update ``-gamma_ii (P e)_i (x_i + nu_i)`` carries ``+gamma_ii P_ii nu_i^2``: a push
of mean ``gamma_ii P_ii s_i^2`` (at most; RK4's midpoint stages see the mean of two samples'
noise). Excitation of ``x_i`` restores the element against it, so a persistently excited run
only biases it (the thesis's sinusoid over 1000 s does not drift); once ``x_i`` dies out,
nothing restores it and the element moves at a constant rate, without bound. Each case has a
long stretch without excitation, openly: the EBF/STOL sinusoid for the thesis's 100 s and then
trimmed flight (``program.cycles``), the spring with damping after its step has settled.

The settings follow one rule, fixed before any run and stated in the document
(:func:`law_settings`); nothing is tuned to a result. The noise is the sensor model of
:mod:`ebf_identifier.core.sensors` with white noise only (the standard deviations of the
shipped noisy scenarios in ``config/noisy/`` times the level), applied to the published copy
of one noise-free simulation of the plant, so every law sees the same samples.

Measures, per run: the *drift rate*, the least-squares slope of ``|theta(t) - theta(0)|``
(Euclidean norm over the varying elements) over the second half of the run, per 1000 s; the
*distance* ``|theta(T) - theta(0)|`` at the end; the *final coefficient error*,
``|mean theta - mean theta_ref|`` over the last 10 s, against the reference of the report
(EBF/STOL: the local Jacobian along the true trajectory; spring: the exact secant
coefficient); the *rms of e*, ``sqrt(mean |e|^2)`` over the run (e = y - x with the measured
x, so it includes the noise).

Beside them, :func:`hamming_check` runs the thesis's EBF/STOL sinusoid as it is (Hamming's
method, 100 s) with noise: the reason the EBF/STOL case above is integrated by RK4.
"""

import dataclasses
import datetime
import multiprocessing
import os
import pathlib
import pickle
import time

import numpy as np

from ebf_identifier.core.clock import seconds
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.simulate import PlantSample
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.io.paths import output_dir
from ebf_identifier.io.scenario_file import load_scenario

__all__ = ['CASES', 'Case', 'DURATION', 'LAWS', 'LEVELS', 'PROCESSES', 'hamming_check',
           'law_settings', 'robustness', 'run_case', 'write_document']


@dataclasses.dataclass(frozen=True)
class Case:
    """One experiment of the document.

    :param name: the thesis scenario (its duration T0, G0 and H0 set the law's scales).
    :param noisy: the noisy variant whose ``sensors.x_sigma`` / ``u_sigma`` are level 1.
    :param changes: scenario parameters changed for the experiment (besides its duration).
    :param title: what the case is, in the document.
    :param why: why it drifts (the low-excitation stretch), in the document.
    """

    name: str
    noisy: str
    changes: dict
    title: str
    why: str


#: Length of every run, s.
DURATION = 1000.0
#: Noise levels: factors on the standard deviations of the noisy scenario.
LEVELS = (0.0, 0.1, 1.0)
#: The laws compared (``normalise_sigma``: both at once, as Ioannou & Sun combine them).
LAWS = ('plain', 'sigma', 'e1', 'dead_zone', 'projection', 'normalise', 'normalise_sigma')
#: Worker processes of :func:`robustness`.
PROCESSES = 2
CASES = (
    Case('ebf_sinusoid', 'noisy/ebf_sinusoid_noisy',
         {'program.cycles': 5, 'identifier.integrator': 'rk4'},
         'the EBF/STOL sinusoid (eq. 48) for the thesis\'s 100 s, then trimmed flight',
         'After five periods the thrust is held at the reference (`program.cycles: 5`); the '
         'phugoid dies out within a few hundred seconds and x goes to the reference. g11 '
         '(regressor V) and g22 (regressor gamma) then lose their excitation, while the noise '
         'of V and gamma keeps pushing them; g32 (regressor gamma, error of q: independent '
         'noises) has no such direct push and moves only through the others. The identifier integrates by RK4 on the samples, not by '
         'the thesis\'s Hamming method, because Hamming\'s method is unstable on noisy samples '
         'at Table 2\'s gains (see "Hamming\'s method on noisy samples" below): drift must '
         'have one cause.'),
    Case('spring_stiffness_damping_step', 'noisy/spring_stiffness_step_noisy', {},
         'the spring with stiffness and damping nonlinearities under the step (Fig. 9, 10)',
         'After the step has settled (a few seconds) x1 is constant and x2 = 0: g21 keeps its '
         'excitation (x1 = 0.38), g22 (regressor x2) loses it, while the noise of x2 keeps '
         'pushing it. The level-1 noise is that of `config/noisy/spring_stiffness_step_noisy'
         '.yaml` (the same plant and sensors).'),
)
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
    if law == 'normalise_sigma':
        return {**law_settings('normalise', scenario, x_sigma, level),
                **law_settings('sigma', scenario, x_sigma, level)}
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


def _level(sensors_source: dict, level: float) -> dict:
    """The white-noise sensor parameters of ``level`` (factor on the noisy scenario's)."""
    return {'sensors.x_sigma': [float(level * s) for s in sensors_source['sensors.x_sigma']],
            'sensors.u_sigma': [float(level * s)
                                for s in (sensors_source['sensors.u_sigma'] or [0.0])],
            'sensors.seed': int(sensors_source['sensors.seed'])}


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
    return {'theta': np.array(theta), 'e2': e2, 'divergences': ident.divergences,
            'restarts': ident.integrator_restarts}


def _say(text: str) -> None:
    print(text, flush=True)


def _measures(t, theta, ref, e2) -> dict:
    drift = np.linalg.norm(theta - theta[0], axis=1)
    half = t >= t[-1] / 2
    slope = np.polyfit(t[half], drift[half], 1)[0] * 1000.0
    last = t >= t[-1] - 10.0
    err = float(np.linalg.norm(theta[last].mean(axis=0) - ref[last].mean(axis=0)))
    return {'drift_rate': float(slope), 'distance': float(drift[-1]), 'final_error': err,
            'rms_e': float(np.sqrt(e2.mean())), 'drift': drift}


def run_case(case: Case, duration: float, levels=LEVELS, laws=LAWS, progress=None) -> dict:
    """Every law at every level for one case: ``{(law, level): measures}`` and curves."""
    base = load_scenario(case.name)
    sigma_src = load_scenario(case.noisy).parameters
    x_sigma = np.array(sigma_src['sensors.x_sigma'], dtype=float)
    u_sigma = np.array(sigma_src['sensors.u_sigma'] or [0.0], dtype=float)
    long = base.with_parameters(**{'simulation.duration': duration,
                                   'identifier.monitor.enabled': False, **case.changes})
    plant = long.make_plant()
    truth = simulate_plant(long)
    names = long.identifier.varying()
    sub = np.append(np.arange(0, len(truth['t_ns']), _STRIDE), len(truth['t_ns']) - 1)
    sub = np.unique(sub)
    t = seconds(truth['t_ns'][sub])
    ref = reference_coefficients(plant, truth['x_abs'][sub], truth['u_abs'][sub], names)
    results = {}
    for level in levels:
        sensors = long.with_parameters(**_level(sigma_src, level)).make_sensors()
        measured = _noisy(truth, sensors, plant)
        for law in laws:
            # without noise every law runs with its level-1 settings, as it would be set for
            # the expected noise: the bias it costs on exact samples
            sc = long.with_parameters(**law_settings(law, base, x_sigma, level or 1.0))
            run = _run(sc, measured, names)
            m = _measures(t, run['theta'], ref, run['e2'])
            m['theta'], m['divergences'] = run['theta'], run['divergences']
            results[(law, level)] = m
            (progress or _say)(f'{case.name}: {law:15s} level {level:g}: drift rate '
                               f'{m["drift_rate"]:.3g} /1000 s, final error '
                               f'{m["final_error"]:.3g}, rms e {m["rms_e"]:.3g}')
    return {'name': case.name, 'title': case.title, 'why': case.why,
            'changes': dict(case.changes), 'names': names, 't': t, 'ref': ref,
            'results': results, 'x_sigma': x_sigma, 'u_sigma': u_sigma,
            'levels': tuple(levels), 'laws': tuple(laws),
            'push': _push(long.identifier, names, x_sigma)}


def _push(cfg, names, x_sigma) -> dict:
    """The mean push ``gamma_ii P_ii s_i^2`` (1/s) on each diagonal element ``g_ii`` at level
    1, with the gain at zero perturbation (the first band of a schedule)."""
    gamma, _ = cfg.gains(np.zeros(cfg.n), np.zeros(cfg.m))
    out = {}
    for name in names:
        which, r, c = element_index(name, cfg.n, cfg.m)
        if which == 'G' and r == c:
            out[name] = float(gamma[r, r] * cfg.P[r, r] * x_sigma[r] ** 2)
    return out


#: :func:`hamming_check`: the laws, integrators and run length (s).
HAMMING_LAWS = ('plain', 'projection')
HAMMING_INTEGRATORS = ('hamming', 'rk4')
HAMMING_DURATION = 100.0


def hamming_check(level: float, progress=None) -> dict:
    """The thesis's EBF/STOL sinusoid as it is (100 s) with white noise of ``level``: each
    of :data:`HAMMING_LAWS` integrated by each of :data:`HAMMING_INTEGRATORS`.

    :return: ``{(law, integrator): {'rms_e', 'max_g22', 'restarts', 'divergences'}}``.
    """
    case = CASES[0]
    base = load_scenario(case.name)
    sigma_src = load_scenario(case.noisy).parameters
    x_sigma = np.array(sigma_src['sensors.x_sigma'], dtype=float)
    sc = base.with_parameters(**{'identifier.monitor.enabled': False,
                                 'simulation.duration': HAMMING_DURATION})
    truth = simulate_plant(sc)
    measured = _noisy(truth, sc.with_parameters(**_level(sigma_src, level)).make_sensors(),
                      sc.make_plant())
    out = {}
    for law in HAMMING_LAWS:
        for integ in HAMMING_INTEGRATORS:
            run = _run(sc.with_parameters(**law_settings(law, base, x_sigma, level),
                                          **{'identifier.integrator': integ}),
                       measured, ('g22',))
            out[(law, integ)] = {'rms_e': float(np.sqrt(run['e2'].mean())),
                                 'max_g22': float(np.abs(run['theta']).max()),
                                 'restarts': run['restarts'],
                                 'divergences': run['divergences']}
            (progress or _say)(f'hamming check: {law:10s} {integ:7s} level {level:g}: rms e '
                               f'{out[(law, integ)]["rms_e"]:.3g}, max |g22| '
                               f'{out[(law, integ)]["max_g22"]:.3g}')
    return {'level': level, 'results': out}


def _figures(case: dict, folder: pathlib.Path) -> list[tuple[str, str]]:
    """Two figures of a case: the plain law's coefficients per level, and the drift of
    every law at the highest level."""
    from matplotlib.figure import Figure
    from ebf_identifier.offline.figures import DPI, FIGSIZE, save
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
        ax.set_title(el, fontsize=9)
        ax.set_xlabel('t (s)')
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f'{name}: the thesis law (eq. 30, 31) over {t[-1]:g} s with measurement '
                 f'noise', fontsize=10)
    path = folder / f'robustness_{name}_plain.png'
    save(fig, path)
    out.append((path.name, f'{name}: each varying element with the thesis law at noise levels '
                           f'{", ".join(f"x{v:g}" for v in levels)}; dashed: the reference '
                           f'(local Jacobian or secant coefficient).'))
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout='constrained')
    ax = fig.subplots()
    for k, law in enumerate(case['laws']):
        if (law, top) in res:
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
    """What the table says, computed from it: the thesis law with and without noise, and per
    noise level each modification's drift rate and end distance as fractions of the thesis
    law's (no threshold: the reader sees the numbers)."""
    res, levels = case['results'], case['levels']
    clean = res[('plain', min(levels))]
    lines = [f'- The thesis law without noise: drift rate {clean["drift_rate"]:.3g} /1000 s, '
             f'|theta(T) - theta(0)| = {clean["distance"]:.3g}, final error '
             f'{clean["final_error"]:.3g}.']
    biased = [law for law in case['laws'] if law != 'plain' and (law, min(levels)) in res]
    if biased:
        lines.append('- Without noise, each law\'s final error (its bias) against the thesis '
                     'law\'s: ' + ', '.join(
                         f'{law} {res[(law, min(levels))]["final_error"]:.3g}' for law in biased)
                     + f' (plain {clean["final_error"]:.3g}).')
    if ('dead_zone', max(levels)) in res:
        dz = [f'{res[("dead_zone", lv)]["drift_rate"]:.3g} at x{lv:g}' for lv in levels
              if lv and ('dead_zone', lv) in res]
        lines.append('- The dead zone, measured (no bound is proven for this noise, see the '
                     'settings rule): drift rate ' + ', '.join(dz) + ' per 1000 s.')
    for level in levels:
        if level == min(levels):
            continue
        plain = res[('plain', level)]
        size = float(np.linalg.norm(plain['theta'][0]))
        lines.append(f'- The thesis law at x{level:g}: drift rate {plain["drift_rate"]:.3g} '
                     f'/1000 s ({100 * plain["drift_rate"] / size:.2g} % of |theta(0)| = '
                     f'{size:.3g} per 1000 s), |theta(T) - theta(0)| = {plain["distance"]:.3g}, '
                     f'final error {plain["final_error"]:.3g}.')
        laws = [law for law in case['laws'] if law != 'plain' and (law, level) in res]
        if laws:
            lines.append(f'  - at x{level:g}, drift rate / the thesis law\'s: ' + ', '.join(
                f'{law} {_ratio(res[(law, level)]["drift_rate"], plain["drift_rate"])}'
                for law in laws) + '; |theta(T) - theta(0)| / the thesis law\'s: ' + ', '.join(
                f'{law} {_ratio(res[(law, level)]["distance"], plain["distance"])}'
                for law in laws) + '.')
    return lines


def _ratio(a: float, b: float) -> str:
    return f'{a / b:.3g}' if b else '-'


def _hamming_section(checks) -> list[str]:
    if not checks:
        return []
    L = ['## Hamming\'s method on noisy samples', '',
         f'The thesis\'s EBF/STOL sinusoid as it is ({HAMMING_DURATION:g} s, '
         '`config/ebf_sinusoid.yaml`), with the white noise of the levels above, integrated '
         'by Hamming\'s method (the thesis\'s) and by RK4 on the same samples; max |g22| over '
         'every tenth sample; restarts: of the multistep history (after a clip of the '
         'projection, `core/laws.py`).', '',
         '| law | integrator | noise level | rms e | max abs(g22) | history restarts | divergences |',
         '|---|---|---|---|---|---|---|']
    for check in checks:
        for (law, integ), m in check['results'].items():
            L.append(f'| {law} | {integ} | x{check["level"]:g} | {m["rms_e"]:.3g} | '
                     f'{m["max_g22"]:.3g} | {m["restarts"]} | {m["divergences"]} |')
    L.append('')
    for check in checks:
        r = check['results']
        ham, rk4 = r[('plain', 'hamming')], r[('plain', 'rk4')]
        L.append(f'- x{check["level"]:g}: the thesis law reaches max abs(g22) = '
                 f'{ham["max_g22"]:.3g} with Hamming\'s method and {rk4["max_g22"]:.3g} with '
                 f'RK4 (rms e {ham["rms_e"]:.3g} and {rk4["rms_e"]:.3g}); the projection '
                 f'{r[("projection", "hamming")]["rms_e"]:.3g} and '
                 f'{r[("projection", "rk4")]["rms_e"]:.3g}.')
    L += ['', 'Where Hamming\'s max abs(g22) is orders of magnitude above RK4\'s, it is the '
          'integrator, not the law: the error and g22 form the loop `e2dot = -50 e2 + '
          'g22~ x2`, `g22dot = -Gamma22 P22 e2 x2`, with eigenvalues `-25 +- sqrt(625 - '
          'Gamma22 P22 x2^2)`; with Gamma22 = 10^4 (Table 2, |x2| < 0.022 rad) h lambda '
          'reaches -0.25 +- 0.65i at dt = 0.01 s, outside the stability region of Hamming\'s '
          'method (inside RK4\'s). Without noise the unstable mode stays at rounding level '
          'while |x2| passes through that band; noise seeds it. The projection restarts the '
          'history after each clip (RK4 steps from the clipped state), which also cuts such '
          'a burst short.', '']
    return L


def _doc(cases, figures, rel: str, command: str, duration: float, checks=(),
         elapsed: float | None = None) -> str:
    levels = ', '.join(f'x{v:g}' for v in cases[0]['levels'])
    L = ['# Robustness of the adaptive laws to measurement noise', '',
         f'Generated by `{command}` on {datetime.date.today().isoformat()}; do not edit by '
         'hand. Laws: `ebf_identifier/core/laws.py` (the equations and the Lyapunov argument '
         'of each, after Ioannou & Sun, *Robust Adaptive Control*, ch. 8 and 4.11).', '',
         '## Why these cases drift', '',
         'Parameter drift (Ioannou & Sun, ch. 8.3) needs a disturbance and too little '
         'excitation. For an element g_ii the measured regressor is x_i + nu_i and the error '
         'e_i = y_i - x_i - nu_i holds the same noise, so the update -gamma_ii (P e)_i '
         '(x_i + nu_i) (eq. 30) contains +gamma_ii P_ii nu_i^2: a push of mean gamma_ii '
         'P_ii s_i^2 (1/s; at most: RK4\'s midpoint stages see the mean of two samples\' '
         'noise). While x_i is excited the element is pulled back and only biased; once x_i '
         'dies out nothing pulls it back and it moves at a constant rate, without bound. The '
         'thesis\'s experiments excite their elements for as long as they run, so each case '
         'below has a long stretch without excitation, chosen for that reason and stated:', '']
    for case in cases:
        push = ', '.join(f'{k}: {v:.3g} /s' for k, v in case['push'].items())
        L.append(f'- **{case["name"]}**: {case["title"]}. {case["why"]} Push at level 1 '
                 f'(gamma_ii P_ii s_i^2): {push or "none"}.')
    L += ['', '## Set-up', '',
          f'- Runs of {duration:g} s through the offline sampled core (the `Identifier.update` '
          'the node calls); the scenario files of the cases with the changes named above.',
          '- Noise: white measurement noise on the published states and inputs (the sensor '
          'model of `core/sensors.py`), with the standard deviations of `config/noisy/` '
          f'times the level ({levels}); no bias, quantisation, drops or jitter, so that '
          'drift has one cause. One noise-free plant simulation per case, so every law sees '
          'the same samples.',
          f'- The grid: {len(cases)} cases x {len(cases[0]["laws"])} laws (the thesis law and '
          f'{len(cases[0]["laws"]) - 1} modifications) x {len(cases[0]["levels"])} noise '
          'levels, and '
          f'the Hamming check below; in {PROCESSES} processes'
          + (f', {elapsed / 60:.1f} min of wall time on this project\'s 2-core machine '
             '(shared with other jobs at the time).'
             if elapsed is not None else '.'),
          '', '## The settings rule (fixed before any run; nothing is tuned to a result)', '',
          '- sigma: `sigma = 1 / T0`, T0 the thesis run length of the scenario (100 s, 50 s): '
          'the leakage forgets on the time scale of the thesis experiment.',
          '- e1: `nu0 = sigma / |s|`, `s` the level-1 noise standard deviations of the states: '
          'the same leakage as sigma when |e| is at the level-1 noise (at x0.1, where |e| is '
          'about ten times smaller, ten times weaker).',
          '- dead zone: the threshold derived from the run\'s noise level, `4 sum_i P_ii '
          's_i^2` (`identifier.law.dead_zone.noise`, default factor); without noise, the '
          'level-1 threshold. Measured, not proven: the argument of `core/laws.py` bounds '
          'theta when the zone contains every error at which the noise can make Vdot '
          'positive, which needs a bound on the noise; white Gaussian noise has none, and '
          '4 tr(P diag(s^2)) is a heuristic multiple of the mean of nu^T P nu. So no bound on '
          'theta is claimed for these runs: the drift rates of the table below are what the '
          'dead zone does here.',
          '- projection: each varying element in `[theta0 - 2 |theta0|, theta0 + 2 |theta0|]`, '
          'theta0 its initial value (the linearisation at the reference). The box bounds '
          'theta, not its rate: an element drifts as under the thesis law until it reaches '
          'its bound.',
          '- normalise: every varying element. Its own argument bounds the rate, not theta '
          '(`core/laws.py`); without excitation `m^2 = 1 + x^T x + u^T u` is about 1, so it '
          'is not expected to hold the drift alone.',
          '- normalise_sigma: normalise and sigma together, the combination of Ioannou & Sun, '
          'ch. 8.5.',
          '- without noise every law runs with its level-1 settings (as it would be set for '
          'the expected noise): the thesis law\'s row is the baseline of the drift rate and '
          'of the final error (the reference is not exactly reachable: the identifier tracks '
          'a varying coefficient with a lag), each modification\'s row its bias on exact '
          'samples (sigma, e1 pull towards theta0, the dead zone stops adapting inside its '
          'zone, projection and normalisation should cost nothing).', '',
          '## Measures', '',
          '- drift rate: least-squares slope of |theta(t) - theta(0)| (Euclidean over the '
          'varying elements) over the second half of the run, per 1000 s;',
          '- |theta(T) - theta(0)|: the same distance at the end of the run;',
          '- final error: |mean theta - mean theta_ref| over the last 10 s, against the '
          'reference (EBF/STOL: the local Jacobian along the true trajectory; spring: the '
          'exact secant coefficient);',
          '- rms e: sqrt(mean |e|^2) over the run (e with the measured x, so it includes the '
          'noise; mixed units for the EBF/STOL, where V in ft/s dominates).', '']
    for case in cases:
        sx = ', '.join(f'{v:g}' for v in case['x_sigma'])
        changes = ', '.join(f'`{k}: {v}`' for k, v in case['changes'].items()) or 'none'
        L += [f'## {case["name"]}', '',
              f'{case["title"][0].upper()}{case["title"][1:]}. Changes to '
              f'`config/{case["name"]}.yaml`: {changes}. Varying elements: '
              f'{", ".join(case["names"])}; level-1 noise s_x = [{sx}], '
              f's_u = [{", ".join(f"{v:g}" for v in case["u_sigma"])}].', '',
              'Ratios are to the thesis law (plain) at the same noise level; divergences: '
              'interventions of the divergence guard (`identifier.guard`).', '',
              '| law | noise level | drift rate (/1000 s) | abs(theta(T) - theta(0)) | '
              'final error | rms e | drift / plain | error / plain | rms e / plain | '
              'divergences |',
              '|---|---|---|---|---|---|---|---|---|---|']
        for level in case['levels']:
            plain = case['results'][('plain', level)]
            for law in case['laws']:
                if (law, level) not in case['results']:
                    continue
                m = case['results'][(law, level)]
                ratios = ' | '.join(_ratio(m[k], plain[k]) if law != 'plain' else '-'
                                    for k in ('drift_rate', 'final_error', 'rms_e'))
                L.append(f'| {law} | x{level:g} | {m["drift_rate"]:.3g} | '
                         f'{m["distance"]:.3g} | {m["final_error"]:.3g} | {m["rms_e"]:.3g} | '
                         f'{ratios} | {m["divergences"]} |')
        L += [''] + _findings(case) + ['']
        for fname, cap in figures[case['name']]:
            L += [f'![{fname}]({rel}/{fname})', '', f'*{cap}*', '']
    L += _hamming_section(checks)
    return '\n'.join(L) + '\n'


def _task(kind: str, *args):
    """One unit of work of :func:`robustness` (module level: the pool pickles it)."""
    if kind == 'case':
        index, duration, level = args
        return run_case(CASES[index], duration, (level,))
    return hamming_check(*args)


def robustness(out, doc, *, duration: float = DURATION,
               command: str = 'ebf_identifier robustness') -> pathlib.Path:
    """Run the experiment; write the figures beside ``doc`` (``figures/``) and ``doc``.

    :param out: run folder (the numbers, ``robustness.pickle``, and a copy of the document).
    :param doc: the Markdown document to (re)write.
    """
    out = output_dir(out, '--out')
    start = time.monotonic()
    # one task per case and noise level (the runs are independent), and the Hamming check
    # per noisy level, in PROCESSES processes; the numbers are kept in the run folder before
    # anything is drawn
    tasks = [('case', i, duration, level) for i in range(len(CASES)) for level in LEVELS]
    tasks += [('hamming', level) for level in LEVELS if level > 0]
    # the longest first, so that the two processes finish together
    tasks.sort(key=lambda task: task[0] == 'case' and task[-1] == 0.0)
    with multiprocessing.get_context('spawn').Pool(min(PROCESSES, len(tasks))) as pool:
        parts = pool.starmap(_task, tasks)
    cases = []
    for case in CASES:
        mine = [p for p in parts if p.get('name') == case.name]
        merged = dict(mine[0], levels=LEVELS, results={})
        for p in mine:
            merged['results'].update(p['results'])
        cases.append(merged)
    checks = sorted((p for p in parts if 'level' in p), key=lambda p: p['level'])
    elapsed = time.monotonic() - start
    with open(out / 'robustness.pickle', 'wb') as fh:
        pickle.dump({'cases': cases, 'hamming': checks, 'elapsed': elapsed}, fh)
    return write_document(cases, doc, out, command, duration, checks=checks, elapsed=elapsed)


def write_document(cases, doc, out, command: str, duration: float, checks=(),
                   elapsed: float | None = None) -> pathlib.Path:
    """Draw the figures of ``cases`` (:func:`run_case`) beside ``doc`` (``figures/``), write
    ``doc`` (with the :func:`hamming_check` results ``checks``) and a copy of it into the run
    folder ``out``."""
    doc = pathlib.Path(doc)
    out = output_dir(out, '--out')
    folder = doc.parent / 'figures'
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob('robustness_*.png'):
        stale.unlink()
    figures = {case['name']: _figures(case, folder) for case in cases}
    text = _doc(cases, figures, 'figures', command, duration, checks, elapsed)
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
