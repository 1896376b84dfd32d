"""The claims table of ``reproduce`` and its measures, without running a scenario.

The table (``config/claims/thesis.yaml``) must name every shipped scenario once and only
measures that exist, with arguments they take; a broken table fails in one line naming the
value. The measures are pure functions of a run's numbers: checked here on hand-made runs
whose answer is known.
"""

from types import SimpleNamespace

import re

import numpy as np
import pytest

from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.core.errors import UserError
from ebf_identifier.studies.reproduce import claims_table
from ebf_identifier.studies.reproduce import judge
from ebf_identifier.studies.reproduce import load_claims
from ebf_identifier.studies.reproduce.claims import Claim
from ebf_identifier.studies.reproduce.measures import about
from ebf_identifier.studies.reproduce.measures import MEASURES
from ebf_identifier.studies.reproduce.measures import Run
from ebf_identifier.studies.reproduce.measures import divergence_time
from ebf_identifier.studies.reproduce.claims import load_extras
from ebf_identifier.studies.reproduce.measures import rms_after
from ebf_identifier.studies.reproduce.runner import EXTRA
from ebf_identifier.studies.reproduce.runner import extras_table
from ebf_identifier.studies.reproduce.runner import verdict


def test_every_scenario_has_one_entry_and_no_entry_is_unknown():
    table, extras = claims_table(), extras_table()
    assert set(table) | set(extras) == set(list_scenarios())
    assert not set(table) & set(extras)
    assert all(table[name] for name in table), 'a scenario without claims'


def test_the_g0_zero_ramps_are_extras_with_no_claim():
    extras = extras_table()
    assert {'spring_stiffness_G0_zero_ramp', 'spring_stiffness_damping_G0_zero_ramp'} <= set(
        extras)
    rows = judge({'spring_stiffness_G0_zero_ramp': _run('spring_stiffness_G0_zero_ramp')},
                 claims_table(), extras)
    (row,) = rows
    assert row['outcomes'] == [] and row['verdict'] == EXTRA
    assert 'step input only' in row['extra']


def test_an_extra_with_claims_is_refused(tmp_path):
    path = tmp_path / 'claims.yaml'
    path.write_text('extras: {spring_stiffness_step: why}\nscenarios:\n  spring_stiffness_step:\n'
                    + GOOD % '{limit: 0.15}')
    with pytest.raises(UserError, match='spring_stiffness_step is an extra and has claims'):
        load_extras(path)


def _long_run(name='a', rel_error=0.0, startup_error=0.0, scale=1.0):
    """20 s of x = sin t (two states) with e = rel_error x everywhere (times scale), and
    startup_error added for t < 5 s."""
    t = np.arange(0.0, 20.0, 0.01)
    x = np.stack([np.sin(t), 0.5 * np.cos(t)], axis=1)
    e = scale * rel_error * x + np.where(t[:, None] < 5.0, startup_error, 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        pe = 100 * e / x            # eq. 49, undefined at the zero crossings
    data = {'t': t, 'x': x, 'e': e, 'e_linear': 0.1 * x,
            'percent_error': pe, 'percent_error_linear': np.full_like(x, 10.0)}
    plant = SimpleNamespace(state_names=['V', 'gamma'], n=2)
    return Run(scenario=SimpleNamespace(name=name), plant=plant, data=data, summary={})


@pytest.mark.parametrize('rel,ok', [(0.01, False), (0.001, True)], ids=['1%', '0.1%'])
def test_the_fig4_claim_is_in_percent_and_fails_with_1_percent_errors(rel, ok):
    fig4 = claims_table()['spring_stiffness_step'][0]
    assert fig4.measure == 'peak_percent_below' and '%' in fig4.criterion
    out = fig4.apply(_long_run(rel_error=rel), {})
    assert out.ok is ok, out.measured


def test_comparisons_of_errors_ignore_the_start_up_transient():
    """The same window (t >= 5 s) for every error comparison: a start-up error changes
    nothing, an error after it does."""
    clean = _long_run('b', rel_error=1e-3)
    startup = _long_run('a', rel_error=1e-3, startup_error=10.0)
    ratio = MEASURES['ratio_at_least']
    assert ratio(startup, state='V', limit=99.0).ok is True       # 0.1 / 1e-3 = 100
    assert ratio(_long_run(rel_error=2e-3), state='V', limit=99.0).ok is False
    assert rms_after(startup, 0) == pytest.approx(rms_after(clean, 0))


def test_compared_scenarios_exist_and_every_claim_cites_the_thesis():
    scenarios = set(list_scenarios())
    for name, claims in claims_table().items():
        for claim in claims:
            assert set(claim.needs) <= scenarios, (name, claim.needs)
            assert claim.where.startswith('sec. '), (name, claim.where)
            assert claim.measure in MEASURES


def _table(tmp_path, claim: str):
    path = tmp_path / 'claims.yaml'
    path.write_text('scenarios:\n  spring_stiffness_step:\n' + claim)
    return path


GOOD = ('    - {thesis: t, where: sec. III.D, rule: bound, criterion: c, '
        'measure: max_error_below, args: %s}\n')


def test_a_good_table_loads(tmp_path):
    claims = load_claims(_table(tmp_path, GOOD % '{limit: 0.15}'))
    (claim,) = claims['spring_stiffness_step']
    assert claim.quote == 't (sec. III.D)' and claim.args == {'limit': 0.15}


@pytest.mark.parametrize('claim,match', [
    (GOOD.replace('max_error_below', 'max_eror_below') % '{limit: 0.15}',
     "unknown measure 'max_eror_below'"),
    (GOOD % '{limt: 0.15}', 'do not fit measure max_error_below'),
    (GOOD % '{}', 'do not fit measure max_error_below'),
    (GOOD.replace('where: sec. III.D, ', '') % '{limit: 0.15}', 'a claim has the keys'),
    (GOOD.replace('thesis: t', 'thesis: 3') % '{limit: 0.15}', 'thesis must be a non-empty'),
    ('    - {thesis: t, where: w, rule: same, criterion: c, measure: mixed_errors, '
     'args: {compare: [1]}}\n', 'compare of mixed_errors must name scenarios'),
    (GOOD.replace('rule: bound', 'rule: roughly') % '{limit: 0.15}', "unknown rule 'roughly'"),
], ids=['unknown-measure', 'unknown-argument', 'missing-argument', 'missing-key',
        'not-a-string', 'compare-not-a-name', 'unknown-rule'])
def test_a_broken_table_fails_in_one_line_naming_the_value(tmp_path, claim, match):
    path = _table(tmp_path, claim)
    with pytest.raises(UserError, match=match) as info:
        load_claims(path)
    assert str(path) in str(info.value) and 'spring_stiffness_step' in str(info.value)
    assert '\n' not in str(info.value)


def _run(name='a', max_id=(0.1, 0.2), final=None, e=None):
    """A hand-made run: two states x1, x2; summary rows as report.summarise writes them."""
    errors = [{'state': f'x{i + 1}', 'unit': '-', 'max_id': m, 'max_linear': 1.0,
               'rms_id': m / 2, 'ratio_rms': 2.0 / m} for i, m in enumerate(max_id)]
    coefficients = [{'element': k, 'final': v} for k, v in (final or {}).items()]
    t = np.arange(5) * 0.1
    e = np.zeros((5, 2)) if e is None else e
    data = {'t': t, 'e': e, 'e_linear': np.ones((5, 2))}
    return Run(scenario=SimpleNamespace(name=name), plant=SimpleNamespace(state_names=['x1',
               'x2']), data=data, summary={'errors': errors, 'coefficients': coefficients})


@pytest.mark.parametrize('limit,ok', [(0.15, False), (0.25, True)], ids=['fails', 'holds'])
def test_max_error_below(limit, ok):
    out = MEASURES['max_error_below'](_run(), limit=limit)
    assert out.ok is ok and out.measured == 'max|e_x1| = 0.1, max|e_x2| = 0.2'
    assert out.reason == ('' if ok else f'an error >= {limit:g}')


def test_divergence_is_the_first_bad_sample():
    e = np.zeros((5, 2))
    e[3, 1] = np.nan
    e[4, 0] = 5000.0
    assert divergence_time(_run(e=e)) == pytest.approx(0.3)
    assert divergence_time(_run()) is None


def test_a_compared_run_is_passed_by_name_and_a_missing_one_cannot_be_judged():
    base = _run('base', final={'g22': 1.0, 'h22': 2.0, 'g21': 1.0})
    other = _run('other', final={'g22': 1.05, 'h22': 2.0, 'g21': 3.0})
    claim = Claim('t', 'sec. IV.C', 'same', 'c', 'same_finals_exactly',
                  {'compare': 'base', 'elements': ['g22', 'h22'], 'within': 0.1})
    assert claim.needs == ('base',)
    out = claim.apply(other, {'base': base, 'other': other})
    assert out.ok is True and out.measured == 'within 10 % of the Table 1 start: g22, h22'
    missing = claim.apply(other, {'other': other})
    assert missing.ok is None and missing.reason == 'compared run missing'


@pytest.mark.parametrize('oks,want', [
    ([True, True], 'reproduced'), ([True, False], 'partly'), ([None, True], 'partly'),
    ([False, None], 'not reproduced'), ([], EXTRA)],
    ids=['all', 'some', 'some-unjudged', 'none', 'no-claims'])
def test_verdict(oks, want):
    assert verdict([SimpleNamespace(ok=ok) for ok in oks]) == want


def test_judge_gives_one_row_per_run_with_the_reasons_once():
    claim = Claim('t', 'sec. III.D', 'bound', 'c', 'max_error_below', {'limit': 0.15})
    rows = judge({'a': _run('a'), 'b': _run('b', max_id=(0.1, 0.1))},
                 {'a': [claim, claim], 'b': [claim]})
    assert [(r['name'], r['verdict']) for r in rows] == [('a', 'not reproduced'),
                                                         ('b', 'reproduced')]
    assert rows[0]['reasons'] == ['an error >= 0.15']


@pytest.mark.parametrize('measured,x,ok', [(0.000367, 0.01, True), (0.01, 0.01, True),
                                           (0.0316, 0.01, True), (0.0317, 0.01, False),
                                           (20.4, 3.0, False), (0.0336, 3.0, True)])
def test_about_x_is_at_most_x_or_within_half_a_decade_above(measured, x, ok):
    """One rule: the identifier's 0.000367 % is "about 0.01 % or less"; the rows' 0.0336 %
    is about 2-3 % (smaller errors than the thesis's hold); a 20.4 % peak is not about 3 %."""
    assert about(measured, x) is ok


def test_every_claim_names_one_of_the_rules_and_about_claims_use_the_about_rule():
    from ebf_identifier.studies.reproduce.claims import RULES
    from ebf_identifier.studies.reproduce.runner import claims_table
    for name, claims in claims_table().items():
        for c in claims:
            assert c.rule in RULES, (name, c.rule)
            if re.search(r'(about|of the order of) [0-9.e-]+ ?%', c.thesis):
                assert c.rule == 'about', (name, c.thesis)
