"""The convergence study behind docs/reproduction.md, and what symmetry demands of the runs.

- ``ebf_transition_row1_two`` and ``ebf_transition_rows`` vary the same elements of row 1
  (g11, h12) with C and P diagonal: row 1 of the error equation, ``e1dot = c11 e1 + (g1 - a1)
  x + (h1 - b1) u``, and its update ``g1dot = -Gamma (*) P11 e1 x^T`` do not see the other
  rows, so their V errors are the same function of time. The integration must keep them the
  same to its tolerance (the audit found 1.03e-5 against 5.04e-6 with the old HPCG).
- The committed study (``config/claims/convergence.yaml``, ``tools/convergence_study.py``)
  justifies the default tolerance: at it, every number of every scenario is within 1 % of the
  converged Radau value, and the shipped transition files use it.
"""

import numpy as np
import pytest
import yaml

from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.studies.reproduce.convergence import CONVERGENCE_FILE
from ebf_identifier.studies.reproduce.convergence import deviations
from ebf_identifier.studies.reproduce.convergence import FLOOR
from ebf_identifier.studies.reproduce.convergence import WITHIN

pytestmark = pytest.mark.timeout(900)


def _default_tolerance() -> float:
    return next(p.default for p in PARAMETERS if p.name == 'identifier.integrator_tolerance')


def test_the_symmetric_pair_has_the_same_v_error_to_the_tolerance():
    runs = [run_joint(load_scenario(name).with_parameters(**{'simulation.duration': 30.0}))
            for name in ('ebf_transition_row1_two', 'ebf_transition_rows')]
    e_two, e_rows = (r.e[:, 0] for r in runs)
    t = runs[0].t_ns * 1e-9
    late = t >= 5.0
    rms = [float(np.sqrt(np.mean(e[late] ** 2))) for e in (e_two, e_rows)]
    assert abs(rms[0] - rms[1]) <= WITHIN * max(rms), rms
    assert np.abs(e_two - e_rows).max() <= WITHIN * np.abs(e_rows).max()
    # the other rows differ (rows varies g22, g32, h22, h33 too): the pair is not trivial
    assert np.abs(runs[0].e[:, 2] - runs[1].e[:, 2]).max() > 10 * np.abs(runs[1].e[:, 2]).max()


def _study() -> dict:
    path = config_dir() / CONVERGENCE_FILE
    assert path.is_file(), f'{CONVERGENCE_FILE}: run tools/convergence_study.py'
    return yaml.safe_load(path.read_text())


def test_the_study_covers_every_scenario_and_radau_is_converged():
    study = _study()
    assert set(study['converged']) == set(list_scenarios())
    assert study['made']['radau_rtol'] == 1e-10
    check = study['made']['radau_check']
    assert check['rtol'] == 1e-9 and check['relative'] < 1e-3 * WITHIN


def test_the_default_tolerance_is_the_studys_choice():
    """Every number of every scenario within 1 % of Radau's at the default tolerance (the
    fixed-step scenarios do not depend on it), and the transition files use it."""
    study = _study()
    tol = _default_tolerance()
    assert tol in study['made']['tolerances']
    for name, sw in study['sweep'].items():
        devs = sw['deviation']
        got = devs[f'{tol:g}'] if sw['integrator'] == 'hpcg' else next(iter(devs.values()))
        assert got['relative'] <= WITHIN, (name, got)
        if sw['integrator'] == 'hpcg':
            sc = load_scenario(name)
            assert sc.identifier.integrator_tolerance == tol, name
    # and it is the largest such tolerance of the sweep: a looser one fails somewhere
    looser = [t for t in study['made']['tolerances'] if t > tol]
    for t in looser:
        assert any(sw['deviation'][f'{t:g}']['relative'] > WITHIN
                   for sw in study['sweep'].values() if sw['integrator'] == 'hpcg'), t


def test_deviations_leave_out_rounding_and_compare_the_rest():
    conv = {'a': 2.0, 'b': 1e-15, 'c': float('nan'), 'd': -4.0}
    got = deviations({'a': 2.02, 'b': 5e-15, 'c': 1.0, 'd': -4.4, 'e': 9.0}, conv)
    assert set(got) == {'a', 'd'} and FLOOR >= 1e-12
    assert got['a'] == pytest.approx(0.01) and got['d'] == pytest.approx(0.1)
