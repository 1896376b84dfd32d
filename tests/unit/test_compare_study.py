"""The comparison's rules (issue 27): the Kalman filter's memory set row by row, the memory
each row really had, the integration census of a jittered scenario, the sweep's variants."""

import numpy as np
import pytest

from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.estimators.rules import KalmanRow
from ebf_identifier.core.estimators.rules import MethodSettings
from ebf_identifier.core.estimators.rules import RLSRow
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.studies.compare import integration_census
from ebf_identifier.studies.compare import settings_for
from ebf_identifier.studies.compare import SWEEP


def _feed(row, phi_scale, steps=4000, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        phi = phi_scale * rng.standard_normal(1)
        row.update(phi, float(phi[0]) * 2.0 + 1e-3 * rng.standard_normal())
    return 1.0 / np.median(row.taken[steps // 2:])


@pytest.mark.parametrize('scale', [1e-3, 1.0, 30.0])
def test_kalman_memory_is_the_rules_whatever_the_regressors_scale(scale):
    """Q = (1 - lambda)^2 R / phi2 of the row's own regressor gives the memory 1/(1 - lambda)
    samples (to the spread of a median of phi^2 / E phi^2) at any excitation level; one
    phi2 for rows excited a thousand times differently would not."""
    lam, R = 0.99, 1e-6
    s = MethodSettings(method='kalman', measurement_noise=R,
                       process_noise=((1 - lam) ** 2 * R / scale ** 2,))
    memory = _feed(KalmanRow(np.zeros(1), s, 0), scale)
    assert 0.5 / (1 - lam) < memory < 3.0 / (1 - lam), memory
    rls = RLSRow(np.zeros(1), MethodSettings(method='rls', forgetting=lam))
    assert 0.5 / (1 - lam) < _feed(rls, scale) < 3.0 / (1 - lam)


def test_per_row_process_noise_is_validated_and_picked_by_row():
    s = MethodSettings(method='kalman', process_noise=(1e-8, 2e-8))
    assert KalmanRow(np.zeros(2), s, 1).Q[0, 0] == 2e-8
    with pytest.raises(ConfigError, match='process_noise'):
        MethodSettings(method='kalman', process_noise=(1e-8, -1.0))
    with pytest.raises(ConfigError, match='one value per row'):
        KalmanRow(np.zeros(1), s, 3)


def test_settings_give_each_row_its_own_q():
    sc = load_scenario('ebf_sinusoid').with_parameters(**{'simulation.duration': 10.0})
    samples = simulate_plant(sc)
    q = settings_for(sc, samples)['kalman']['identifier.kalman.process_noise']
    X = samples['x']
    # rows 1, 2, 3 estimate g11 (V), g22 (gamma), g32 (gamma): Q_i ~ 1 / mean x_j^2
    ratio = q[0] / q[1]
    want = np.mean(X[:, 1] ** 2) / np.mean(X[:, 0] ** 2)
    assert ratio == pytest.approx(want, rel=1e-9) and q[1] == q[2]
    assert set(SWEEP) == {'rls', 'kalman', 'gradient'}


def test_a_jittered_scenario_takes_no_hamming_step_and_the_census_says_so():
    """1 ms of jitter: no interval equals the last, every step is an RK4 start-up step.
    The noisy EBF/STOL scenario therefore says rk4; with Hamming the census shows why."""
    noisy = load_scenario('config/noisy/ebf_sinusoid_noisy.yaml')
    assert noisy.identifier.integrator == 'rk4'
    sc = noisy.with_parameters(**{'simulation.duration': 2.0,
                                  'identifier.integrator': 'hamming'})
    c = integration_census(sc, simulate_plant(sc))
    assert c['hamming_steps'] == 0 and c['restarts'] == c['intervals'] - 1
    clean = load_scenario('ebf_sinusoid').with_parameters(
        **{'simulation.duration': 2.0, 'identifier.integrator': 'hamming'})
    c = integration_census(clean, simulate_plant(clean))
    assert c['restarts'] == 0 and c['hamming_steps'] == c['intervals'] - 3
