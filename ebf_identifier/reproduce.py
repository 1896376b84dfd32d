"""Reproduce the thesis: run every shipped scenario, judge its reported results, write the doc.

:func:`reproduce` runs each scenario of ``config/`` (:func:`~.scenario_io.list_scenarios`)
with the offline *sampled* core (:func:`~.core.simulate.run_sampled`: the numbers the node
graph computes, bit for bit -- the graph's integration tests check that), writes its results
and report (:mod:`ebf_identifier.report`) under a new folder of ``out``, and then checks the
thesis's reported results (``/work/shared/reference/thesis_tables.yaml``, sections III.D,
IV.B, IV.C of the thesis text) against the numbers with the explicit criteria of
:data:`CLAIMS`. :func:`write_doc` writes ``docs/reproduction.md`` from them and copies a few
figures per experiment next to it (``figures/``).

Every verdict is computed: a claim holds or not by its criterion (stated in the document);
an experiment is *reproduced* if all its claims hold, *not reproduced* if none does, *partly*
otherwise. Nothing here is tuned to match the thesis.

Shared definitions (also in the document):

- *diverged*: the first sample where an identifier error is not finite or exceeds 1000 times
  the linear model's largest error in that state;
- *peak error*: ``100 max|e_i| / max|x_i|`` in percent (the normalised error at the end);
- *typical percent error*: the median of |eq. 49| over the samples where |x_i| is at least
  10 % of max |x_i| (away from zero crossings, where eq. 49 is undefined);
- *on the order of X*: within half a decade of X (a factor sqrt(10));
- *follows*: after 5 s, the element stays within 10 % of its reference's range of variation
  over the run (the largest deviation after 5 s <= 0.1 (max ref - min ref)).
"""

from dataclasses import dataclass
from dataclasses import field
import datetime
import math
import os
import pathlib
import shutil
import subprocess
import time

import numpy as np

from ebf_identifier.errors import UserError

__all__ = ['CLAIMS', 'Claim', 'Outcome', 'Run', 'judge', 'reproduce', 'run_scenario_offline',
           'write_doc']

HALF_DECADE = math.sqrt(10.0)
FOLLOW_AFTER = 5.0          # s
FOLLOW_TOLERANCE = 0.1      # of the reference's range
DIVERGED = 1000.0           # identifier error / the linear model's largest error
THESIS_TEXT = '/work/shared/seed/000_478923a14d33388e.txt'
THESIS_TABLES = '/work/shared/reference/thesis_tables.yaml'


@dataclass
class Run:
    """One scenario run offline: its arrays, summary and where its report is."""

    scenario: object
    plant: object
    data: dict
    summary: dict
    report_dir: pathlib.Path
    elapsed: float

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
    """A claim judged on the numbers: ``ok`` True / False, or None when it cannot be."""

    measured: str
    ok: bool | None
    reason: str = ''


@dataclass
class Claim:
    """A result the thesis reports, the criterion that decides it, and how to measure it."""

    thesis: str       # what the thesis says, with section / figure
    criterion: str    # the rule, in words
    measure: object   # f(run, runs) -> Outcome
    needs: tuple = field(default_factory=tuple)   # other scenarios it compares with


# ---------------------------------------------------------------------------- measures
def _g(v, spec='.3g') -> str:
    return format(v, spec) if isinstance(v, (int, float)) and math.isfinite(v) else str(v)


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


def spring_state_error(run: Run, runs) -> Outcome:
    parts = [f'max|e_{r["state"]}| = {_g(r["max_id"])}' for r in run.summary['errors']]
    ok = all(r['max_id'] < 0.15 for r in run.summary['errors'])
    return Outcome(', '.join(parts), ok, '' if ok else 'an error >= 0.15')


def spring_g0_x2(run: Run, runs) -> Outcome:
    i = run.state_index('x2')
    t = run.data['t']
    p = np.abs(run.data['percent_error'][:, i])
    if np.isnan(p).all():
        return Outcome('eq. 49 undefined everywhere', None, 'no defined percent error')
    k = int(np.nanargmax(p))
    late = p[t > 3.0]
    after = float(np.nanmax(late)) if late.size and not np.isnan(late).all() else float('nan')
    peak_ok = t[k] <= 3.0
    size_ok = 3.0 / HALF_DECADE <= p[k] <= 3.0 * HALF_DECADE
    after_ok = after < 0.1
    fails = [w for w, good in (('peak not within 3 s', peak_ok),
                               (f'peak {_g(p[k])} % not about 3 %', size_ok),
                               (f'{_g(after)} % after 3 s, not < 0.1 %', after_ok)) if not good]
    return Outcome(f'peak |xi_x2| = {_g(p[k])} % at t = {t[k]:.2f} s; max after 3 s '
                   f'{_g(after)} %', not fails, '; '.join(fails))


def follows(element: str, exact: str):
    """Claim measure: ``element`` follows its reference after FOLLOW_AFTER s."""
    def measure(run: Run, runs) -> Outcome:
        from ebf_identifier.core.config import element_index
        from ebf_identifier.report import reference_subsample
        from ebf_identifier.core.metrics import reference_coefficients
        sub = reference_subsample(len(run.data['t']))
        ts = run.data['t'][sub]
        ref = reference_coefficients(run.plant, run.data['x_abs'][sub], run.data['u_abs'][sub],
                                     [element])[:, 0]
        which, r, c = element_index(element, run.plant.n, run.plant.m)
        est = (run.data['G'] if which == 'G' else run.data['H'])[sub, r, c]
        tol = FOLLOW_TOLERANCE * float(ref.max() - ref.min())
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
        out = Outcome(f'{element}: max|{element} - {exact}| after {FOLLOW_AFTER:g} s = '
                      f'{_g(worst)} (tolerance {_g(tol)}), within it from t = {settle}', ok,
                      '' if ok else f'{element} deviates by {_g(worst)} > {_g(tol)}')
        return _with_divergence(run, out)
    return measure


def _final_pair(run: Run):
    from ebf_identifier.core.metrics import reference_coefficients
    x_abs, u_abs = run.data['x_abs'][-1:], run.data['u_abs'][-1:]
    a21, b21 = reference_coefficients(run.plant, x_abs, u_abs, ['g21', 'h21'])[0]
    g21, h21 = run.data['G'][-1, 1, 0], run.data['H'][-1, 1, 0]
    return float(g21), float(h21), float(a21), float(b21)


def stiffness_input(run: Run, runs) -> Outcome:
    g21, h21, a21, b21 = _final_pair(run)
    x1, u = run.data['x'][-1, 0], run.data['u'][-1, 0]
    term = (g21 - a21) * x1
    resid = term + (h21 - b21) * u
    wrong = abs(g21 - a21) > 0.01 * abs(a21) and abs(h21 - b21) > 0.01 * abs(b21)
    eq44 = abs(resid) <= 1e-3 * abs(term)
    fails = [w for w, good in (('g21, h21 identified (within 1 %)', wrong),
                               ('eq. 44 residual not small', eq44)) if not good]
    return Outcome(f'final g21 = {g21:.4f} vs a21 = {a21:.4f}, h21 = {h21:.4f} vs b21 = '
                   f'{b21:.4f}; eq. 44: (g21 - a21) x1 = {_g(term)}, residual {_g(resid)}',
                   not fails, '; '.join(fails))


def same_equilibrium(run: Run, runs) -> Outcome:
    step = runs['spring_stiffness_input_step']
    a, b = _final_pair(step)[:2], _final_pair(run)[:2]
    rel = [abs(p - q) / max(abs(p), abs(q)) for p, q in zip(a, b)]
    ok = all(r <= 0.01 for r in rel)
    return Outcome(f'final g21 step {a[0]:.4f} / ramp {b[0]:.4f}, h21 step {a[1]:.4f} / ramp '
                   f'{b[1]:.4f} (differ {_g(100 * max(rel), ".2g")} %)', ok,
                   '' if ok else 'step and ramp equilibria differ by > 1 %')


def ratio_at_least(state: str, limit: float):
    """Claim measure: rms ratio linear / identifier of ``state`` >= ``limit``."""
    def measure(run: Run, runs) -> Outcome:
        r = run.error(state)
        i = run.state_index(state)
        ok = bool(r['ratio_rms'] >= limit)
        out = Outcome(f'{state}: rms ratio linear / identifier = {_g(r["ratio_rms"])}; typical '
                      f'|xi| linear {_g(typical_percent(run, i, "percent_error_linear"))} %, '
                      f'identifier {_g(typical_percent(run, i))} %', ok,
                      '' if ok else f'{state} ratio {_g(r["ratio_rms"])} < {limit:g}')
        return _with_divergence(run, out)
    return measure


def no_significant_reduction(state: str, limit: float):
    """Claim measure: rms ratio linear / identifier of ``state`` < ``limit``."""
    def measure(run: Run, runs) -> Outcome:
        r = run.error(state)
        i = run.state_index(state)
        ok = bool(r['ratio_rms'] < limit)
        return Outcome(f'{state}: rms ratio = {_g(r["ratio_rms"])}; typical |xi| linear '
                       f'{_g(typical_percent(run, i, "percent_error_linear"))} %, identifier '
                       f'{_g(typical_percent(run, i))} %', ok,
                       '' if ok else f'the identifier reduces the {state} error '
                                     f'{_g(r["ratio_rms"])} times')
    return measure


def no_error(state: str):
    """Claim measure: identifier's max error in ``state`` <= 1e-3 x the linear model's."""
    def measure(run: Run, runs) -> Outcome:
        r = run.error(state)
        ok = bool(r['max_id'] <= 1e-3 * r['max_linear'])
        return Outcome(f'{state}: max|e| identifier {_g(r["max_id"])} {r["unit"]}, linear '
                       f'{_g(r["max_linear"])} {r["unit"]}', ok,
                       '' if ok else f'{state} identifier error not negligible')
    return measure


def transition_v(run: Run, runs) -> Outcome:
    i = run.state_index('V')
    drop = float(np.max(run.plant.x_ref[i] - run.data['x_abs'][:, i]))
    p = peak_error(run, i)
    limit = 1e-2 * HALF_DECADE
    ok = bool(drop > 50.0 and p <= limit)
    fails = [w for w, good in ((f'V fell only {drop:.1f} ft/s', drop > 50.0),
                               (f'peak V error {_g(p)} % > {limit:.3f} %', p <= limit))
             if not good]
    out = Outcome(f'V fell by {drop:.1f} ft/s; peak V error {_g(p)} % of max|x_V|', ok,
                  '; '.join(fails))
    t_div = divergence_time(run)
    pre = '' if t_div is None else f'peak V error {_g(peak_error(run, i, _window(run, t_div)))} %'
    return _with_divergence(run, out, pre)


def fewer_elements(run: Run, runs) -> Outcome:
    names = ['ebf_transition_row1_six', 'ebf_transition_row1_four', 'ebf_transition_row1_two']
    rms = [runs[n].error('V')['rms_id'] for n in names]
    finite = all(math.isfinite(v) for v in rms)
    order = finite and rms[0] >= rms[1] >= rms[2]
    slight = finite and max(rms) <= 3.0 * min(rms)
    ok = bool(order and slight)
    t_end = [divergence_time(runs[n]) for n in names]
    t_end = min([t for t in t_end if t is not None], default=None)
    text = 'rms V error six / four / two elements: ' + ' / '.join(_g(v) for v in rms) + ' ft/s'
    if t_end is not None:
        pre = []
        for n in names:
            m = runs[n].data['t'] < t_end
            pre.append(_g(float(np.sqrt(np.mean(runs[n].data['e'][m, 0] ** 2)))))
        text += f'; before the first divergence (t < {t_end:.2f} s): ' + ' / '.join(pre)
    reason = '' if ok else ('a run diverged' if not finite else
                            'not decreasing with fewer elements' if not order else
                            'differences larger than a factor 3')
    return Outcome(text, ok, reason)


def v_gamma_small(run: Run, runs) -> Outcome:
    ratios = {s: run.error(s)['ratio_rms'] for s in ('V', 'gamma')}
    ok = all(r >= 10.0 for r in ratios.values())
    out = Outcome(', '.join(f'{s}: rms ratio linear / identifier {_g(r)}'
                            for s, r in ratios.items()), bool(ok),
                  '' if ok else 'a ratio < 10')
    return _with_divergence(run, out)


def q_percent(run: Run, runs) -> Outcome:
    i = run.state_index('q')
    p = np.abs(run.data['percent_error'][:, i])
    peak = float(np.nanmax(p)) if np.isfinite(p[~np.isnan(p)]).all() else float('nan')
    typ = typical_percent(run, i)
    lo, hi = 2.0 / HALF_DECADE, 3.0 * HALF_DECADE
    fails = [w for w, good in ((f'max |xi_q| {_g(peak)} % < 10 %', peak >= 10.0),
                               (f'typical {_g(typ)} % not about 2-3 %', lo <= typ <= hi))
             if not good]
    out = Outcome(f'max |xi_q| = {_g(peak)} %, typical |xi_q| = {_g(typ)} %', not fails,
                  '; '.join(fails))
    return _with_divergence(run, out)


def _rel(a: float, b: float) -> float:
    d = max(abs(a), abs(b))
    return abs(a - b) / d if d > 0 else 0.0


def non_unique(run: Run, runs) -> Outcome:
    base = runs['ebf_transition_rows']
    rels = {c['element']: _rel(c['final'], base.coefficient(c['element'])['final'])
            for c in run.summary['coefficients']}
    finite = all(math.isfinite(r) for r in rels.values())
    ok = finite and any(r > 0.1 for r in rels.values())
    out = Outcome('final values differ from the Table 1 start by ' + ', '.join(
        f'{k} {_g(100 * v, ".2g")} %' for k, v in rels.items()), bool(ok),
        '' if ok else 'a run diverged' if not finite else 'all final values within 10 %')
    return _with_divergence(run, out)


def only_22_same(run: Run, runs) -> Outcome:
    base = runs['ebf_transition_rows']
    rels = {c['element']: _rel(c['final'], base.coefficient(c['element'])['final'])
            for c in run.summary['coefficients']}
    same = {k for k, v in rels.items() if v <= 0.1}
    ok = same == {'g22', 'h22'}
    return Outcome(f'within 10 % of the Table 1 start: {", ".join(sorted(same)) or "none"}',
                   ok, '' if ok else 'a different set of elements ends the same')


def mixed_errors(run: Run, runs) -> Outcome:
    base = runs['ebf_transition_rows']
    q = {s: run.error(s)['rms_id'] / base.error(s)['rms_id'] for s in ('V', 'gamma', 'q')}
    ok = bool(q['V'] < 1.0 and 0.5 <= q['gamma'] <= 2.0 and q['q'] > 1.0)
    return Outcome('rms identifier error, zero start / Table 1 start: ' + ', '.join(
        f'{s} {_g(v)}' for s, v in q.items()), ok,
        '' if ok else 'not V lower, gamma same (factor 2), q higher')


# ---------------------------------------------------------------------------- claims
_SPRING_FIG4 = Claim(
    'state identification error < 0.15 in every case (sec. III.D, Fig. 4)',
    'max |e_i| < 0.15 for every state', spring_state_error)
_SPRING_G0 = Claim(
    'with g21, g22 starting at 0: x2 error peaks about 3 % within 3 s, then < 0.1 % '
    '(sec. III.D, Fig. 5)',
    'peak of |eq. 49| for x2 at t <= 3 s, of the order of 3 %, and < 0.1 % for t > 3 s',
    spring_g0_x2)
_G21 = Claim(
    'g21 follows the stiffness variation -(1 + x1^2) (sec. III.D, Fig. 6-8, 13)',
    'g21 follows a21 = -(1 + x1^2) (see "follows")', follows('g21', 'a21'))
_G21_G0 = Claim(
    'starting at 0, g21 differs little from -(1 + x1^2) after about 3 s (sec. III.D, Fig. 7, '
    '13)', 'g21 follows a21 = -(1 + x1^2) (see "follows")', follows('g21', 'a21'))
_G22 = Claim(
    'the damping nonlinearity is identified: g22 follows -5 (1 + eps1 x1^2) (sec. III.D, '
    'Fig. 10, 12, 14)', 'g22 follows a22 = -5 (1 + eps1 x1^2) (see "follows")',
    follows('g22', 'a22'))
_INPUT = Claim(
    'stiffness + input nonlinearities NOT identified: g21, h21 settle on a non-unique solution '
    'of eq. 44 (sec. III.D, Fig. 15-18)',
    'at the end |g21 - a21| > 1 % |a21| and |h21 - b21| > 1 % |b21| (a21 = -(1 + x1^2), '
    'b21 = 1 + eps2 x2^2), and |(g21 - a21) x1 + (h21 - b21) u| <= 1e-3 |(g21 - a21) x1|',
    stiffness_input)
_SAME_EQ = Claim(
    'the equilibrium values of g21 and h21 are the same for the step and the ramp (sec. '
    'III.D, Fig. 15b, 17b)', 'final g21 and h21 of the step and ramp runs within 1 %',
    same_equilibrium, ('spring_stiffness_input_step',))

CLAIMS: dict[str, list[Claim]] = {
    'spring_stiffness_step': [_SPRING_FIG4, _G21],
    'spring_stiffness_ramp': [_SPRING_FIG4, _G21],
    'spring_stiffness_G0_zero_step': [_SPRING_G0, _G21_G0],
    'spring_stiffness_G0_zero_ramp': [_SPRING_G0, _G21_G0],
    'spring_stiffness_damping_step': [_SPRING_FIG4, _G21, _G22],
    'spring_stiffness_damping_ramp': [_SPRING_FIG4, _G21, _G22],
    'spring_stiffness_damping_G0_zero_step': [_SPRING_G0, _G21_G0, _G22],
    'spring_stiffness_damping_G0_zero_ramp': [_SPRING_G0, _G21_G0, _G22],
    'spring_stiffness_input_step': [_SPRING_FIG4, _INPUT],
    'spring_stiffness_input_ramp': [_SPRING_FIG4, _INPUT, _SAME_EQ],
    'ebf_sinusoid': [
        Claim('velocity: linear model about 3 %, identifier about 0.01 %, a factor 1e-2 '
              '(sec. IV.B, Fig. 23)', 'rms error ratio linear / identifier of V >= 30',
              ratio_at_least('V', 30.0)),
        Claim('flight-path angle: identifier error one tenth of the linear one (sec. IV.B, '
              'Fig. 24)', 'rms error ratio of gamma >= 10', ratio_at_least('gamma', 10.0)),
        Claim('pitch rate: errors < 10 % most of the time for both, no significant reduction '
              '(sec. IV.B, Fig. 25)', 'rms error ratio of q < 3',
              no_significant_reduction('q', 3.0)),
        Claim('attitude angle: no identifier error (sec. IV.B, Fig. 26)',
              'max |e_theta| of the identifier <= 1e-3 x the linear model\'s',
              no_error('theta')),
    ],
}
_V_TRANSITION = Claim(
    'velocity percent error of the order of 1e-2 % or less while V changes by more than '
    '60 ft/s (sec. IV.C, Fig. 30)',
    'V falls by > 50 ft/s, and the peak V error 100 max|e_V| / max|x_V| <= 0.032 % (1e-2 % '
    'and half a decade)', transition_v)
CLAIMS['ebf_transition_row1_six'] = [_V_TRANSITION]
CLAIMS['ebf_transition_row1_four'] = [_V_TRANSITION]
CLAIMS['ebf_transition_row1_two'] = [_V_TRANSITION, Claim(
    'fewer varying elements give slightly less V error: six > four > two (sec. IV.C, '
    'Fig. 30a-c)', 'rms V error of the identifier six >= four >= two, all within a factor 3',
    fewer_elements, ('ebf_transition_row1_six', 'ebf_transition_row1_four'))]
CLAIMS['ebf_transition_rows'] = [
    Claim('one element per row: V and gamma errors small (sec. IV.C, Fig. 39a, 40a)',
          'rms error ratio linear / identifier >= 10 for V and gamma', v_gamma_small),
    Claim('q percent error often reaches 10 % near zero crossings, otherwise 2-3 % '
          '(sec. IV.C, Fig. 41a)',
          'max |eq. 49| of q >= 10 %, typical |eq. 49| of q within half a decade of 2-3 % '
          '(0.63-9.5 %)', q_percent)]
CLAIMS['ebf_transition_rows_G0_zero'] = [
    Claim('different initial values lead to different final values when two or more '
          'elements of a row vary (non-uniqueness, sec. IV.C)',
          'some final value differs by > 10 % from the run with Table 1 initial values',
          non_unique, ('ebf_transition_rows',)),
    Claim('only g22 and h22 end as with Table 1 initial values (sec. IV.C, Fig. 37, 38 vs. '
          '35, 36)', 'exactly g22 and h22 end within 10 % of the Table 1 run', only_22_same,
          ('ebf_transition_rows',)),
    Claim('mixed: V error decreased, gamma the same, q increased (sec. IV.C, Fig. 39-41)',
          'rms identifier error zero start / Table 1 start: V < 1, gamma 0.5-2, q > 1',
          mixed_errors, ('ebf_transition_rows',))]

#: Figures of each experiment copied into the document.
DOC_FIGURES = {'spring': ['coefficients.png', 'error_x2.png'],
               'ebf_sinusoid': ['error_V.png', 'error_gamma.png', 'error_q.png',
                                'coefficients.png'],
               'ebf_transition': ['states.png', 'error_V.png', 'coefficients.png']}


def doc_figures(name: str) -> list[str]:
    """The report figures of scenario ``name`` that the document shows."""
    for prefix, figs in (('spring', DOC_FIGURES['spring']),
                         ('ebf_sinusoid', DOC_FIGURES['ebf_sinusoid']),
                         ('ebf_transition', DOC_FIGURES['ebf_transition'])):
        if name.startswith(prefix):
            return figs + (['error_q.png'] if name == 'ebf_transition_rows' else [])
    return ['states.png']


# ---------------------------------------------------------------------------- running
def scaled(scenario, duration_scale: float):
    """The scenario with its duration scaled (whole samples, at least one step)."""
    if duration_scale == 1.0:
        return scenario
    steps = max(1, int(round(scenario.duration * duration_scale / scenario.dt)))
    return scenario.with_parameters(**{'simulation.duration': steps * scenario.dt})


def run_scenario_offline(name: str, out_dir: pathlib.Path, duration_scale: float = 1.0) -> Run:
    """Run one scenario with the sampled core; write results.npz and the report in out_dir."""
    from ebf_identifier.scenario_io import load_scenario
    from ebf_identifier.core.simulate import run_sampled
    from ebf_identifier import report
    from ebf_identifier.results import from_history
    from ebf_identifier.results import save_results
    t0 = time.monotonic()
    scenario = scaled(load_scenario(name), duration_scale)
    plant = scenario.make_plant()
    with np.errstate(all='ignore'):
        data = from_history(run_sampled(scenario), plant.x_ref, plant.u_ref)
    out_dir.mkdir(parents=True)
    results = save_results(out_dir / 'results.npz', data, scenario.to_yaml(), 'offline-sampled')
    report.write_report(results, out_dir / 'report')
    with np.errstate(all='ignore'):
        summary = report.summarise(data, scenario, plant)
    return Run(scenario=scenario, plant=plant, data=data, summary=summary,
               report_dir=out_dir / 'report', elapsed=time.monotonic() - t0)


def judge(runs: dict) -> list[dict]:
    """One row per experiment: its claims' outcomes and the verdict."""
    rows = []
    for name, run in runs.items():
        outcomes = []
        for claim in CLAIMS.get(name, []):
            missing = [n for n in claim.needs if n not in runs]
            if missing:
                outcomes.append((claim, Outcome(f'needs {", ".join(missing)}', None,
                                                'compared run missing')))
                continue
            with np.errstate(all='ignore'):
                outcomes.append((claim, claim.measure(run, runs)))
        held = [o.ok is True for _, o in outcomes]
        if outcomes and all(held):
            verdict = 'reproduced'
        elif any(held):
            verdict = 'partly'
        else:
            verdict = 'not reproduced'
        reasons = [o.reason or 'cannot be judged' for _, o in outcomes if o.ok is not True]
        rows.append({'name': name, 'run': run, 'outcomes': outcomes, 'verdict': verdict,
                     'reasons': list(dict.fromkeys(reasons))})
    return rows


def _git(*args) -> str | None:
    root = pathlib.Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(['git', *args], cwd=root, capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def write_doc(rows: list, doc: pathlib.Path, meta: dict) -> pathlib.Path:
    """Write the reproduction document and copy its figures to ``<doc folder>/figures``."""
    from ebf_identifier.report import captions
    doc = pathlib.Path(doc)
    figdir = doc.parent / 'figures'
    figdir.mkdir(parents=True, exist_ok=True)
    for old in figdir.glob('*.png'):
        if any(old.name.startswith(f'{r["name"]}-') for r in rows):
            old.unlink()
    counts = {v: sum(r['verdict'] == v for r in rows)
              for v in ('reproduced', 'partly', 'not reproduced')}
    L = ['# Reproduction of the thesis results', '',
         'Generated by `ebf_identifier reproduce`; do not edit by hand (the test '
         '`tests/unit/test_reproduce.py` checks that this file has the structure the command '
         'writes).', '',
         '## How this was made', '',
         f'- command: `{meta["command"]}`',
         f'- date: {meta["date"]}',
         f'- git commit: {meta["commit"]}',
         f'- duration scale: {meta["duration_scale"]:g} (1 = the thesis\'s durations)',
         f'- runtime: {meta["runtime"]:.1f} s for {len(rows)} scenarios (simulation, reports, '
         f'figures)',
         f'- reports: `{meta["out"]}/<scenario>/report/summary.md` (not committed)',
         '- every scenario of `config/` was run with the **offline sampled core** '
         '(`ebf_identifier.core.simulate.run_sampled`): the plant is stepped one sample at a '
         'time and the sampled identifier sees only those samples, which is what the node '
         'graph (plant_simulator -> identifier) computes, bit for bit; the integration tests '
         'of the graph check that equality. It is not the thesis\'s joint integration of plant '
         'and identifier (`run_joint`).',
         f'- the thesis\'s results are quoted from `{THESIS_TABLES}` (reported_results) and the '
         f'thesis text, an OCR copy (`{THESIS_TEXT}`: sections III.D, IV.B, IV.C and the '
         'figure list); where the OCR is ambiguous, so is the quote.',
         f'- verdicts: {counts["reproduced"]} reproduced, {counts["partly"]} partly, '
         f'{counts["not reproduced"]} not reproduced.', '',
         '## Criteria', '',
         'Every verdict is computed from the numbers by the rules below (in '
         '`ebf_identifier/reproduce.py`); nothing was tuned to match the thesis. An experiment '
         'is *reproduced* when all its claims hold, *not reproduced* when none does, *partly* '
         'otherwise.', '',
         '- *diverged*: the first sample where an identifier error is not finite or exceeds '
         f'{DIVERGED:g} times the linear model\'s largest error in that state; a diverged run '
         'fails '
         'every claim about its errors (numbers before the divergence are given for '
         'information).',
         '- *peak error*: 100 max|e_i| / max|x_i| (%), the normalised error at the end of the '
         'run.',
         '- *typical percent error*: the median of |eq. 49| = |100 e_i / x_i| over the samples '
         'where |x_i| >= 10 % of max|x_i| (eq. 49 is undefined at zero crossings).',
         '- *rms ratio*: rms error of the linear model / rms error of the identifier '
         '(`metrics.error_summary`).',
         '- *of the order of X*: within half a decade of X (a factor sqrt(10) = 3.16).',
         f'- *follows*: for t >= {FOLLOW_AFTER:g} s the element stays within '
         f'{100 * FOLLOW_TOLERANCE:g} % of its reference\'s range of variation over the run '
         '(spring: the exact secant coefficient a21 = -(1 + x1^2), a22 = -5 (1 + eps1 x1^2), '
         'b21 = 1 + eps2 x2^2 along the trajectory, on every 10th sample); "within it from t" '
         'is the time after which it stays within that tolerance.', '',
         '## Results', '',
         '| Experiment | Thesis reports | Criterion | Measured | Verdict |',
         '|---|---|---|---|---|']
    for r in rows:
        thesis = '<br>'.join(f'({k}) {_cell(c.thesis)}' for k, (c, _) in
                             enumerate(r['outcomes'], 1)) or '-'
        crit = '<br>'.join(f'({k}) {_cell(c.criterion)}' for k, (c, _) in
                           enumerate(r['outcomes'], 1)) or '-'
        meas = '<br>'.join(f'({k}) {_cell(o.measured)} '
                           f'[{"holds" if o.ok else "fails" if o.ok is False else "n/a"}]'
                           for k, (_, o) in enumerate(r['outcomes'], 1)) or '-'
        verdict = f'**{r["verdict"]}**'
        if r['reasons']:
            verdict += ': ' + _cell('; '.join(r['reasons']))
        L.append(f'| [{r["name"]}](#{r["name"].lower()}) | {thesis} | {crit} | {meas} '
                 f'| {verdict} |')
    L += ['', '## Experiments', '']
    for r in rows:
        run = r['run']
        sc = run.scenario
        L += [f'### {r["name"]}', '',
              f'{sc.description} (thesis: {sc.thesis}). Varying elements: '
              f'{", ".join(sc.identifier.varying())}. Verdict: **{r["verdict"]}**.', '',
              '| state | max id | rms id | max linear | rms linear | rms ratio |',
              '|---|---|---|---|---|---|']
        for e in run.summary['errors']:
            L.append(f'| {e["state"]} ({e["unit"]}) | {_g(e["max_id"])} | {_g(e["rms_id"])} '
                     f'| {_g(e["max_linear"])} | {_g(e["rms_linear"])} '
                     f'| {_g(e["ratio_rms"])} |')
        L += ['', '| element | initial | final | reference final | mean | reference mean |',
              '|---|---|---|---|---|---|']
        for c in run.summary['coefficients']:
            L.append(f'| {c["element"]} | {_g(c["initial"], ".5g")} | {_g(c["final"], ".5g")} '
                     f'| {_g(c["reference_final"], ".5g")} | {_g(c["mean"], ".5g")} '
                     f'| {_g(c["reference_mean"], ".5g")} |')
        L.append('')
        caps = captions(run.plant, sc)
        for fig in doc_figures(r['name']):
            src = run.report_dir / fig
            dst = figdir / f'{r["name"]}-{fig}'
            shutil.copyfile(src, dst)
            L += [f'![{r["name"]} {fig}](figures/{dst.name})', '', f'*{caps[fig]}*', '']
    doc.write_text('\n'.join(L).rstrip('\n') + '\n')
    return doc


def reproduce(out, doc, duration_scale: float = 1.0, names=None, echo=print) -> pathlib.Path:
    """Run every scenario (or ``names``), judge, write ``doc``; return its path.

    :param out: folder under which a new ``<date>-<time>`` folder holds the runs.
    :param doc: path of the Markdown document (overwritten: it is generated).
    :param duration_scale: factor on every scenario's duration (tests use 0.1).
    """
    from ebf_identifier.scenario_io import list_scenarios
    if not (math.isfinite(duration_scale) and 0.0 < duration_scale <= 1.0):
        raise UserError(f'--duration-scale: expected 0 < F <= 1, got {duration_scale}')
    doc = pathlib.Path(doc)
    if doc.suffix != '.md':
        raise UserError(f'{doc}: the document must be a .md file')
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    base = pathlib.Path(out) / stamp
    k = 1
    while base.exists():
        k += 1
        base = pathlib.Path(out) / f'{stamp}-{k}'
    t0 = time.monotonic()
    runs = {}
    for name in names or list_scenarios():
        run = run_scenario_offline(name, base / name, duration_scale)
        runs[name] = run
        echo(f'  {name}: {len(run.data["t"])} samples, {run.elapsed:.1f} s')
    rows = judge(runs)
    commit = _git('rev-parse', 'HEAD') or 'unknown'
    if _git('status', '--porcelain'):
        commit += ' (the working tree had uncommitted changes)'
    scale = '' if duration_scale == 1.0 else f' --duration-scale {duration_scale:g}'
    meta = {'command': f'python -m ebf_identifier reproduce --out {out} --doc {doc}{scale}',
            'date': datetime.datetime.now().astimezone().isoformat(timespec='seconds'),
            'commit': commit, 'duration_scale': duration_scale,
            'runtime': time.monotonic() - t0, 'out': os.fspath(base)}
    path = write_doc(rows, doc, meta)
    for r in rows:
        echo(f'{r["name"]:40s} {r["verdict"]}')
    return path
