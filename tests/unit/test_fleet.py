"""A fleet's names and variations (ebf_identifier.graph.fleet, ebf_identifier.io.topics); no DDS."""

import numpy as np
import pytest

from ebf_identifier import cli
from ebf_identifier.io import topics
from ebf_identifier.core.errors import UserError
from ebf_identifier.graph.fleet import AMPLITUDE_STEP
from ebf_identifier.graph.fleet import member_namespace
from ebf_identifier.graph.fleet import member_scenario
from ebf_identifier.graph.fleet import run_fleet
from ebf_identifier.io.scenario_file import load_scenario


def test_member_topics_follow_the_namespace_and_diagnostics_stay_shared():
    assert member_namespace(2) == '/fleet/p2'
    assert topics.in_namespace(topics.SAMPLE, '/fleet/p2') == '/fleet/p2/ebf/plant/sample'
    assert topics.in_namespace(topics.ESTIMATE, '/fleet/p2/') == \
        '/fleet/p2/ebf/identifier/estimate'
    assert topics.in_namespace(topics.SAMPLE, '') == topics.SAMPLE
    assert topics.in_namespace(topics.SAMPLE, '/') == topics.SAMPLE
    assert topics.in_namespace(topics.DIAGNOSTICS, '/fleet/p2') == '/diagnostics'
    # what the nodes create: relative (the namespace applies), resolving in the root
    # namespace to the absolute names the bags and tests use
    for name in topics.NAMESPACED:
        assert topics.relative(name) == name[1:] and not topics.relative(name).startswith('/')
        assert topics.in_namespace(name, '/fleet/p1') == '/fleet/p1/' + topics.relative(name)
    assert topics.relative(topics.DIAGNOSTICS) == '/diagnostics'
    assert set(topics.RECORDED) - {topics.DIAGNOSTICS} <= set(topics.NAMESPACED)


def test_member_k_scales_the_amplitude_and_advances_the_seed():
    base = load_scenario('spring_stiffness_input_step')
    assert member_scenario(base, 1).parameters == base.parameters
    third = member_scenario(base, 3)
    factor = 1 + 2 * AMPLITUDE_STEP
    assert third.parameters['program.amplitude'] == [
        a * factor for a in base.parameters['program.amplitude']]
    assert third.parameters['sensors.seed'] == base.parameters['sensors.seed'] + 2
    changed = {k for k in base.parameters if third.parameters[k] != base.parameters[k]}
    assert changed == {'program.amplitude', 'sensors.seed'}


def test_a_transition_member_scales_its_targets_change_from_the_reference():
    base = load_scenario('ebf_transition_rows')
    u_ref = base.make_plant().u_ref
    second = member_scenario(base, 2)
    change = np.array(second.parameters['program.target']) - u_ref
    want = (np.array(base.parameters['program.target']) - u_ref) * (1 + AMPLITUDE_STEP)
    assert np.allclose(change, want, rtol=1e-12, atol=0)


@pytest.mark.parametrize('n', [0, -1, 65])
def test_a_fleet_size_out_of_range_is_refused_naming_it(tmp_path, n):
    with pytest.raises(UserError, match=f'--fleet: expected 1..64 members, got {n}'):
        run_fleet('spring_stiffness_step', n, out_root=tmp_path)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize('argv, named', [
    (['--fleet', '3', '--role', 'plant'], '--role plant'),
    (['--fleet', '3', '--foxglove'], '--foxglove'),
    (['--fleet', '0'], 'got 0'),
])
def test_run_fleet_refuses_what_a_fleet_does_not_take_in_one_line(capsys, monkeypatch,
                                                                  tmp_path, argv, named):
    monkeypatch.delenv('MAKELEVEL', raising=False)
    assert cli.main(['run', 'spring_stiffness_step', '--out', str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and named in err, err
