"""The ensemble engine (core.ensemble): every member is the single identifier with its settings.

Property-based over random gain sets, initial values, C, P and integrators: each member's
estimates (e, y, x_linear, G, H at every sample) are bit-identical to those of a single
:class:`~ebf_identifier.core.identifier.Identifier` run on the same samples, because the
ensemble does the same floating-point operations on a stack of members. A member that
diverges is reset alone: the others are exactly what they are without it. The singles run
the numpy reference path (``compiled=False``), whatever ``EBF_COMPILED`` says, and so do
the ensembles (:func:`numpy_path`; the compiled ensemble is tests/unit/test_compiled_ensemble.py).
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st

from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.ensemble import Ensemble
from ebf_identifier.core.estimators import make_estimator
from ebf_identifier.core.estimators import MethodSettings
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.laws import LawConfig

DT = 0.01
DT_NS = dt_ns(DT)
FIELDS = ('e', 'y', 'x_linear', 'G', 'H')
FAST = settings(max_examples=25, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(autouse=True, scope='module')
def numpy_path():
    """The ensembles on the numpy path (``EBF_COMPILED`` off), the singles' reference."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('EBF_COMPILED', '0')
        yield


def stream(N, n, m, seed=0):
    """A smooth multi-tone stream (t_ns, X, U), sample k at k dt_ns."""
    rng = np.random.default_rng(seed)
    t_ns = np.arange(N, dtype=np.int64) * DT_NS
    t = seconds(t_ns)
    X = np.sin(np.outer(t, rng.uniform(0.3, 3.0, n)) + rng.uniform(0, 6, n))
    U = np.cos(np.outer(t, rng.uniform(0.3, 3.0, m)) + rng.uniform(0, 6, m))
    return t_ns, X, U


def base_config(n=2, m=1, **kw):
    base = dict(C=-5.0 * np.eye(n), P=np.eye(n), Gamma=np.full((n, n), 20.0),
                Lambda=np.full((n, m), 20.0), G0=np.zeros((n, n)), H0=np.zeros((n, m)),
                integrator='rk4', dt_ns=DT_NS)
    base.update(kw)
    return IdentifierConfig(**base)


def assert_members_are_singles(ens_configs, t_ns, X, U, res, A=None, B=None):
    for k, cfg in enumerate(ens_configs):
        single = Identifier(cfg, A=A, B=B, compiled=False)
        hist = single.run(t_ns, X, U)
        for f in FIELDS:
            assert np.array_equal(res.history[f][k], getattr(hist, f)), (k, f)
        assert res.divergences[k] == single.divergences, k
        assert res.last_divergence[k] == single.last_divergence, k
        assert np.array_equal(res.G[k], hist.G[-1]) and np.array_equal(res.H[k], hist.H[-1])


@st.composite
def member(draw, n, m):
    """One member's settings: log-uniform gains, diagonal C and P, random G0, H0."""
    def logu(shape, lo, hi):
        return 10.0 ** np.array(draw(st.lists(st.floats(lo, hi), min_size=int(np.prod(shape)),
                                              max_size=int(np.prod(shape))))).reshape(shape)
    c = -logu((n,), 0.0, 1.5)
    p = logu((n,), -1.0, 1.0)
    g0 = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=n * n, max_size=n * n)))
    return dict(Gamma=logu((n, n), -1.0, 2.0), Lambda=logu((n, m), -1.0, 2.0), C=np.diag(c),
                P=np.diag(p), G0=g0.reshape(n, n), H0=np.full((n, m), draw(st.floats(-1, 1))))


@FAST
@given(data=st.data(), integrator=st.sampled_from(['rk4', 'hamming']), K=st.integers(1, 4),
       seed=st.integers(0, 2**16))
def test_members_are_the_single_identifiers_bit_for_bit(data, integrator, K, seed):
    n, m = 2, 1
    base = base_config(n, m, integrator=integrator)
    overrides = [data.draw(member(n, m)) for _ in range(K)]
    t_ns, X, U = stream(120, n, m, seed)
    ens = Ensemble.from_overrides(base, overrides)
    res = ens.run(t_ns, X, U, keep=FIELDS)
    assert_members_are_singles(ens.configs, t_ns, X, U, res)
    # and e_rms is the root mean square of the history's e
    assert np.allclose(res.e_rms, np.sqrt((res.history['e'] ** 2).mean(axis=1)), rtol=1e-12)


LAWS = [
    None,
    LawConfig(leakage='sigma', leakage_rate=0.5),
    LawConfig(leakage='e1', leakage_rate=2.0, leakage_target='zero'),
    LawConfig(dead_zone=1e-3),
    LawConfig(projection_names=('g21', 'g22'), projection_min=(-1.5, -0.3),
              projection_max=(0.0, 0.3)),
    LawConfig(normalise=True, leakage='sigma', leakage_rate=0.1),
]


@pytest.mark.parametrize('integrator', ['rk4', 'hamming'])
def test_members_with_different_adaptive_laws_are_their_singles(integrator):
    base = base_config(integrator=integrator, vary=('g21', 'g22', 'h21'))
    t_ns, X, U = stream(300, 2, 1, seed=3)
    ens = Ensemble.from_overrides(base, [{'law': law} for law in LAWS])
    res = ens.run(t_ns, X, U, keep=FIELDS)
    assert_members_are_singles(ens.configs, t_ns, X, U, res)
    # the laws made a difference (so the test compares different members)
    finals = {tuple(g.ravel()) for g in res.G}
    assert len(finals) == len(LAWS)


def test_one_diverging_member_leaves_the_others_unchanged():
    t_ns, X, U = stream(400, 2, 1, seed=5)
    base = base_config(integrator='hamming', bound=50.0, x_max=10.0, checkpoint_interval=20)
    calm = [{'Gamma': np.full((2, 2), g)} for g in (5.0, 20.0, 60.0)]
    wild = {'Gamma': np.full((2, 2), 1e7), 'Lambda': np.full((2, 1), 1e7)}
    with_wild = Ensemble.from_overrides(base, calm[:1] + [wild] + calm[1:])
    res = with_wild.run(t_ns, X, U, keep=FIELDS)
    alone = Ensemble.from_overrides(base, calm).run(t_ns, X, U, keep=FIELDS)
    assert res.diverged.tolist() == [False, True, False, False]
    assert res.divergences[1] > 1 and 'bound' in res.last_divergence[1][1]
    for k, j in ((0, 0), (2, 1), (3, 2)):
        for f in FIELDS:
            assert np.array_equal(res.history[f][k], alone.history[f][j]), (k, f)
    # and the wild member is the single identifier with its settings, resets included
    assert_members_are_singles(with_wild.configs, t_ns, X, U, res)
    assert np.isfinite(res.history['G']).all()


def test_scheduled_gains_on_the_ebf_stol_are_the_singles():
    from ebf_identifier.core.simulate import simulate_plant
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('ebf_sinusoid').with_parameters(   # the file identifies with hpcg
        **{'simulation.duration': 2.0, 'identifier.integrator': 'hamming'})
    s = simulate_plant(sc)
    base = sc.identifier
    rng = np.random.default_rng(7)
    overrides = [{}, {'Gamma': base.Gamma * 3.0},
                 {'Lambda': base.Lambda * rng.uniform(0.1, 10.0, base.Lambda.shape),
                  'C': -20.0 * np.eye(4)}]
    ens = Ensemble.from_overrides(base, overrides, A=sc.A, B=sc.B)
    res = ens.run(s['t_ns'], s['x'], s['u'], keep=FIELDS)
    assert_members_are_singles(ens.configs, s['t_ns'], s['x'], s['u'], res, A=sc.A, B=sc.B)


def test_stride_keeps_every_kth_sample_and_update_is_run():
    t_ns, X, U = stream(50, 2, 1)
    base = base_config(integrator='hamming')
    over = [{}, {'Gamma': np.full((2, 2), 3.0)}]
    full = Ensemble.from_overrides(base, over).run(t_ns, X, U, keep=('G',))
    every = Ensemble.from_overrides(base, over).run(t_ns, X, U, keep=('G',), stride=7)
    assert np.array_equal(every.index, np.arange(0, 50, 7))
    assert np.array_equal(every.history['G'], full.history['G'][:, ::7])
    ens = Ensemble.from_overrides(base, over)
    for k in range(50):
        step = ens.update(int(t_ns[k]), X[k], U[k])
    assert np.array_equal(step.G, full.history['G'][:, -1])


def test_a_rejected_sample_changes_no_member_and_gaps_are_the_singles():
    t_ns, X, U = stream(200, 2, 1, seed=9)
    base = base_config(integrator='hamming', max_gap=3.0)
    over = [{}, {'Gamma': np.full((2, 2), 2.0)}]
    ens = Ensemble.from_overrides(base, over)
    ens.run(t_ns[:50], X[:50], U[:50])
    before = ens._S.copy()
    with pytest.raises(SampleRejected) as info:
        ens.update(int(t_ns[50]), [np.nan, 0.0], U[50])
    assert info.value.reason == 'non_finite' and np.array_equal(ens._S, before)
    # a short gap (integrated over) and a long one (restart), as the single identifiers
    keep = np.r_[50:60, 62:100, 110:200]
    res = ens.run(t_ns[keep], X[keep], U[keep], index=keep, keep=FIELDS)
    assert ens.gaps == 2 and ens.gap_restarts == 1
    for k, cfg in enumerate(ens.configs):
        single = Identifier(cfg, compiled=False)
        single.run(t_ns[:50], X[:50], U[:50])
        hist = single.run(t_ns[keep], X[keep], U[keep], index=keep)
        for f in FIELDS:
            assert np.array_equal(res.history[f][k], getattr(hist, f)), (k, f)
    # skip_rejected: counted, not raised
    bad = Ensemble.from_overrides(base, over)
    Xb = X.copy()
    Xb[20] = np.inf
    out = bad.run(t_ns[:40], Xb[:40], U[:40], skip_rejected=True)
    assert out.rejected == [(20, 'non_finite')] and out.samples == 39


def test_discrete_estimators_join_through_the_same_api():
    t_ns, X, U = stream(150, 2, 1, seed=11)
    base = base_config(vary=('g21', 'g22', 'h21'))
    methods = [None, MethodSettings(method='rls'), MethodSettings(method='gradient')]
    ens = Ensemble([base] * 3, methods=methods)
    res = ens.run(t_ns, X, U, keep=FIELDS)
    for k, method in enumerate(methods):
        hist = make_estimator(base, method).run(t_ns, X, U)
        for f in FIELDS:
            assert np.array_equal(res.history[f][k], getattr(hist, f)), (k, f)
    assert not np.array_equal(res.G[0], res.G[1])


@pytest.mark.parametrize('configs, message', [
    ([], r'configs: expected at least one member'),
    ([base_config(), base_config(dt_ns=dt_ns(0.02))], r'dt: member 1: dt = 0.02 differs'),
    ([base_config(integrator='rk4'), base_config(integrator='hamming')],
     r'integrator: member 1: integrator'),
    ([base_config(integrator='hpcg')], r"integrator: expected one of \['rk4', 'hamming'\]"),
], ids=['empty', 'dt', 'integrators', 'hpcg'])
def test_members_must_share_how_samples_are_taken(configs, message):
    with pytest.raises(ConfigError, match=message):
        Ensemble(configs)


def test_a_clipped_member_restarts_its_hamming_history_alone_as_its_single_does():
    """A box that binds: the single identifier restarts Hamming's history after each clip
    that moved an element (Identifier._step); the member must do the same, alone."""
    base = base_config(integrator='hamming', vary=('g21', 'g22', 'h21'))
    t_ns, X, U = stream(300, 2, 1, seed=3)
    tight = LawConfig(projection_names=('g21', 'g22'), projection_min=(-0.05, -0.05),
                      projection_max=(0.05, 0.05))
    ens = Ensemble.from_overrides(base, [{}, {'law': tight}, {}])
    res = ens.run(t_ns, X, U, keep=FIELDS)
    assert_members_are_singles(ens.configs, t_ns, X, U, res)
    g = res.history['G'][1]
    # the box bound: the clipped member sits on a bound at some samples, the others do not
    assert np.isclose(np.abs(g[:, 1, :]), 0.05).any()
    assert (np.abs(res.history['G'][0][:, 1, :]) > 0.05).any()
