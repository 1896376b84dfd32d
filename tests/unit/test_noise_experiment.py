"""The noise experiment (ebf_identifier.robustness) on a short run: its settings rule gives a
valid scenario for every law, and the document it writes holds every run's row and figure."""

import numpy as np
import pytest

from ebf_identifier import robustness as R
from ebf_identifier.scenario_io import load_scenario


@pytest.mark.parametrize('law', R.LAWS)
def test_the_settings_rule_gives_a_valid_scenario(law):
    base = load_scenario('ebf_sinusoid')
    x_sigma = np.array(load_scenario('noisy/ebf_sinusoid_noisy').parameters['sensors.x_sigma'])
    sc = base.with_parameters(**R.law_settings(law, base, x_sigma, 1.0))
    assert (sc.identifier.robust_law is None) == (law == 'plain')


def test_a_short_experiment_writes_its_table_and_figures(tmp_path):
    case = R.run_case('spring_stiffness_step', 'noisy/spring_stiffness_step_noisy', 1.0,
                      levels=(0.0, 1.0), laws=('plain', 'projection'), progress=lambda s: None)
    assert set(case['results']) == {('plain', 0.0), ('plain', 1.0), ('projection', 1.0)}
    noisy = case['results'][('plain', 1.0)]
    assert noisy['rms_e'] > case['results'][('plain', 0.0)]['rms_e']
    doc = R.write_document([case], tmp_path / 'docs' / 'robustness.md', tmp_path / 'run',
                           'ebf_identifier robustness --duration 1', 1.0)
    text = doc.read_text()
    assert '| projection | x1 |' in text and '| plain | x0 |' in text
    for name in ('robustness_spring_stiffness_step_plain.png',
                 'robustness_spring_stiffness_step_drift.png'):
        png = tmp_path / 'docs' / 'figures' / name
        assert f'(figures/{name})' in text and 0 < png.stat().st_size < 200_000
