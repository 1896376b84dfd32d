"""docs/comparison.md from the files of ``ebf_identifier compare`` (scores, traces, figures).

:func:`write_comparison` reads ``<out>/<scenario>.json`` and ``.npz``
(:func:`ebf_identifier.commands.compare.save_scenario`), draws one figure per scenario
(``figures/compare-<scenario>.png`` beside the document: the varying elements of each method
with the reference coefficients and the local Jacobian) and writes the document: the rule
for the settings, the metrics, a table and a verdict per scenario, and the tallies.

The verdict of a metric names the method with the lowest value, the runner-up and the
margin, and a likely reason from :data:`REASONS` (written beforehand, not derived from the
numbers and not tested by an experiment here: it is labelled so); methods within :data:`TIE`
of the best tie. The sensitivity sweep (:data:`~ebf_identifier.studies.compare.SWEEP`) gives
each discrete method's range over its own settings, and the winner when every method has the
best setting of its sweep.
"""

import json
import math
import os
import pathlib

import numpy as np

from ebf_identifier.offline import figures
from ebf_identifier.studies.compare import AFTER_STARTUP
from ebf_identifier.studies.compare import CONVERGE_TOLERANCE
from ebf_identifier.studies.compare import HORIZONS
from ebf_identifier.studies.compare import METHODS
from ebf_identifier.studies.compare import METRICS
from ebf_identifier.io.paths import atomic_write

__all__ = ['REASONS', 'TIE', 'USELESS', 'write_comparison']

#: Relative margin below which two scores are a tie.
TIE = 0.05
#: Below this ratio of its std over time to the reference's, an estimate "barely follows".
FLAT = 0.3
#: A coefficient or free-run error (%) from which no method is called a winner.
USELESS = 50.0
_COLORS = {'lyapunov': 'tab:blue', 'rls': 'tab:red', 'kalman': 'tab:green',
           'gradient': 'tab:orange'}

#: Why a method does well on a kind of metric (coefficients, free run, identification
#: error, convergence, compute).
REASONS = {
    ('coef', 'lyapunov'): 'the adaptive law integrates P e x^T, the error filtered by C, so '
                          'its estimate is a smoothed one that needs no conversion from '
                          'discrete time; where the masks leave few unknowns it converges '
                          'onto the coefficients of the model form',
    ('coef', 'rls'): 'least squares solves for every unknown of a row at once over its '
                     'memory, so weakly excited directions converge as fast as strong ones',
    ('coef', 'kalman'): 'the random-walk model keeps a floor Q on the covariance instead of '
                        'dividing it by lambda, so the gain does not wind up in quiet '
                        'stretches and a short-lived excitation is not over-weighted',
    ('coef', 'gradient'): 'a normalised step along the regressor is least disturbed by '
                          'noise in a single sample (no covariance to corrupt)',
    ('free', 'lyapunov'): "G, H come from a continuous-time law and stay close to the "
                          "trajectory's average dynamics, which is what a frozen model run "
                          "over a horizon needs",
    ('free', 'rls'): 'the one-step least-squares fit over its memory is the best linear '
                     'predictor of that window, and frozen it carries over to the next',
    ('free', 'kalman'): 'the same one-step fit as RLS, with a gain that adapts less to '
                        'recent noise',
    ('free', 'gradient'): 'its slow, smooth adaptation gives a model that is wrong in the '
                          'same way over the whole horizon rather than jittering',
    ('ident', 'lyapunov'): 'the model-reference error is pulled to zero by C at every '
                           'instant (eq. 26): small by construction, not a prediction',
    ('ident', 'rls'): 'among the one-step predictors, the least-squares one minimises '
                      'exactly this error over its memory',
    ('ident', 'kalman'): 'among the one-step predictors, the Kalman filter weighs the new '
                         'error against Q and R and predicts the next sample best',
    ('ident', 'gradient'): 'among the one-step predictors, a normalised step reduces the '
                           'a-priori error of the current sample by the fraction gamma',
    ('converge', 'lyapunov'): 'with the thesis gains Gdot is of the order of G, faster '
                              'than the memory the rule gives the discrete methods',
    ('converge', 'rls'): 'after the step the new samples dominate the least-squares fit '
                         'within about one memory 1 / (1 - lambda)',
    ('converge', 'kalman'): 'the covariance floor Q keeps the gain up, so the estimate '
                            'moves to the new operating point at once',
    ('converge', 'gradient'): 'its step is normalised by |phi|^2, so a large step input '
                              'does not slow it down',
    ('compute', 'lyapunov'): 'one step of an ODE of 2n + n^2 + nm states: no matrix '
                             'exponential or logarithm',
    ('compute', 'rls'): 'the discrete methods need two small matrix exponentials and one '
                        'eigendecomposition per sample (the ZOH conversion to G, H)',
    ('compute', 'kalman'): 'the discrete methods need two small matrix exponentials and one '
                           'eigendecomposition per sample (the ZOH conversion to G, H)',
    ('compute', 'gradient'): 'no covariance update; the ZOH conversion (two matrix '
                             'exponentials, one eigendecomposition) dominates its cost',
}
_KIND = {'coef_jacobian': 'coef', 'coef_reference': 'coef', 'free_1s': 'free',
         'free_5s': 'free', 'ident_error': 'ident', 'converge': 'converge',
         'us_per_sample': 'compute'}


def _fmt(v: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return 'n/a'
    if math.isinf(v):
        return 'never'
    return f'{v:.3g}'


def _ranking(scores: dict, metric: str, methods) -> list:
    """``[(value, method), ...]`` best first (finite before ``inf``; NaN left out)."""
    vals = [(scores[m].get(metric), m) for m in methods if metric in scores[m]]
    vals = [(v, m) for v, m in vals if v is not None and not math.isnan(v)]
    return sorted(vals)


def _movement(traces, methods) -> dict:
    """Per method, the rms change of its varying elements from their initial values, after
    start-up."""
    after = traces['t'] >= AFTER_STARTUP
    return {m: float(np.sqrt(np.mean((traces[m][after] - traces[m][:1]) ** 2)))
            for m in methods}


def _failures(meta: dict) -> str:
    """The methods whose coefficient error is useless where the best one's is not."""
    scores = {m: r['scores']['coef_jacobian'] for m, r in meta['methods'].items()}
    best = min(scores, key=scores.get)
    failed = [f'{m} ({_fmt(v)} %)' for m, v in scores.items() if v >= USELESS]
    if scores[best] >= USELESS or not failed:
        return ''
    return (f'Failed here (coefficient error vs. the Jacobian of {USELESS:g} % or more, where '
            f'{best} has {_fmt(scores[best])} %): {", ".join(failed)}.')


def _verdict(meta: dict, metric: str, traces=None) -> tuple[str, str]:
    """``(winner, sentence)`` for one metric of one scenario ('' when not scored).

    For a coefficient metric the sentence replaces the likely reason by what the numbers show
    when the winner barely follows the variation (std below :data:`FLAT` of the
    reference's), or moved least from G0, H0 (under half the others' median change) and its
    initial values held for the whole run would already beat the runner-up.
    """
    scores = {m: meta['methods'][m]['scores'] for m in meta['methods']}
    methods = list(meta['methods'])
    if metric == 'ident_error':
        # two different errors: the Lyapunov one is not comparable with the predictions
        methods = [m for m in methods if m != 'lyapunov']
    rank = _ranking(scores, metric, methods)
    if len(rank) < 2:
        return '', ''
    (v1, m1), (v2, m2) = rank[0], rank[1]
    label, unit = METRICS[metric]
    if math.isinf(v1):
        return '', f'{label}: no method converged within the run.'
    if _KIND[metric] in ('coef', 'free') and v1 >= USELESS:
        return '', (f'{label}: no method is useful here (the best, {m1}, {_fmt(v1)} {unit}): '
                    'the run leaves the neighbourhood of the reference, where no linear model '
                    'through it holds.')
    tied = [m for v, m in rank
            if math.isfinite(v) and abs(v - v1) <= TIE * max(abs(v1), abs(v), 1e-300)]
    if len(tied) > 1:
        values = ', '.join(_fmt(v) for v, m in rank if m in tied)
        return ' = '.join(tied), f'{label}: {", ".join(tied)} tie ({values} {unit}).'
    reason = REASONS[(_KIND[metric], m1)]
    if _KIND[metric] == 'coef' and traces is not None:
        after = traces['t'] >= AFTER_STARTUP
        ref = traces['reference'][after]
        ref_std = ref.std(axis=0)
        if (ref_std > 0).all():
            follow = float(np.mean(traces[m1][after].std(axis=0) / ref_std))
            if follow < FLAT:
                return m1, (f'{METRICS[metric][0]}: **{m1}** ({_fmt(v1)} {unit}; next {m2}, '
                            f'{_fmt(v2)} {unit}), but it barely follows the variation (its '
                            f'std over time is {follow:.0%} of the reference\'s): an estimate '
                            'near the mean scores well on an rms error where the trackers lag '
                            'or overshoot; see the figure.')
        moved = _movement(traces, list(meta['methods']))
        others = [v for k, v in moved.items() if k != m1]
        key = 'jacobian' if metric == 'coef_jacobian' else 'reference'
        truth = traces[key][after]
        scale = np.maximum(np.sqrt(np.mean(truth ** 2, axis=0)), 1e-12)
        # the score of the initial values held for the whole run
        held = float(100 * np.sqrt(np.mean((np.sqrt(np.mean(
            (traces[m1][:1] - truth) ** 2, axis=0)) / scale) ** 2)))
        if others and moved[m1] < 0.5 * float(np.median(others)) and held <= v2:
            return m1, (f'{METRICS[metric][0]}: **{m1}** ({_fmt(v1)} {unit}; next {m2}, '
                        f'{_fmt(v2)} {unit}), and it moved least from its initial G0, H0 '
                        f'(rms change {_fmt(moved[m1])} against a median '
                        f'{_fmt(float(np.median(others)))} for the others): the initial '
                        f'values held for the whole run would score {_fmt(held)} {unit}, '
                        f'already better than {m2}.')
    return m1, (f'{label}: **{m1}** ({_fmt(v1)} {unit}; next {m2}, {_fmt(v2)} {unit}); '
                f'a likely reason (not tested here): {reason}.')


def _figure(meta: dict, traces, path: pathlib.Path) -> pathlib.Path:
    """The varying elements (at most 4, the largest reference variation first)."""
    from matplotlib.figure import Figure
    names = meta['elements']
    ref = traces['reference']
    order = np.argsort(-(ref.max(axis=0) - ref.min(axis=0)))[:4]
    fig = Figure(figsize=figures.FIGSIZE, dpi=figures.DPI)
    t = traces['t']
    for k, j in enumerate(order):
        ax = fig.add_subplot(len(order), 1, k + 1)
        ax.plot(t, traces['jacobian'][:, j], color='0.6', lw=1.0, ls='--',
                label='local Jacobian')
        ax.plot(t, ref[:, j], color='k', lw=1.0, label='reference')
        for method in meta['methods']:
            ax.plot(t, traces[method][:, j], color=_COLORS[method], lw=0.9, label=method)
        lo, hi = np.percentile(np.concatenate([ref[:, j], traces['jacobian'][:, j]]), [0, 100])
        pad = 0.5 * max(hi - lo, 0.1 * max(abs(hi), abs(lo), 1e-3))
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(names[j])
        if k == 0:
            ax.set_title(f'{meta["name"]}: varying elements')
            ax.legend(fontsize=6, ncol=6, loc='upper right')
        if k == len(order) - 1:
            ax.set_xlabel('t (s)')
    fig.tight_layout()
    if path.exists():
        path.unlink()
    return figures.save(fig, path, colors=32)


def _value(v) -> str:
    if isinstance(v, (list, tuple)):
        return '(' + ', '.join(f'{x:.3g}' for x in v) + ') per row'
    return f'{v:.4g}'


def _settings_text(meta: dict) -> str:
    parts = []
    for method in ('rls', 'kalman', 'gradient'):
        s = meta['methods'].get(method, {}).get('settings', {})
        parts += [f'{k.split(".", 1)[1]} = {_value(v)}' for k, v in s.items()]
    return '; '.join(parts)


def _memory_text(meta: dict) -> str:
    """The memory each discrete method really had, per estimated row (s)."""
    parts = []
    for method in ('rls', 'kalman', 'gradient'):
        mem = meta['methods'].get(method, {}).get('scores', {}).get('memory_rows') or {}
        if mem:
            parts.append(f'{method} ' + ', '.join(f'row {int(i) + 1} {_fmt(v)} s'
                                                  for i, v in mem.items()))
    return '; '.join(parts)


def _census_text(meta: dict) -> str:
    c = meta['methods'].get('lyapunov', {}).get('scores', {}).get('census')
    if not c:
        return ''
    if c['integrator'] == 'hamming':
        return (f'the Lyapunov identifier integrated {c["intervals"]} intervals with '
                f'Hamming\'s method: {c["hamming_steps"]} steps by its formula, the rest RK4 '
                f'start-up steps; {c["restarts"]} history restarts')
    return (f'the Lyapunov identifier integrated {c["intervals"]} intervals with '
            f'{c["integrator"]} ({c["restarts"]} history restarts)')


_SWEPT = ('coef_jacobian', 'coef_reference', 'free_1s', 'free_5s')


def _sweep_rows(meta: dict) -> list[str]:
    """Per discrete method and variant of the sweep: its scores (and its main setting's)."""
    lines = []
    for method in ('rls', 'kalman', 'gradient'):
        r = meta['methods'].get(method)
        if not r:
            continue
        variants = [('rule', r['scores'])] + list((r['scores'].get('sweep') or {}).items())
        for label, sc in variants:
            mem = sc.get('memory_rows') or {}
            memory = ', '.join(_fmt(v) for v in mem.values()) or '-'
            lines.append(f'| {method} | {label} | ' + ' | '.join(
                _fmt(sc.get(m, float('nan'))) for m in _SWEPT) + f' | {memory} |')
    return lines


def _best_over_sweep(meta: dict, metric: str) -> dict:
    """Per method its best value of ``metric`` over the rule's setting and the sweep."""
    out = {}
    for method, r in meta['methods'].items():
        vals = [r['scores'].get(metric)] + [v.get(metric) for v in
                                            (r['scores'].get('sweep') or {}).values()]
        vals = [v for v in vals if v is not None and not math.isnan(v)]
        if vals:
            out[method] = min(vals)
    return out


def _range(meta: dict, method: str, metric: str) -> tuple[float, float]:
    r = meta['methods'][method]
    vals = [r['scores'].get(metric)] + [v.get(metric) for v in
                                        (r['scores'].get('sweep') or {}).values()]
    vals = [v for v in vals if v is not None and not math.isnan(v)]
    return (min(vals), max(vals)) if vals else (float('nan'), float('nan'))


def _sensitivity_section(metas: list) -> list[str]:
    """Whether each verdict on the coefficient and free-run metrics survives the sweep."""
    lines = ['## Sensitivity to each method\'s own settings', '',
             'Each discrete method was also run with one of its own settings changed from the '
             'rule\'s (`SWEEP` in `ebf_identifier/studies/compare.py`: RLS with trace(P) <= '
             '1e4 instead of 1e6, the Kalman filter with the memory 2T (Q_theta / 4), the '
             'gradient with twice the gain; the Lyapunov identifier keeps the thesis\'s gains). Per scenario and metric: the winner at the rule\'s settings, '
             'the winner when every method has the best setting of its own sweep, and the '
             'range (best to worst setting) of each discrete method, in %.', '',
             '| scenario | metric | winner (rule) | winner (best of each sweep) | rls range '
             '| kalman range | gradient range |', '|---|---|---|---|---|---|---|']
    changed = 0
    for meta in metas:
        for metric in _SWEPT:
            scores = {m: r['scores'] for m, r in meta['methods'].items()}
            rank = _ranking(scores, metric, list(meta['methods']))
            if not rank:
                continue
            best = _best_over_sweep(meta, metric)
            w_rule = rank[0][1]
            w_best = min(best, key=best.get)
            if w_rule != w_best:
                changed += 1
            ranges = []
            for m in ('rls', 'kalman', 'gradient'):
                if m in meta['methods']:
                    lo, hi = _range(meta, m, metric)
                    ranges.append(f'{_fmt(lo)}-{_fmt(hi)}')
                else:
                    ranges.append('-')
            lines.append(f'| {meta["name"]} | {METRICS[metric][0]} | {w_rule} | {w_best} | '
                         + ' | '.join(ranges) + ' |')
    lines += ['', f'The winner changes with the settings in {changed} of the scenario-metric '
              'pairs above: a verdict of the tables below is about the rule\'s settings, '
              'and holds for the methods only where it does not change here.', '']
    return lines


def write_comparison(out: pathlib.Path, names: list, doc: pathlib.Path, *,
                     duration_scale: float = 1.0) -> pathlib.Path:
    """Write the document (and its figures) from the files in ``out``."""
    metas = [json.loads((out / f'{n}.json').read_text()) for n in names]
    fig_dir = doc.parent / 'figures'
    fig_dir.mkdir(parents=True, exist_ok=True)
    metrics = list(METRICS)
    lines = _preamble(duration_scale)
    head = '| scenario | ' + ' | '.join(METRICS[m][0] for m in metrics) + ' |'
    lines += ['## Winners', '', 'The method with the lowest value of each metric (ties within '
              f'{TIE:.0%} are shown as `a = b`; the identification error compares the discrete '
              'methods only, see the metrics).', '', head,
              '|' + '---|' * (len(metrics) + 1)]
    tallies = {m: {k: 0 for k in METHODS} for m in metrics}
    for meta in metas:
        cells = []
        traces = np.load(out / f'{meta["name"]}.npz')
        for metric in metrics:
            winner, _ = _verdict(meta, metric, traces)
            cells.append(winner or '-')
            if winner in tallies[metric]:
                tallies[metric][winner] += 1
        lines.append(f'| {meta["name"]} | ' + ' | '.join(cells) + ' |')
    lines += ['', f'A coefficient or free-run error of {USELESS:g} % or more has no winner '
              '(`-`): no method is useful there.', '', _summary(tallies, len(metas)), '',
              'Wins per method (ties not counted):', '',
              '| metric | ' + ' | '.join(METHODS) + ' |', '|' + '---|' * (len(METHODS) + 1)]
    for metric in metrics:
        lines.append(f'| {METRICS[metric][0]} | ' + ' | '.join(
            str(tallies[metric][k]) for k in METHODS) + ' |')
    lines += ['', _noise_section(metas), ''] + _sensitivity_section(metas) + [
        '## Per scenario', '']
    for meta in metas:
        traces = np.load(out / f'{meta["name"]}.npz')
        fig = _figure(meta, traces, fig_dir / f'compare-{meta["name"]}.png')
        lines += [f'### {meta["name"]}', '', f'{meta["description"]} ({meta["program"]}, '
                  f'{meta["samples"]} samples at dt = {meta["dt"]} s'
                  f'{", noisy sensors" if meta["noisy"] else ""}); varying: '
                  f'{", ".join(meta["elements"])}. Variation time T = '
                  f'{meta["variation_time"]:.3g} s; settings: {_settings_text(meta)}. '
                  f'Memory each row really had (1 / median phi^T K after start-up, s): '
                  f'{_memory_text(meta) or "-"}. Integration: {_census_text(meta) or "-"}.',
                  '',
                  '| method | ' + ' | '.join(f'{METRICS[m][0]} ({METRICS[m][1]})'
                                            for m in metrics) + ' |',
                  '|' + '---|' * (len(metrics) + 1)]
        for method, r in meta['methods'].items():
            lines.append(f'| {method} | ' + ' | '.join(
                _fmt(r['scores'].get(m, float('nan'))) for m in metrics) + ' |')
        lines += ['', 'Verdict:', '']
        for metric in metrics:
            _, sentence = _verdict(meta, metric, traces)
            if sentence:
                lines.append(f'- {sentence}')
        failed = _failures(meta)
        lines += ([f'- {failed}'] if failed else []) + [
            '', 'Sensitivity (the rule\'s setting and the sweep; memory per estimated row, s):',
            '', '| method | setting | ' + ' | '.join(f'{METRICS[m][0]} (%)' for m in _SWEPT)
            + ' | memory |', '|' + '---|' * (len(_SWEPT) + 3)] + _sweep_rows(meta) + [
            '', f'![{meta["name"]}](figures/{fig.name})', '']
    # the generated document is replaced whole: written complete under a fresh name, then
    # renamed over the old one
    fresh = doc.with_name(f'.{doc.name}.{os.getpid()}.new')
    with atomic_write(fresh, 'w') as fh:
        fh.write('\n'.join(lines).rstrip() + '\n')
    os.replace(fresh, doc)
    return doc


def _summary(tallies: dict, scenarios: int) -> str:
    """One sentence per metric: the method with the most outright wins."""
    parts = []
    for metric, wins in tallies.items():
        best = max(wins, key=wins.get)
        if wins[best]:
            parts.append(f'{METRICS[metric][0]}: {best} ({wins[best]} of {scenarios})')
    return ('Most outright wins, per metric: ' + '; '.join(parts) + '.') if parts else ''


def _noise_section(metas: list) -> str:
    """How each method's coefficient and free-run errors change with the sensors' noise."""
    by_name = {m['name']: m for m in metas}
    rows = []
    for meta in metas:
        if not meta['noisy'] or meta['name'].removesuffix('_noisy') not in by_name:
            continue
        clean = by_name[meta['name'].removesuffix('_noisy')]
        for method in meta['methods']:
            a, b = clean['methods'][method]['scores'], meta['methods'][method]['scores']
            rows.append(f'| {meta["name"]} | {method} | {_fmt(a["coef_jacobian"])} -> '
                        f'{_fmt(b["coef_jacobian"])} | {_fmt(a["coef_reference"])} -> '
                        f'{_fmt(b["coef_reference"])} | {_fmt(a["free_1s"])} -> '
                        f'{_fmt(b["free_1s"])} |')
    if not rows:
        return ''
    return '\n'.join([
        '## With noise', '',
        'The noisy variants are the same experiments seen through the sensors of '
        '`config/noisy/` (white noise, bias, quantisation, drops, jitter). Noise enters '
        'the discrete regression twice, in the target x[k+1] and in the regressor x[k] '
        '(errors in variables): the noise in the regressor biases least squares towards '
        'zero (attenuation: Phi is multiplied by about s_x^2 / (s_x^2 + s_noise^2), Ljung '
        '1999, sec. 7.3 on the bias of least squares with noisy regressors), which makes '
        '|Phi - I| larger, so log(Phi) / dt more negative: G is pulled towards faster decay. '
        'The Lyapunov law sees the noise in e = y - x and in x of P e x^T, which it '
        'integrates with its gains. Noise-free -> noisy, in %:', '',
        '| scenario | method | coef. vs. Jacobian | coef. vs. reference | free run 1 s |',
        '|---|---|---|---|---|'] + rows)


def _preamble(duration_scale: float) -> list:
    scale = '' if duration_scale == 1.0 else f' --duration-scale {duration_scale:g}'
    return [
        '# The Lyapunov identifier beside RLS, a Kalman filter and a normalised gradient', '',
        f'Generated by `ebf_identifier compare --out runs/compare --doc docs/comparison.md'
        f'{scale}` (`make compare`): every method on every scenario of `config/` and '
        '`config/noisy/`, on the same samples (one plant simulation per scenario, through '
        'its sensors). Do not edit by hand.', '',
        '## The methods', '',
        '- **lyapunov**: the thesis identifier (eq. 26, 30, 31) with the scenario\'s gains.',
        '- **rls**, **kalman**, **gradient** (`identifier.method`; '
        '`ebf_identifier/core/estimators/`): row by row on the discrete model '
        'x[k+1] = Phi x[k] + Gamma_d u[k]; G = log(Phi) / dt, H = Psi^-1 Gamma_d (the '
        'inverse of the zero-order-hold integral). RLS with a forgetting factor lambda and '
        'a bound on trace(P); a Kalman filter on parameters that drift as a random walk '
        '(Q_theta, R); the normalised gradient (gamma, alpha). The unknowns of a row are '
        'the discrete elements where the row of G, H varies; the other elements are on the '
        'known side, from the discretisation of the current estimate; fixed elements of '
        'G, H never move.', '',
        '## The settings: one rule, fixed before the runs', '',
        'No method is tuned on the run it is scored on. The Lyapunov identifier keeps the '
        'gains of its scenario (the thesis\'s). For the others, from the variation time T '
        'of the scenario: sinusoid, period / (2 pi); ramp or transition, ramp time / 4; '
        'step, the slowest time constant 1 / min |Re eig A| of the linear model at the '
        'reference; T clamped to [1 s, 10 s].', '',
        '- RLS: lambda = 1 - dt / T (memory T); P0 = 1e3 I, trace(P) <= 1e6.',
        '- Kalman: R = the largest `sensors.x_sigma`^2, or (1e-5 rms x)^2 without sensors; '
        'per row i, Q_i = (1 - lambda)^2 R / phi2_i (the random walk whose steady-state gain '
        'gives the memory T in that row: phi^T K = sqrt(Q phi2 / R)), phi2_i the mean square '
        'of row i\'s unknown regressors over the run (the excitation the filter sees, from '
        'the regressors alone: no error or score enters it); P0 = 1e3 I. The memory each row really had (1 / the median fraction '
        'phi^T K of the error an update takes in, after start-up) is given per scenario, '
        'for every discrete method.',
        '- gradient: gamma = min(1, p (1 - lambda)), p the most unknowns in a row (the same '
        'memory along the best-excited direction); alpha = 1e-3 p phi2.', '',
        '## The metrics', '',
        f'All over the samples after start-up (t >= {AFTER_STARTUP:g} s), on the same samples '
        'for every method:', '',
        '- **coefficient error vs. local Jacobian**: rms over the varying elements of '
        'rms_t(estimate - J) / rms_t(J), J = df/dx, df/du of the true plant along the true '
        'trajectory (the truth in simulation; `core/linearize.py`).',
        '- **coefficient error vs. reference coefficients**: the same against the plant\'s '
        'reference values of the reproduction (`core/metrics.py`): the secant coefficients '
        'of eq. 40 for the spring (x2dot = g21 x1 + g22 x2 + h21 u exactly), the Jacobian '
        'for the EBF/STOL. None of the models has an affine term, so on the spring they '
        'converge to the secant, not to the Jacobian (dx2dot/dx1 = -(1 + 3 x1^2) against '
        'the secant -(1 + x1^2)): the first metric has a floor there that no method can '
        'pass.',
        '- **free-run error, ' + ' s and '.join(f'{h:g}' for h in HORIZONS) + ' s**: the '
        'identified model frozen at the start of each window of that length, run from the '
        'measured state with the recorded inputs, rms error in % of the rms state (mean '
        'over the states that move).',
        '- **identification error**: rms e = y - x in % of the rms state. For lyapunov the '
        'model-reference error of eq. 26 (small by construction: C pulls y to x); for the '
        'discrete methods the one-step prediction error. Different quantities: the verdict '
        'compares the discrete methods only; the Lyapunov value is listed.',
        f'- **time to converge after the step** (step scenarios): the time after which every '
        f'varying element stays within {CONVERGE_TOLERANCE:.0%} of the largest magnitude of '
        'its reference coefficient; "never" if it is outside at the end.',
        '- **compute per sample**: wall-clock time of the run / samples, in the same process '
        '(the machine was shared: ratios are more telling than values; see '
        '`bench/bench_methods.py`).', '',
        'A verdict names the lowest value of each metric and the runner-up at the rule\'s '
        'settings; the sentence after it is a likely reason written before the runs '
        '(`REASONS` in `ebf_identifier/studies/compare_doc.py`), not tested by an experiment '
        'here, and labelled so. What was tested: the sensitivity sweep below (each '
        'method\'s own settings) and, for RLS, its trace bound (the wind-up).', '']
