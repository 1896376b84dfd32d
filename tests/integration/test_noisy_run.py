"""A noisy thesis variant end to end on a real graph: the plant simulator publishes measured
samples (config/noisy), seeded, exactly what the offline core computes."""

import numpy as np
import pytest

from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario
from tests.integration.helpers import recorded_run
from tests.integration.helpers import REPO

pytestmark = pytest.mark.integration

NOISY = REPO / 'config' / 'noisy' / 'spring_stiffness_step_noisy.yaml'


def test_the_graph_publishes_the_seeded_measurement_and_identifies_through_it(tmp_path,
                                                                               domain):
    run = recorded_run(tmp_path, domain, str(NOISY))
    recorded = history_from_bag(run.bag).history
    offline = simulate_plant(load_scenario(NOISY))
    clean = simulate_plant(load_scenario('spring_stiffness_step'))
    # the dropped samples are missing, the same ones as offline; the noise is the same draw
    np.testing.assert_array_equal(recorded.index, offline['index'])
    assert recorded.x.tobytes() == offline['x'].tobytes()
    assert len(recorded.index) < len(clean['index'])
    assert not np.array_equal(recorded.x, clean['x'][recorded.index])
    # every published sample was identified; g21 still ends near its true value, the
    # stiffness -(1 + x1^2) of eq. 36 at the final state
    assert recorded.samples_missed[-1] == len(clean['index']) - len(recorded.index)
    true_g21 = -(1.0 + clean['x_abs'][-1, 0] ** 2)
    assert abs(recorded.G[-1, 1, 0] - true_g21) < 0.1
