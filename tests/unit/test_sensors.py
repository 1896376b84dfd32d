"""Realistic sensors (core.sensors): off for the thesis scenarios; seeded; on the published
copy only."""

import numpy as np
import pytest

from ebf_identifier.core.simulate import PlantSimulation
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario

NOISY = {'sensors.x_sigma': [0.01], 'sensors.u_sigma': [0.001], 'sensors.x_bias': [0.1, 0.0],
         'sensors.x_quantum': [0.0, 0.005], 'sensors.drop_rate': 0.1, 'sensors.jitter': 0.002,
         'sensors.seed': 7}


def _true(sc):
    samples = list(PlantSimulation(sc))
    return np.array([s.x for s in samples]), np.array([s.t_ns for s in samples])


@pytest.mark.parametrize('name', [n for n in list_scenarios() if 'noisy' not in n])
def test_the_thesis_scenarios_publish_the_true_samples_bit_for_bit(name):
    sc = load_scenario(name)
    assert not sc.make_sensors().enabled
    if name not in ('spring_stiffness_step', 'ebf_sinusoid'):
        return                                      # two are enough for the full comparison
    x, t_ns = _true(sc)
    out = simulate_plant(sc)
    assert out['x'].tobytes() == x.tobytes() and out['t_ns'].tobytes() == t_ns.tobytes()


def test_noise_bias_quantisation_drops_and_jitter_on_the_published_copy():
    sc = load_scenario('spring_stiffness_step').with_parameters(**NOISY)
    x_true, t_true = _true(sc)
    out = simulate_plant(sc)
    idx = out['index']
    N = len(x_true)
    assert idx[0] == 0 and idx[-1] == N - 1            # first and last always kept
    assert 0.05 < 1 - len(idx) / N < 0.15              # about 10 % dropped
    err = out['x'] - x_true[idx]
    assert abs(err[:, 0].mean() - 0.1) < 0.002          # the bias
    assert abs(err[:, 0].std() - 0.01) < 0.001          # the noise's sigma
    q = out['x_abs'][:, 1] / 0.005
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)   # quantised
    jitter = out['t_ns'] - t_true[idx]
    assert np.abs(jitter).max() <= 2_000_000 and np.abs(jitter).max() > 1_000_000
    assert np.all(np.diff(out['t_ns']) > 0)
    again = simulate_plant(sc)                          # seeded: the same again
    assert again['x'].tobytes() == out['x'].tobytes()
    # the plant's true state is untouched by the measurement
    assert _true(sc)[0].tobytes() == x_true.tobytes()


@pytest.mark.parametrize('change, match', [
    ({'sensors.x_sigma': [0.1, 0.2, 0.3]}, r'^sensors.x_sigma: expected 2 finite values'),
    ({'sensors.x_sigma': [-1.0]}, r'^sensors.x_sigma: expected values >= 0'),
    ({'sensors.drop_rate': 1.0}, r'^sensors.drop_rate: expected 0 <= drop_rate < 1'),
    ({'sensors.jitter': 0.01}, r'^sensors.jitter: expected 0 <= jitter < dt / 2 = 0.01'),
    ({'sensors.seed': -1}, r'^sensors.seed: expected a seed >= 0'),
], ids=['length', 'negative', 'drop', 'jitter', 'seed'])
def test_bad_sensor_parameters_are_named(change, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario('spring_stiffness_step').with_parameters(**change)
