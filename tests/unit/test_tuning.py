"""The tuner and the sweep: CMA-ES finds a known optimum, a seed reproduces a search, the
batch evaluator runs the same path as ``offline``, and the commands write what they say."""

import math

import numpy as np
import pytest

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.commands.sweep import parse_grid
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.studies.tuning.batch import MemberResult
from ebf_identifier.studies.tuning.batch import evaluate_batch
from ebf_identifier.studies.tuning.batch import run_member
from ebf_identifier.studies.tuning.problem import load_source
from ebf_identifier.studies.tuning.problem import without_schedules
from ebf_identifier.studies.tuning.runners import InProcess
from ebf_identifier.studies.tuning.search import GainSpace
from ebf_identifier.studies.tuning.search import cma_search

SPRING = 'spring_stiffness_G0_zero_step'
SHORT = {'simulation.duration': 10.0}        # 501 samples: a member in a few tens of ms


@pytest.fixture(scope='module')
def short_source():
    return load_source(SPRING, changes=SHORT)


def _space(src, **kw):
    return GainSpace(elements=('g21', 'g22'), base=src.parameters, **kw)


def _quadratic(space, optimum: dict):
    """A synthetic batch evaluator: the squared log-distance of each member's gains (and c)
    from ``optimum``, so the optimum is known exactly."""
    n = space.n

    def evaluate(members):
        out = []
        for mem in members:
            gamma = np.array(mem['identifier.Gamma']).reshape(n, n)
            got = {'g21': gamma[1, 0], 'g22': gamma[1, 1]}
            if 'identifier.C' in mem:
                got['C'] = mem['identifier.C'][0]
            f = sum((math.log10(abs(got[k])) - math.log10(abs(v))) ** 2
                    for k, v in optimum.items())
            out.append(MemberResult(member=mem, objective=f))
        return out
    return evaluate


@pytest.mark.parametrize('tune_c', [False, True], ids=['gains', 'gains+C'])
def test_cma_search_finds_the_known_optimum(short_source, tune_c):
    optimum = {'g21': 37.0, 'g22': 850.0} | ({'C': -7.5} if tune_c else {})
    space = _space(short_source, tune_c=tune_c)
    result = cma_search(_quadratic(space, optimum), space, budget=400, seed=5)
    values, best = result.best
    for k, v in optimum.items():
        assert values[k] == pytest.approx(v, rel=0.02), (k, values)
    assert result.evaluations <= 400
    # searched on a log scale within the bounds: every member's gains inside them
    for _, v, _ in result.evaluated():
        assert all(1e-2 <= v[k] <= 1e4 for k in ('g21', 'g22'))
        if tune_c:
            assert 0.5 <= -v['C'] <= 200.0


def test_cma_search_of_one_gain(short_source):
    """One coordinate (cma refuses one dimension; the search pads a second, ignored)."""
    space = GainSpace(elements=('g21',), base=short_source.parameters)
    n = space.n

    def evaluate(members):
        return [MemberResult(member=m, objective=(math.log10(
            np.reshape(m['identifier.Gamma'], (n, n))[1, 0]) - 2.5) ** 2) for m in members]
    values, _ = cma_search(evaluate, space, budget=120, seed=2).best
    assert values == {'g21': pytest.approx(10 ** 2.5, rel=0.02)}


def test_the_batch_evaluator_runs_the_offline_path(short_source):
    """A member's history is the one ``offline`` computes for the same scenario."""
    problem = short_source.problem(1.0)
    member = {'identifier.Gamma': [0.0, 0.0, 300.0, 30.0]}
    history, positions, varying, divergences = run_member(problem, member)
    scenario = load_scenario(SPRING).with_parameters(**SHORT, **member)
    reference = run_sampled(scenario)
    np.testing.assert_array_equal(history.G, reference.G)
    np.testing.assert_array_equal(history.e, reference.e)
    assert list(positions) == list(range(len(reference.t_ns)))
    assert varying == ['g21', 'g22'] and divergences == 0


def test_better_gains_score_better_and_refused_gains_are_marked(short_source):
    """With G0 = 0, gains of 0.01 leave g21, g22 far from the Jacobian; 300 brings them
    near it: the truth objective says so. A member the core refuses is inf, with the reason."""
    problem = short_source.problem(1.0, objective='coef_jacobian')
    slow, fast, bad = evaluate_batch(problem, [
        {'identifier.Gamma': [0.0, 0.0, 0.01, 0.01]},
        {'identifier.Gamma': [0.0, 0.0, 300.0, 300.0]},
        {'identifier.C': [5.0, 0.0, 0.0, 5.0]}])
    assert fast.objective < 0.5 * slow.objective
    assert slow.scores['coef_jacobian'] > 50.0
    assert bad.objective == math.inf and 'identifier.C' in bad.error


# one member near the Jacobian, one slow, one that diverges (the guard restarts it), one the
# core refuses (C not negative definite), one with another C
ENSEMBLE_MEMBERS = [
    {'identifier.Gamma': [0.0, 0.0, 300.0, 30.0]},
    {'identifier.Gamma': [0.0, 0.0, 0.01, 0.01]},
    {'identifier.Gamma': [0.0, 0.0, 1e7, 1e7]},
    {'identifier.C': [5.0, 0.0, 0.0, 5.0]},
    {'identifier.Gamma': [0.0, 0.0, 100.0, 1000.0], 'identifier.C': [-50.0, 0.0, 0.0, -8.0]},
]


@pytest.fixture
def numpy_singles(monkeypatch):
    """The single estimators on the numpy path (the ensemble's bit-for-bit reference)."""
    monkeypatch.setenv('EBF_COMPILED', '0')


def _spy(monkeypatch, name):
    """Count the calls of ``batch.<name>`` (still calling it)."""
    from ebf_identifier.studies.tuning import batch
    calls = []
    real = getattr(batch, name)

    def spy(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)
    monkeypatch.setattr(batch, name, spy)
    return calls


@pytest.mark.parametrize('objective', ['free_run', 'coef_jacobian'])
def test_a_batch_as_one_ensemble_scores_as_single_identifiers(short_source, numpy_singles,
                                                             monkeypatch, objective):
    """The members of a batch run as one ensemble; every objective and score is the one of
    the member's single identifier, exactly, the diverging and the refused member included."""
    problem = short_source.problem(0.6, objective=objective)
    single = evaluate_batch(problem, ENSEMBLE_MEMBERS, metrics='all', engine='single')
    members_run = _spy(monkeypatch, 'run_member')
    ensembles = _spy(monkeypatch, 'run_ensemble')
    together = evaluate_batch(problem, ENSEMBLE_MEMBERS, metrics='all')
    assert len(ensembles) == 1 and len(ensembles[0][1]) == 4 and not members_run
    assert together == single
    assert single[2].scores['divergences'] > 0 and single[0].scores['divergences'] == 0
    assert single[3].objective == math.inf and 'identifier.C' in single[3].error
    assert single[0].objective < single[1].objective


@pytest.mark.parametrize('change', [{'identifier.integrator': 'hpcg'},
                                    {'identifier.monitor.freeze_unexcited': True}],
                         ids=['hpcg', 'freeze_unexcited'])
def test_what_the_ensemble_refuses_runs_as_single_identifiers(short_source, numpy_singles,
                                                              monkeypatch, change):
    """An integrator with its own sub-steps per member, or a member whose monitor freezes
    elements: the batch falls back to single identifiers, with their results."""
    members = [m | change for m in ENSEMBLE_MEMBERS[:2]]
    problem = short_source.problem(0.6)
    single = evaluate_batch(problem, members, engine='single')
    members_run = _spy(monkeypatch, 'run_member')
    assert evaluate_batch(problem, members) == single
    assert len(members_run) == 2
    assert all(math.isfinite(r.objective) for r in single)


def test_members_that_share_no_sample_rule_run_as_single_identifiers(short_source,
                                                                   numpy_singles):
    """Members with different integrators (RK4 and Hamming): not one ensemble, still
    evaluated, each as its single identifier."""
    members = [ENSEMBLE_MEMBERS[0], ENSEMBLE_MEMBERS[0] | {'identifier.integrator': 'hamming'}]
    problem = short_source.problem(0.6)
    together = evaluate_batch(problem, members)
    assert together == evaluate_batch(problem, members, engine='single')
    assert together[0].objective != together[1].objective


def test_discrete_estimators_join_the_batch_ensemble(short_source, numpy_singles,
                                                     monkeypatch):
    """Members of other methods (RLS, Kalman) in the same batch as Lyapunov members: one
    ensemble, each member's results those of its single estimator."""
    members = [ENSEMBLE_MEMBERS[0], {'identifier.method': 'rls'},
               {'identifier.method': 'kalman'}, ENSEMBLE_MEMBERS[2]]
    problem = short_source.problem(0.6)
    single = evaluate_batch(problem, members, engine='single')
    members_run = _spy(monkeypatch, 'run_member')
    together = evaluate_batch(problem, members)
    assert together == single and not members_run
    assert len({r.objective for r in together}) == 4


def test_a_large_batch_runs_as_several_ensembles_with_the_same_results(short_source,
                                                                      numpy_singles,
                                                                      monkeypatch):
    from ebf_identifier.studies.tuning import batch
    problem = short_source.problem(0.6)
    whole = evaluate_batch(problem, ENSEMBLE_MEMBERS)
    per_member = (problem.stop - problem.start) * 8 * 2 * (1 + 2 + 1)
    monkeypatch.setattr(batch, 'ENSEMBLE_BYTES', 2 * per_member)
    ensembles = _spy(monkeypatch, 'run_ensemble')
    assert evaluate_batch(problem, ENSEMBLE_MEMBERS) == whole
    assert [len(args[1]) for args in ensembles] == [2, 2]


def test_an_unknown_engine_is_refused(short_source):
    with pytest.raises(ValueError, match=r"engine: expected one of \['ensemble', 'single'\], "
                                         r"got 'gpu'"):
        evaluate_batch(short_source.problem(0.6), ENSEMBLE_MEMBERS[:1], engine='gpu')


def test_a_seed_reproduces_the_search_and_another_seed_does_not(short_source):
    space = _space(short_source)
    problem = short_source.problem(0.5)
    runner = InProcess()

    def search(seed):
        r = cma_search(lambda ms: runner.map([problem], [ms])[0], space, budget=12, seed=seed)
        return [(v, res.objective) for _, v, res in r.evaluated()]
    first = search(3)
    assert search(3) == first
    assert search(4) != first


def test_seed_and_budget_are_checked(short_source):
    space = _space(short_source)
    with pytest.raises(UserError, match=r'--seed 0: expected an integer >= 1'):
        cma_search(lambda ms: [], space, budget=10, seed=0)
    with pytest.raises(UserError, match=r'--budget 0'):
        cma_search(lambda ms: [], space, budget=0, seed=1)


def test_tuned_elements_lose_their_schedules():
    flat = dict(load_scenario('ebf_sinusoid').parameters)
    out = without_schedules(flat, ['g11', 'h12'])
    assert 'gamma_11' not in out['identifier.schedules']
    assert 'lambda_12' not in out['identifier.schedules']
    assert 'gamma_12' in out['identifier.schedules']
    assert not any(k.startswith('identifier.schedule.gamma_11.') for k in out)
    assert any(k.startswith('identifier.schedule.gamma_12.') for k in out)


@pytest.mark.parametrize('item, match', [
    ('g21', r"expected NAME=V1,V2"), ('g21=a,b', r'expected NAME=V1,V2'),
    ('g21=0,10', r'expected positive gains, got \[0.0\]'),
    ('C=-5,5', r'expected negative \(C = c I, c < 0\), got \[5.0\]')])
def test_a_bad_grid_is_one_line(item, match):
    with pytest.raises(UserError, match=match):
        parse_grid([item])


def test_tune_writes_a_fragment_that_loads_with_the_tuned_gains(tmp_path):
    from ebf_identifier.cli import main
    from ebf_identifier.io.scenario_file import parse_parameter_file
    rc = main(['tune', SPRING, '--set', 'simulation.duration=6.0', '--budget', '8',
               '--popsize', '4', '--seed', '2', '--tune-c', '--out', str(tmp_path)])
    assert rc == 0
    out = tmp_path / f'{SPRING}-tune'
    frag = parse_parameter_file(out / 'tuned.yaml')
    tuned = load_scenario(out / 'tuned_scenario.yaml')
    np.testing.assert_array_equal(tuned.identifier.Gamma.ravel(), frag['identifier.Gamma'])
    np.testing.assert_array_equal(tuned.identifier.C.ravel(), frag['identifier.C'])
    assert frag['identifier.vary'] == ['g21', 'g22']
    report = (out / 'report.md').read_text()
    assert '## Held out' in report and 'tuned' in report
    for png in ('landscape.png', 'convergence.png'):
        assert (out / png).stat().st_size > 1000
    assert len((out / 'evaluations.csv').read_text().splitlines()) == 1 + 8


def test_sweep_covers_the_grid_of_every_source(tmp_path):
    from ebf_identifier.cli import main
    rc = main(['sweep', SPRING, 'spring_stiffness_step', '--set', 'simulation.duration=6.0',
               '--grid', 'g21=10,1000', '--grid', 'C=-20,-50', '--batch-size', '3',
               '--out', str(tmp_path)])
    assert rc == 0
    rows = (tmp_path / 'sweep' / 'sweep.csv').read_text().splitlines()
    assert len(rows) == 1 + 2 * 4
    assert rows[0].startswith('source,g21,C,objective')
    assert {r.split(',')[0] for r in rows[1:]} == {SPRING, 'spring_stiffness_step'}


def test_claims_of_a_sweep_judge_the_thesis_peak_as_reproduce_does(short_source):
    """The G0 = 0 x2 peak claim (about 3 %, then < 0.1 %): with C = -20 I the peak is far
    above it; Gamma21 = 1000, C = -50 I brings it within half a decade (docs/scenarios.md)."""
    problem = short_source.whole()
    weak, stiff = evaluate_batch(problem, [
        {'identifier.Gamma': [0.0, 0.0, 100.0, 100.0]},
        {'identifier.Gamma': [0.0, 0.0, 1000.0, 100.0], 'identifier.C': [-50.0, 0.0, 0.0, -50.0]}],
        metrics=('claims',))
    assert weak.scores['claims'] == stiff.scores['claims'] == 2
    assert weak.notes[0].startswith('no: peak |xi_x2|')
    assert stiff.notes[0].startswith('yes: peak |xi_x2|')


def _write_bag(path, scenario_name, changes):
    """A bag of a scenario's samples as the recorder writes them (samples only)."""
    from rclpy.serialization import serialize_message
    from ebf_identifier.io import topics
    from ebf_identifier.io.bag import BagWriter
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.core.simulate import PlantSimulation
    sc = load_scenario(scenario_name).with_parameters(**changes)
    offer = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
             'durability': 'volatile'}
    with BagWriter(path, custom_data={'scenario_yaml': scenario_yaml(sc)}) as w:
        w.add_topic(topics.SAMPLE, 'ebf_identifier_msgs/msg/PlantSample', [offer])
        for s in PlantSimulation(sc):
            w.write(topics.SAMPLE, serialize_message(sample_msg(s, 'plant')), s.t_ns, s.t_ns)


def test_a_sweep_over_a_folder_of_bags_equals_the_sweep_of_their_scenarios(tmp_path):
    """The bags hold the scenarios' samples: every score is the same, bit for bit."""
    from ebf_identifier.cli import main
    changes = {'simulation.duration': 6.0}
    for name in (SPRING, 'spring_stiffness_step'):
        _write_bag(tmp_path / 'fleet' / name, name, changes)
    grid = ['--grid', 'g21=30,300', '--set', 'simulation.duration=6.0']
    assert main(['sweep', str(tmp_path / 'fleet'), *grid, '--out', str(tmp_path / 'a')]) == 0
    assert main(['sweep', SPRING, 'spring_stiffness_step', *grid,
                 '--out', str(tmp_path / 'b')]) == 0
    bags = (tmp_path / 'a' / 'sweep' / 'sweep.csv').read_text().splitlines()
    scenarios = (tmp_path / 'b' / 'sweep' / 'sweep.csv').read_text().splitlines()
    assert len(bags) == 1 + 2 * 2
    assert sorted(bags) == sorted(scenarios)


def test_the_fragment_over_a_scheduled_scenario_gives_the_tuned_run():
    """Laid over the scenario file (the later file wins, as for two --params-file), the
    fragment of a Table 2 scenario is valid and identifies exactly as the tuned scenario."""
    from dataclasses import replace
    from ebf_identifier.commands.tune import prepared
    from ebf_identifier.core.scenario import from_parameters
    from ebf_identifier.studies.tuning.output import fragment
    src = load_source('ebf_sinusoid', changes={'simulation.duration': 0.5})
    tsrc, space = prepared(src, ['g11', 'g22'], {})
    member = space.member([math.log10(0.05), math.log10(3000.0)])
    layered = dict(src.parameters) | fragment(src.parameters, member, ['g11', 'g22'])
    assert from_parameters(layered).identifier.varying() == ['g11', 'g22']
    tuned = tsrc.whole()
    a = run_member(tuned, member)[0]
    b = run_member(replace(tuned, parameters=layered), {})[0]
    np.testing.assert_array_equal(a.G, b.G)
    np.testing.assert_array_equal(a.gamma, b.gamma)
    assert a.gamma[-1][0, 0] == pytest.approx(0.05) and a.gamma[-1][1, 1] == pytest.approx(3000.0)
