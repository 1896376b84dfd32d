"""The claim measures: pure functions of one run's numbers (and of the runs it compares with).

A measure is ``f(run, **args) -> Outcome``: ``run`` is a :class:`Run` (the arrays of
:func:`~ebf_identifier.io.results.from_history` and the summary of
:func:`~ebf_identifier.offline.report.summarise`), ``args`` come from the claims table
(``config/claims/thesis.yaml``). An argument named ``compare`` is another scenario's
:class:`Run`, one named ``series`` a list of them: the table names the scenarios, the runner
passes their runs. A measure reads no file and keeps no state; :data:`MEASURES` maps the
names the table uses to the functions. (Over 400 lines: one short function per kind of
claim in the table, which reads best in one place.)

Shared definitions (also in the document):

- *diverged*: the first sample where an identifier error is not finite or exceeds
  :data:`DIVERGED` times the linear model's largest error in that state;
- *peak error*: ``100 max|e_i| / max|x_i|`` in percent (the normalised error at the end);
- *typical percent error*: the median of |eq. 49| over the samples where |x_i| is at least
  10 % of max |x_i| (away from zero crossings, where eq. 49 is undefined);
- *on the order of X*: within half a decade of X (a factor sqrt(10));
- *after start-up*: ``t >= AFTER_STARTUP`` (5 s); every rms error, ratio and comparison of
  errors between runs is taken over this window, so that no verdict hangs on the start-up
  transient;
- *follows*: after :data:`FOLLOW_AFTER` s (the same window), the element stays within
  :data:`FOLLOW_TOLERANCE` of its reference's range of variation over the run; the deviation
  is also given as a fraction of the reference's mean magnitude (value-relative).
"""

from dataclasses import dataclass
from dataclasses import field
import math
import pathlib
from typing import Callable

import numpy as np

from ebf_identifier.core.config import element_index
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.offline.report import reference_subsample

__all__ = ['AFTER_STARTUP', 'DIVERGED', 'FOLLOW_AFTER', 'FOLLOW_SENSITIVITY', 'FOLLOW_TOLERANCE',
           'HALF_DECADE', 'MEASURES', 'Outcome', 'Run', 'about', 'divergence_time', 'number',
           'peak_error', 'rms_after', 'typical_percent']

HALF_DECADE = math.sqrt(10.0)
AFTER_STARTUP = 5.0         # s: the window "after start-up" of every error comparison
FOLLOW_AFTER = AFTER_STARTUP
FOLLOW_TOLERANCE = 0.1      # of the reference's range
FOLLOW_SENSITIVITY = (0.5, 2.0)   # the "follows" verdicts also given at these x the tolerance
DIVERGED = 1000.0           # identifier error / the linear model's largest error


@dataclass
class Run:
    """One scenario run offline: its arrays, summary and where its report is."""

    scenario: object
    plant: object
    data: dict
    summary: dict
    report_dir: pathlib.Path | None = None
    elapsed: float = 0.0

    @property
    def name(self) -> str:
        """The scenario name."""
        return self.scenario.name

    def error(self, state: str) -> dict:
        """The :func:`~.core.metrics.error_summary` row of a state."""
        return next(r for r in self.summary['errors'] if r['state'] == state)

    def coefficient(self, element: str) -> dict:
        """The :func:`~.core.metrics.coefficient_summary` row of an element."""
        return next(c for c in self.summary['coefficients'] if c['element'] == element)

    def state_index(self, state: str) -> int:
        """Index of a state by name."""
        return list(self.plant.state_names).index(state)


@dataclass
class Outcome:
    """A claim judged on the numbers: ``ok`` True / False, or None when it cannot be.

    :ivar values: the numbers behind ``measured``, unrounded, by name (the convergence study
        compares them with the converged run's).
    """

    measured: str
    ok: bool | None
    reason: str = ''
    values: dict = field(default_factory=dict)


def about(measured: float, x: float) -> bool:
    """The one rule of "about X" for an error: at most X, or within half a decade above it
    (``measured <= sqrt(10) X``), in the units the thesis states X in."""
    return bool(measured <= HALF_DECADE * x)


def number(v, spec: str = '.3g') -> str:
    """``v`` formatted with ``spec`` if it is a finite number, else as ``str`` (nan, inf)."""
    return format(v, spec) if isinstance(v, (int, float)) and math.isfinite(v) else str(v)


_g = number   # short name for the many formatted values below


# ---------------------------------------------------------------------------- shared
def divergence_time(run: Run) -> float | None:
    """First t where an identifier error is non-finite or > 1000 x the linear model's max."""
    e, el = run.data['e'], run.data['e_linear']
    limit = DIVERGED * np.nanmax(np.abs(el), axis=0)
    with np.errstate(invalid='ignore'):
        bad = ~np.isfinite(e).all(axis=1) | (np.abs(e) > limit).any(axis=1)
    return float(run.data['t'][np.argmax(bad)]) if bad.any() else None


def _diverged_note(run: Run) -> str:
    t = divergence_time(run)
    return '' if t is None else f'identifier diverged at t = {t:.2f} s'


def _window(run: Run, t_end: float | None) -> np.ndarray:
    t = run.data['t']
    return np.ones(len(t), bool) if t_end is None else t < t_end


def peak_error(run: Run, i: int, mask=None, key='e') -> float:
    """100 max|e_i| / max|x_i| (%) over ``mask``."""
    mask = np.ones(len(run.data['t']), bool) if mask is None else mask
    x = np.abs(run.data['x'][mask, i])
    e = np.abs(run.data[key][mask, i])
    if not x.size or x.max() == 0:
        return float('nan')
    with np.errstate(invalid='ignore'):
        return float(100.0 * np.max(e) / x.max()) if np.isfinite(e).all() else float('nan')


def rms_after(run: Run, i: int, key: str = 'e') -> float:
    """rms of ``run.data[key][:, i]`` after start-up (t >= :data:`AFTER_STARTUP`)."""
    v = run.data[key][run.data['t'] >= AFTER_STARTUP, i]
    return float(np.sqrt(np.mean(v ** 2))) if v.size else float('nan')


def _ratio_after(run: Run, state: str) -> float:
    """rms linear / rms identifier error of ``state`` after start-up."""
    i = run.state_index(state)
    a, b = rms_after(run, i, 'e_linear'), rms_after(run, i)
    return a / b if b > 0 else float('inf')


def typical_percent(run: Run, i: int, key='percent_error') -> float:
    """Median |eq. 49| where |x_i| >= 10 % of max|x_i| (%)."""
    x = np.abs(run.data['x'][:, i])
    if not x.size or x.max() == 0:
        return float('nan')
    p = np.abs(run.data[key][x >= 0.1 * x.max(), i])
    return float(np.median(p)) if np.isfinite(p).all() and p.size else float('nan')


def _with_divergence(run: Run, outcome: Outcome, pre: str = '') -> Outcome:
    note = _diverged_note(run)
    if note:
        outcome.measured = f'{note}; {outcome.measured}' + (f'; before it: {pre}' if pre else '')
        outcome.reason = outcome.reason or note
    return outcome


def _rel(a: float, b: float) -> float:
    d = max(abs(a), abs(b))
    return abs(a - b) / d if d > 0 else 0.0


def _final_pair(run: Run):
    """Final g21, h21 and their references a21, b21 (spring)."""
    x_abs, u_abs = run.data['x_abs'][-1:], run.data['u_abs'][-1:]
    a21, b21 = reference_coefficients(run.plant, x_abs, u_abs, ['g21', 'h21'])[0]
    g21, h21 = run.data['G'][-1, 1, 0], run.data['H'][-1, 1, 0]
    return float(g21), float(h21), float(a21), float(b21)


# ---------------------------------------------------------------------------- state errors
def max_error_below(run: Run, limit: float) -> Outcome:
    """Every state's largest identifier error is below ``limit`` (the state's unit)."""
    parts = [f'max|e_{r["state"]}| = {_g(r["max_id"])}' for r in run.summary['errors']]
    ok = all(r['max_id'] < limit for r in run.summary['errors'])
    return Outcome(', '.join(parts), ok, '' if ok else f'an error >= {limit:g}',
                   {f'max_e_{r["state"]}': r['max_id'] for r in run.summary['errors']})


def peak_percent_below(run: Run, limit: float) -> Outcome:
    """Every state's peak error ``100 max|e_i| / max|x_i|`` is below ``limit`` % (the
    thesis's error plots are in percent)."""
    names = list(run.plant.state_names)
    peaks = [peak_error(run, i) for i in range(len(names))]
    ok = all(p < limit for p in peaks)
    return Outcome(', '.join(f'peak e_{s} = {_g(p)} % of max|x_{s}|'
                             for s, p in zip(names, peaks)), bool(ok),
                   '' if ok else f'a peak error >= {limit:g} %',
                   {f'peak_{s}': p for s, p in zip(names, peaks)})


def percent_peak_then_small(run: Run, state: str, within: float, about: float,
                            after_below: float) -> Outcome:
    """|eq. 49| of ``state`` peaks by ``within`` s, about ``about`` % (:func:`about`), then
    stays below ``after_below`` %."""
    i = run.state_index(state)
    t = run.data['t']
    p = np.abs(run.data['percent_error'][:, i])
    if np.isnan(p).all():
        return Outcome('eq. 49 undefined everywhere', None, 'no defined percent error')
    k = int(np.nanargmax(p))
    late = p[t > within]
    after = float(np.nanmax(late)) if late.size and not np.isnan(late).all() else float('nan')
    peak_ok = t[k] <= within
    size_ok = _about(float(p[k]), about)
    after_ok = after < after_below
    fails = [w for w, good in ((f'peak not within {within:g} s', peak_ok),
                               (f'peak {_g(p[k])} % not about {about:g} %', size_ok),
                               (f'{_g(after)} % after {within:g} s, not < {after_below:g} %',
                                after_ok)) if not good]
    return Outcome(f'peak |xi_{state}| = {_g(p[k])} % at t = {t[k]:.2f} s; max after '
                   f'{within:g} s {_g(after)} %', not fails, '; '.join(fails),
                   {'peak': float(p[k]), 't_peak': float(t[k]), 'max_after': after})


def typical_about(run: Run, state: str, linear: float, identifier: float,
                  factor: float) -> Outcome:
    """Typical |eq. 49| of ``state``: the linear model's about ``linear`` %, the identifier's
    about ``identifier`` %, and their ratio identifier / linear about ``factor`` (each by
    :func:`about`: the thesis's "on the order of X or less")."""
    i = run.state_index(state)
    lin, ident = typical_percent(run, i, 'percent_error_linear'), typical_percent(run, i)
    ratio = ident / lin if lin > 0 else float('nan')
    checks = ((f'linear {_g(lin)} % not about {linear:g} %', _about(lin, linear)),
              (f'identifier {_g(ident)} % not about {identifier:g} %', _about(ident, identifier)),
              (f'ratio {_g(ratio)} not about {factor:g}', _about(ratio, factor)))
    fails = [w for w, good in checks if not good]
    out = Outcome(f'{state}: typical |xi| linear {_g(lin)} %, identifier {_g(ident)} %, '
                  f'identifier / linear {_g(ratio)} (rms ratio linear / identifier, t >= '
                  f'{AFTER_STARTUP:g} s: {_g(_ratio_after(run, state))})', not fails,
                  '; '.join(fails), {'typical_linear': lin, 'typical_identifier': ident,
                                     'ratio': ratio, 'rms_ratio': _ratio_after(run, state)})
    return _with_divergence(run, out)


def ratio_about(run: Run, state: str, factor: float) -> Outcome:
    """Typical |eq. 49| of ``state``, identifier / linear model, about ``factor``."""
    i = run.state_index(state)
    lin, ident = typical_percent(run, i, 'percent_error_linear'), typical_percent(run, i)
    ratio = ident / lin if lin > 0 else float('nan')
    ok = _about(ratio, factor)
    out = Outcome(f'{state}: typical |xi| identifier {_g(ident)} % / linear {_g(lin)} % = '
                  f'{_g(ratio)} (rms ratio linear / identifier, t >= {AFTER_STARTUP:g} s: '
                  f'{_g(_ratio_after(run, state))})', ok,
                  '' if ok else f'{state} ratio {_g(ratio)} not about {factor:g}',
                  {'typical_linear': lin, 'typical_identifier': ident, 'ratio': ratio,
                   'rms_ratio': _ratio_after(run, state)})
    return _with_divergence(run, out)


def ratio_at_least(run: Run, state: str, limit: float) -> Outcome:
    """The rms error ratio linear / identifier of ``state`` is at least ``limit``."""
    ratio = _ratio_after(run, state)
    i = run.state_index(state)
    ok = bool(ratio >= limit)
    text = (f'{state}: rms ratio linear / identifier (t >= {AFTER_STARTUP:g} s) = {_g(ratio)}; '
            f'typical |xi| linear {_g(typical_percent(run, i, "percent_error_linear"))} %, '
            f'identifier {_g(typical_percent(run, i))} %')
    return _with_divergence(run, Outcome(text, ok, '' if ok else
                                         f'{state} ratio {_g(ratio)} < {limit:g}',
                                         {'rms_ratio': ratio}))


def ratios_at_least(run: Run, states: list, limit: float) -> Outcome:
    """The rms error ratio linear / identifier of every one of ``states`` is >= ``limit``."""
    ratios = {s: _ratio_after(run, s) for s in states}
    ok = all(r >= limit for r in ratios.values())
    out = Outcome(', '.join(f'{s}: rms ratio linear / identifier {_g(r)}'
                            for s, r in ratios.items()) + f' (t >= {AFTER_STARTUP:g} s)',
                  bool(ok),
                  '' if ok else f'a ratio < {limit:g}',
                  {f'rms_ratio_{s}': r for s, r in ratios.items()})
    return _with_divergence(run, out)


def ratio_below(run: Run, state: str, limit: float) -> Outcome:
    """The rms error ratio linear / identifier of ``state`` is below ``limit``, and the
    typical |eq. 49| of both below ``typical_below`` % when given."""
    ratio = _ratio_after(run, state)
    i = run.state_index(state)
    lin, ident = typical_percent(run, i, 'percent_error_linear'), typical_percent(run, i)
    ok = bool(ratio < limit)
    return Outcome(f'{state}: rms ratio (t >= {AFTER_STARTUP:g} s) = {_g(ratio)}; typical '
                   f'|xi| linear {_g(lin)} %, identifier {_g(ident)} %', ok,
                   '' if ok else f'the identifier reduces the {state} error '
                                 f'{_g(ratio)} times',
                   {'rms_ratio': ratio, 'typical_linear': lin, 'typical_identifier': ident})


def negligible_error(run: Run, state: str, factor: float) -> Outcome:
    """The identifier's max error in ``state`` is at most ``factor`` x the linear model's."""
    r = run.error(state)
    ok = bool(r['max_id'] <= factor * r['max_linear'])
    return Outcome(f'{state}: max|e| identifier {_g(r["max_id"])} {r["unit"]}, linear '
                   f'{_g(r["max_linear"])} {r["unit"]}', ok,
                   '' if ok else f'{state} identifier error not negligible',
                   {'max_linear': r['max_linear']})


def percent_peak_and_typical(run: Run, state: str, peak_at_least: float,
                             typical: float) -> Outcome:
    """max |eq. 49| of ``state`` >= ``peak_at_least`` %, its typical value about ``typical``
    % (:func:`about`)."""
    i = run.state_index(state)
    p = np.abs(run.data['percent_error'][:, i])
    peak = float(np.nanmax(p)) if np.isfinite(p[~np.isnan(p)]).all() else float('nan')
    typ = typical_percent(run, i)
    fails = [w for w, good in (
        (f'max |xi_{state}| {_g(peak)} % < {peak_at_least:g} %', peak >= peak_at_least),
        (f'typical {_g(typ)} % not about {typical:g} %', _about(typ, typical)))
        if not good]
    out = Outcome(f'max |xi_{state}| = {_g(peak)} %, typical |xi_{state}| = {_g(typ)} %',
                  not fails, '; '.join(fails), {'typical': typ})
    return _with_divergence(run, out)


def transition_v(run: Run, drop: float, order: float) -> Outcome:
    """V falls by more than ``drop`` ft/s and its typical |eq. 49| is about ``order`` % or
    less (:func:`about`); the peak normalised error is given beside it."""
    i = run.state_index('V')
    fell = float(np.max(run.plant.x_ref[i] - run.data['x_abs'][:, i]))
    p = peak_error(run, i)
    typ = typical_percent(run, i)
    ok = bool(fell > drop and _about(typ, order))
    fails = [w for w, good in ((f'V fell only {fell:.1f} ft/s', fell > drop),
                               (f'typical V error {_g(typ)} % not about {order:g} %',
                                _about(typ, order)))
             if not good]
    out = Outcome(f'V fell by {fell:.1f} ft/s; typical |xi_V| {_g(typ)} % (peak V error '
                  f'{_g(p)} % of max|x_V|)', ok, '; '.join(fails),
                  {'fell': fell, 'typical': typ, 'peak': p})
    t_div = divergence_time(run)
    pre = '' if t_div is None else f'peak V error {_g(peak_error(run, i, _window(run, t_div)))} %'
    return _with_divergence(run, out, pre)


def decreasing_error(run: Run, series: list, labels: list, state: str,
                     factor: float) -> Outcome:
    """The rms identifier error of ``state`` does not grow along ``series`` (runs, named
    ``labels`` in the text), and its largest and smallest differ by at most ``factor``."""
    rms = [rms_after(r, r.state_index(state)) for r in series]
    finite = all(math.isfinite(v) for v in rms)
    order = finite and all(a >= b for a, b in zip(rms, rms[1:]))
    slight = finite and max(rms) <= factor * min(rms)
    ok = bool(order and slight)
    t_end = [divergence_time(r) for r in series]
    t_end = min([t for t in t_end if t is not None], default=None)
    unit = series[0].error(state)['unit']
    text = (f'rms {state} error {" / ".join(labels)} elements: '
            + ' / '.join(_g(v) for v in rms) + f' {unit} (t >= {AFTER_STARTUP:g} s)')
    if t_end is not None:
        i = series[0].state_index(state)
        pre = []
        for r in series:
            m = r.data['t'] < t_end
            pre.append(_g(float(np.sqrt(np.mean(r.data['e'][m, i] ** 2)))))
        text += f'; before the first divergence (t < {t_end:.2f} s): ' + ' / '.join(pre)
    reason = '' if ok else ('a run diverged' if not finite else
                            'not decreasing with fewer elements' if not order else
                            f'differences larger than a factor {factor:g}')
    return Outcome(text, ok, reason, {f'rms_{lab}': v for lab, v in zip(labels, rms)})


# ---------------------------------------------------------------------------- coefficients
def follows(run: Run, element: str, reference: str) -> Outcome:
    """``element`` follows its reference (named ``reference`` in the text) after
    :data:`FOLLOW_AFTER` s, within :data:`FOLLOW_TOLERANCE` of the reference's range; the
    verdicts at the tolerances :data:`FOLLOW_SENSITIVITY` x it are in ``values``."""
    sub = reference_subsample(len(run.data['t']))
    ts = run.data['t'][sub]
    ref = reference_coefficients(run.plant, run.data['x_abs'][sub], run.data['u_abs'][sub],
                                 [element])[:, 0]
    which, r, c = element_index(element, run.plant.n, run.plant.m)
    est = (run.data['G'] if which == 'G' else run.data['H'])[sub, r, c]
    span = float(ref.max() - ref.min())
    tol = FOLLOW_TOLERANCE * span
    dev = np.abs(est - ref)
    late = ts >= FOLLOW_AFTER
    if not late.any():
        return Outcome(f'run shorter than {FOLLOW_AFTER:g} s', None,
                       f'run shorter than {FOLLOW_AFTER:g} s')
    worst = float(np.max(dev[late])) if np.isfinite(dev[late]).all() else float('nan')
    outside = np.flatnonzero(~(dev <= tol))
    if not outside.size:
        settle = f'{ts[0]:.1f} s'
    elif outside[-1] == len(ts) - 1:
        settle = 'never'
    else:
        settle = f'{ts[outside[-1] + 1]:.1f} s'
    ok = bool(worst <= tol)
    scale = float(np.mean(np.abs(ref[late])))
    rel_range = 100.0 * worst / span if span > 0 else float('nan')
    rel_value = 100.0 * worst / scale if scale > 0 else float('nan')
    values = {'worst': worst, 'of_variation': rel_range / 100.0, 'of_value': rel_value / 100.0}
    for f in FOLLOW_SENSITIVITY:
        values[f'ok_at_{f:g}x'] = bool(worst <= f * tol)
    sens = ', '.join(f'{"holds" if values[f"ok_at_{f:g}x"] else "fails"} at {f:g}x'
                     for f in FOLLOW_SENSITIVITY)
    out = Outcome(f'{element}: max|{element} - {reference}| after {FOLLOW_AFTER:g} s = '
                  f'{_g(worst)} = {_g(rel_range, ".2g")} % of its variation, '
                  f'{_g(rel_value, ".2g")} % of |{reference}| (tolerance {_g(tol)}; {sens}), '
                  f'within it from t = {settle}', ok,
                  '' if ok else f'{element} deviates by {_g(worst)} > {_g(tol)}', values)
    return _with_divergence(run, out)


def stiffness_input(run: Run, within: float, residual: float) -> Outcome:
    """Spring with stiffness and input nonlinearities: g21, h21 end away from a21, b21 (by
    more than ``within``, relative) on a solution of eq. 44 (residual at most ``residual``
    of the stiffness term)."""
    g21, h21, a21, b21 = _final_pair(run)
    x1, u = run.data['x'][-1, 0], run.data['u'][-1, 0]
    term = (g21 - a21) * x1
    resid = term + (h21 - b21) * u
    wrong = abs(g21 - a21) > within * abs(a21) and abs(h21 - b21) > within * abs(b21)
    eq44 = abs(resid) <= residual * abs(term)
    fails = [w for w, good in ((f'g21, h21 identified (within {100 * within:g} %)', wrong),
                               ('eq. 44 residual not small', eq44)) if not good]
    return Outcome(f'final g21 = {g21:.4f} vs a21 = {a21:.4f}, h21 = {h21:.4f} vs b21 = '
                   f'{b21:.4f}; eq. 44: (g21 - a21) x1 = {_g(term)}, residual {_g(resid)}',
                   not fails, '; '.join(fails),
                   {'g21': g21, 'h21': h21, 'a21': a21, 'b21': b21, 'term': float(term)})


def same_equilibrium(run: Run, compare: Run, within: float) -> Outcome:
    """Final g21 and h21 of this run (the ramp) and of ``compare`` (the step) agree within
    ``within`` (relative)."""
    a, b = _final_pair(compare)[:2], _final_pair(run)[:2]
    rel = [abs(p - q) / max(abs(p), abs(q)) for p, q in zip(a, b)]
    ok = all(r <= within for r in rel)
    return Outcome(f'final g21 step {a[0]:.4f} / ramp {b[0]:.4f}, h21 step {a[1]:.4f} / ramp '
                   f'{b[1]:.4f} (differ {_g(100 * max(rel), ".2g")} %)', ok,
                   '' if ok else f'step and ramp equilibria differ by > {100 * within:g} %',
                   {'g21_step': a[0], 'g21_ramp': b[0], 'h21_step': a[1], 'h21_ramp': b[1]})


def _final_differences(run: Run, compare: Run) -> dict:
    return {c['element']: _rel(c['final'], compare.coefficient(c['element'])['final'])
            for c in run.summary['coefficients']}


def some_final_differs(run: Run, compare: Run, above: float) -> Outcome:
    """Some final estimate differs from ``compare``'s (the Table 1 start) by > ``above``."""
    rels = _final_differences(run, compare)
    finite = all(math.isfinite(r) for r in rels.values())
    ok = finite and any(r > above for r in rels.values())
    out = Outcome('final values differ from the Table 1 start by ' + ', '.join(
        f'{k} {_g(100 * v, ".2g")} %' for k, v in rels.items()), bool(ok),
        '' if ok else 'a run diverged' if not finite
        else f'all final values within {100 * above:g} %', {f'differ_{k}': v for k, v in rels.items()})
    return _with_divergence(run, out)


def same_finals_exactly(run: Run, compare: Run, elements: list, within: float) -> Outcome:
    """Exactly ``elements`` end within ``within`` (relative) of ``compare``'s finals."""
    rels = _final_differences(run, compare)
    same = {k for k, v in rels.items() if v <= within}
    ok = same == set(elements)
    return Outcome(f'within {100 * within:g} % of the Table 1 start: '
                   f'{", ".join(sorted(same)) or "none"}',
                   ok, '' if ok else 'a different set of elements ends the same')


def mixed_errors(run: Run, compare: Run) -> Outcome:
    """rms identifier errors over ``compare``'s: V lower, gamma the same (within half a
    decade), q higher."""
    q = {s: rms_after(run, run.state_index(s)) / rms_after(compare, compare.state_index(s))
         for s in ('V', 'gamma', 'q')}
    ok = bool(q['V'] < 1.0 and 1.0 / HALF_DECADE <= q['gamma'] <= HALF_DECADE and q['q'] > 1.0)
    return Outcome(f'rms identifier error (t >= {AFTER_STARTUP:g} s), zero start / Table 1 '
                   'start: ' + ', '.join(
        f'{s} {_g(v)}' for s, v in q.items()), ok,
        '' if ok else 'not V lower, gamma the same (half a decade), q higher',
        {f'ratio_{s}': v for s, v in q.items()})


_about = about

#: The measures by the name the claims table uses.
MEASURES: dict[str, Callable[..., Outcome]] = {f.__name__: f for f in (
    max_error_below, peak_percent_below, percent_peak_then_small, typical_about, ratio_about,
    ratio_at_least, ratios_at_least, ratio_below, negligible_error, percent_peak_and_typical,
    transition_v, decreasing_error, follows, stiffness_input, same_equilibrium,
    some_final_differs, same_finals_exactly, mixed_errors)}
