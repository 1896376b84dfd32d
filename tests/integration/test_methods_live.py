"""A live identifier node with ``identifier.method: rls`` computes what the offline core
computes on the same samples, bit for bit (the one code path of the estimators)."""

import numpy as np
import pytest

from ebf_identifier.ros.conversions import estimate_from_msg
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.graph.harness import scenario_copy
from tests.integration.test_faults import Listener
from tests.integration.test_nodes import start_pair

pytestmark = pytest.mark.integration


def test_a_live_rls_identifier_equals_the_offline_core_bit_for_bit(procs, graph, tmp_path):
    path = scenario_copy(tmp_path, 'spring_stiffness_G0_zero_step', **{
        'simulation.duration': 2.0, 'identifier.method': 'rls',
        'identifier.rls.forgetting': 0.98})
    listen = Listener(graph)
    sim, _ = start_pair(procs, path, path, listen=listen)
    assert graph.spin_until(lambda: listen.last_index() >= 100, 120.0), \
        procs.log('identifier')
    assert sim.wait(60) == 0, procs.log('plant_simulator')
    live = [estimate_from_msg(m) for m in listen.estimates]
    offline = run_sampled(load_scenario(path))
    assert [e.index for e in live] == offline.index.tolist() == list(range(101))
    assert {e.method for e in live} == {'rls'}
    for name in ('G', 'H', 'y', 'e', 'x_linear'):
        assert np.array_equal(np.array([getattr(e, name) for e in live]),
                              getattr(offline, name)), name
    # and the estimate did move: a test of something
    assert np.abs(offline.G[-1] - offline.G[0]).max() > 0.1
