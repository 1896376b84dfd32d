"""The noise experiment (ebf_identifier.studies.robustness): its settings rule gives a valid scenario
for every law, its document holds every run's row and figure, and its spring case drifts
for the reason the document gives (a regressor without excitation and noise in it)."""

import numpy as np
import pytest

from ebf_identifier.studies import robustness as R
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.io.scenario_file import load_scenario


@pytest.mark.parametrize('law', R.LAWS)
def test_the_settings_rule_gives_a_valid_scenario(law):
    base = load_scenario('ebf_sinusoid')
    x_sigma = np.array(load_scenario('noisy/ebf_sinusoid_noisy').parameters['sensors.x_sigma'])
    sc = base.with_parameters(**R.law_settings(law, base, x_sigma, 1.0))
    assert (sc.identifier.robust_law is None) == (law == 'plain')


@pytest.mark.parametrize('case', R.CASES, ids=[c.name for c in R.CASES])
def test_each_case_is_a_valid_scenario(case):
    sc = load_scenario(case.name).with_parameters(**case.changes)
    assert sc.identifier.varying()


def test_a_short_experiment_writes_its_table_and_figures(tmp_path):
    case = R.run_case(R.CASES[1], 1.0, levels=(0.0, 1.0), laws=('plain', 'projection'),
                      progress=lambda s: None)
    # every law without noise too (its bias on exact samples)
    assert set(case['results']) == {('plain', 0.0), ('plain', 1.0), ('projection', 0.0),
                                    ('projection', 1.0)}
    noisy = case['results'][('plain', 1.0)]
    assert noisy['rms_e'] > case['results'][('plain', 0.0)]['rms_e']
    check = {'level': 1.0, 'results': {(law, integ): {'rms_e': 1.0, 'max_g22': 2.0,
                                                      'restarts': 0, 'divergences': 0}
                                       for law in R.HAMMING_LAWS
                                       for integ in R.HAMMING_INTEGRATORS}}
    doc = R.write_document([case], tmp_path / 'docs' / 'robustness.md', tmp_path / 'run',
                           'ebf_identifier robustness --duration 1', 1.0, checks=[check])
    text = doc.read_text()
    assert '| projection | x1 |' in text and '| plain | x0 |' in text
    assert '| plain | hamming | x1 |' in text
    name = R.CASES[1].name
    for fig in (f'robustness_{name}_plain.png', f'robustness_{name}_drift.png'):
        png = tmp_path / 'docs' / 'figures' / fig
        assert f'(figures/{fig})' in text and 0 < png.stat().st_size < 200_000


def test_the_spring_case_drifts_where_its_regressor_is_unexcited():
    # 100 s of the document's spring case at level 1: after the step has settled (a few s),
    # x2 = 0 and g22 is pushed by the noise of x2 (mean gamma P s^2) with nothing pulling it
    # back: its distance from the noise-free run grows linearly (the second 50 s add about
    # as much as the first), while g21, whose regressor x1 stays excited, stays near its
    # noise-free value; without noise g22 does not move
    case = R.CASES[1]
    sc = load_scenario(case.name).with_parameters(**{
        'simulation.duration': 100.0, 'identifier.monitor.enabled': False, **case.changes})
    sensors = load_scenario(case.noisy).parameters
    noisy_sc = sc.with_parameters(**{k: sensors[k] for k in ('sensors.x_sigma',
                                                             'sensors.u_sigma',
                                                             'sensors.seed')})
    clean, noisy = run_sampled(sc), run_sampled(noisy_sc)
    away = np.abs(noisy.G[:, 1] - clean.G[:, 1])          # row 2: g21, g22
    mid, end = np.searchsorted(clean.t, 50.0), len(clean.t) - 1
    gamma, _ = sc.identifier.gains(np.zeros(2), np.zeros(1))
    push = gamma[1, 1] * sc.identifier.P[1, 1] * sensors['sensors.x_sigma'][1] ** 2
    assert away[end, 1] > 0.1 * push * 100.0              # a real part of the push, 1/s
    assert away[end, 1] > 1.6 * away[mid, 1]              # still growing, not settling
    assert away[end, 0] < 0.2 * away[end, 1]
    assert np.abs(clean.G[mid:, 1, 1] - clean.G[end, 1, 1]).max() < 1e-3


def test_without_noise_sigma_is_biased_and_projection_is_not():
    """Exact samples of the damping step: sigma-modification pulls g22 towards its initial
    value (-5) away from a22 = -5 (1 + 0.2 x1^2), a bias the thesis law does not have; the
    projection's box contains the path and changes nothing."""
    case = R.run_case(R.CASES[1], 50.0, levels=(0.0,), laws=('plain', 'sigma', 'projection'),
                      progress=lambda s: None)
    res = case['results']
    assert res[('sigma', 0.0)]['final_error'] > res[('plain', 0.0)]['final_error']
    g22 = list(case['names']).index('g22')
    pull = [abs(res[(law, 0.0)]['theta'][-1, g22] - (-5.0)) for law in ('sigma', 'plain')]
    assert pull[0] < pull[1]                     # sigma ends nearer its target theta0 = -5
    assert res[('projection', 0.0)]['final_error'] == res[('plain', 0.0)]['final_error']
