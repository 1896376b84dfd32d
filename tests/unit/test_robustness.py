"""The core identifier under bad samples, gaps, divergence and restarts (docs/failure.md).

Property-based (hypothesis) over generated configs and sample streams with injected faults:
the core raises nothing but :class:`SampleRejected`, never keeps a non-finite value, and a
rejected sample changes nothing -- the clean samples after it get exactly the estimates of
a run that never saw it.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier import REJECT_REASONS
from ebf_identifier.core.identifier import SampleRejected
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.core.simulate import simulate_plant

DT = 0.01
DT_NS = dt_ns(DT)
FAST = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def lti_config(n=2, m=1, integrator='rk4', **kw):
    base = dict(C=-5.0 * np.eye(n), P=np.eye(n), Gamma=np.full((n, n), 20.0),
                Lambda=np.full((n, m), 20.0), G0=np.zeros((n, n)), H0=np.zeros((n, m)),
                integrator=integrator, dt_ns=DT_NS)
    base.update(kw)
    return IdentifierConfig(**base)


def stream(N, n, m, seed=0, amp=1.0):
    """A smooth multi-tone stream (t_ns, X, U), sample k at k dt_ns."""
    rng = np.random.default_rng(seed)
    t_ns = np.arange(N, dtype=np.int64) * DT_NS
    t = seconds(t_ns)
    fx = rng.uniform(0.3, 3.0, n)
    fu = rng.uniform(0.3, 3.0, m)
    X = amp * np.sin(np.outer(t, fx) + rng.uniform(0, 6, n))
    U = amp * np.cos(np.outer(t, fu) + rng.uniform(0, 6, m))
    return t_ns, X, U


def assert_finite_state(ident):
    assert ident._s is None or np.isfinite(ident._s).all()


def assert_same_estimate(a, b):
    for spec in FIELDS:
        assert np.array_equal(getattr(a, spec.name), getattr(b, spec.name),
                              equal_nan=spec.dtype is float), spec.name
    assert a.t == b.t


# ------------------------------------------------------------------ every rejection
def bad_sample(kind, t, x, u, last_t, last_index, n, m):
    """(t, x, u, index) of a bad sample of ``kind`` made from a good one."""
    index = last_index + 1
    x, u = np.array(x, float), np.array(u, float)
    if kind == 'nan_x':
        x[0] = np.nan
    elif kind == 'inf_u':
        u[-1] = -np.inf
    elif kind == 'short_x':
        x = x[:-1]
    elif kind == 'long_u':
        u = np.append(u, 0.0)
    elif kind == 'dimension_change':
        x, u = np.zeros(n + 1), np.zeros(m + 1)
    elif kind == 'stamp_repeat':
        t = last_t
    elif kind == 'stamp_backwards':
        t = last_t - DT_NS // 2
    elif kind == 'index_repeat':
        index = last_index
    elif kind == 'index_backwards':
        index = last_index - 3
    elif kind == 'absurd_x':
        x[0] = 1e7
    elif kind == 'absurd_u':
        u[0] = -1e9
    else:
        raise AssertionError(kind)
    return t, x, u, index


REASON_OF = {'nan_x': 'non_finite', 'inf_u': 'non_finite',
             'short_x': 'shape', 'long_u': 'shape', 'dimension_change': 'shape',
             'stamp_repeat': 'stamp_not_increasing', 'stamp_backwards': 'stamp_not_increasing',
             'index_repeat': 'index_not_increasing', 'index_backwards': 'index_not_increasing',
             'absurd_x': 'envelope', 'absurd_u': 'envelope'}
KINDS = sorted(REASON_OF)


@pytest.mark.parametrize('integrator', ['rk4', 'hamming'])
@pytest.mark.parametrize('kind', KINDS)
def test_each_bad_sample_is_rejected_with_its_reason_and_changes_nothing(kind, integrator):
    t, X, U = stream(40, 2, 1)
    ident = Identifier(lti_config(integrator=integrator))
    ident.run(t[:20], X[:20], U[:20])
    before = ident.state()
    bt, bx, bu, bi = bad_sample(kind, t[20], X[20], U[20], t[19], 19, 2, 1)
    with pytest.raises(SampleRejected) as info:
        ident.update(bt, bx, bu, index=bi)
    assert info.value.reason == REASON_OF[kind] and info.value.reason in REJECT_REASONS
    assert f'sample {bi}' in str(info.value)
    after = ident.state()
    assert np.array_equal(before['s'], after['s'])
    assert before['last'][:2] == after['last'][:2]
    assert before['counters'] == after['counters']
    assert all(np.array_equal(a, b) for a, b in zip(before['integrator_history'] or [],
                                                    after['integrator_history'] or []))
    ref = Identifier(lti_config(integrator=integrator)).run(t, X, U)
    rest = ident.run(t[20:], X[20:], U[20:])
    assert np.array_equal(rest.G, ref.G[20:]) and np.array_equal(rest.y, ref.y[20:])


def test_dimension_change_mid_run_is_named():
    t, X, U = stream(5, 2, 1)
    ident = Identifier(lti_config())
    ident.run(t, X, U)
    with pytest.raises(SampleRejected, match='dimension change mid-run: expected x of length 2'):
        ident.update(10**9, np.zeros(4), np.zeros(3))


def test_envelope_message_names_the_element_and_the_limit():
    ident = Identifier(lti_config(x_max=[1.0, 2.0], u_max=0.5))
    ident.update(0, [0.5, 0.5], [0.1])
    with pytest.raises(SampleRejected, match=r'\|x2\| = 3 > x_max 2'):
        ident.update(DT_NS, [0.5, -3.0], [0.1])
    with pytest.raises(SampleRejected, match=r'\|u1\| = 0.6 > u_max 0.5'):
        ident.update(DT_NS, [0.5, 0.5], [0.6])


# ------------------------------------------------------------------ generated streams
@st.composite
def configs(draw):
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    c = draw(st.lists(st.floats(0.5, 60.0), min_size=n, max_size=n))
    p = draw(st.lists(st.floats(0.1, 1e3), min_size=n, max_size=n))
    gains = st.floats(0.0, 1e4)
    Gamma = np.array(draw(st.lists(gains, min_size=n * n, max_size=n * n))).reshape(n, n)
    Lambda = np.array(draw(st.lists(gains, min_size=n * m, max_size=n * m))).reshape(n, m)
    small = st.floats(-5.0, 5.0)
    G0 = np.array(draw(st.lists(small, min_size=n * n, max_size=n * n))).reshape(n, n)
    H0 = np.array(draw(st.lists(small, min_size=n * m, max_size=n * m))).reshape(n, m)
    return IdentifierConfig(
        C=-np.diag(c), P=np.diag(p), Gamma=Gamma, Lambda=Lambda, G0=G0, H0=H0,
        integrator=draw(st.sampled_from(['rk4', 'hamming'])), dt_ns=DT_NS,
        bound=draw(st.sampled_from([1e3, 1e6])),
        on_divergence=draw(st.sampled_from(['last', 'initial'])),
        checkpoint_interval=draw(st.integers(1, 30)))


@FAST
@given(cfg=configs(), seed=st.integers(0, 2**16), N=st.integers(2, 60),
       faults=st.lists(st.tuples(st.integers(1, 59), st.sampled_from(KINDS)), max_size=12),
       amp=st.sampled_from([1e-3, 1.0, 50.0]))
def test_rejected_faults_change_nothing(cfg, seed, N, faults, amp):
    """A stream with bad samples interleaved gives the clean run's estimates, bit for bit."""
    n, m = cfg.n, cfg.m
    t, X, U = stream(N, n, m, seed, amp)
    clean = Identifier(cfg)
    faulty = Identifier(cfg)
    bad_before = {}
    for pos, kind in faults:
        if pos < N:
            bad_before.setdefault(pos, []).append(kind)
    for k in range(N):
        for kind in bad_before.get(k, []):
            bt, bx, bu, bi = bad_sample(kind, t[k], X[k], U[k], t[k - 1], k - 1, n, m)
            with pytest.raises(SampleRejected) as info:
                faulty.update(bt, bx, bu, index=bi)
            assert info.value.reason == REASON_OF[kind]
            assert_finite_state(faulty)
        a = clean.update(t[k], X[k], U[k], index=k)
        b = faulty.update(t[k], X[k], U[k], index=k)
        assert_same_estimate(a, b)
        assert_finite_state(faulty)
    assert clean.state()['counters'] == faulty.state()['counters']


@FAST
@given(cfg=configs(), seed=st.integers(0, 2**16), N=st.integers(2, 80),
       drops=st.sets(st.integers(1, 79), max_size=30),
       spikes=st.lists(st.tuples(st.integers(0, 79), st.floats(-1e6, 1e6)), max_size=6),
       faults=st.lists(st.tuples(st.integers(1, 79), st.sampled_from(KINDS)), max_size=8))
def test_any_stream_leaves_a_finite_state(cfg, seed, N, drops, spikes, faults):
    """Gaps, spikes up to the envelope, bad samples: only SampleRejected, always finite."""
    n, m = cfg.n, cfg.m
    t, X, U = stream(N, n, m, seed)
    for k, v in spikes:
        if k < N:
            X[k, k % n] = v
    ident = Identifier(cfg)
    bad = dict(faults)
    last_t, last_i = None, None
    for k in range(N):
        if k in drops and k != N - 1:
            continue
        if k in bad and last_t is not None:
            bt, bx, bu, bi = bad_sample(bad[k], t[k], X[k], U[k], last_t, last_i, n, m)
            with pytest.raises(SampleRejected):
                ident.update(bt, bx, bu, index=bi)
        try:
            est = ident.update(t[k], X[k], U[k], index=k)
        except SampleRejected as exc:         # a spike beyond the envelope
            assert exc.reason == 'envelope'
            continue
        last_t, last_i = t[k], k
        assert_finite_state(ident)
        for key in ('G', 'H', 'y', 'e', 'x_linear', 'e_linear', 'normalized_error'):
            assert np.isfinite(getattr(est, key)).all(), key
        assert np.isfinite(est.lyapunov)
        assert not np.isinf(est.percent_error).any()
        assert np.abs(est.G).max() <= cfg.bound and np.abs(est.H).max() <= cfg.bound
    assert ident.samples_missed >= 0


# ------------------------------------------------------------------ gaps
def test_short_gap_is_integrated_over_the_real_time_and_counted():
    t, X, U = stream(200, 2, 1)
    full = Identifier(lti_config()).run(t, X, U)
    keep = np.ones(200, bool)
    keep[100:103] = False                     # 3 samples lost: a 4 dt interval
    ident = Identifier(lti_config())
    hist = ident.run(t[keep], X[keep], U[keep], index=np.flatnonzero(keep))
    assert ident.samples_missed == 3 and ident.gaps == 1 and ident.gap_restarts == 0
    est = ident.update(t[-1] + DT_NS, X[-1], U[-1], index=200)
    assert est.samples_missed == 3
    # integrated across the gap (RK4 with h = 4 dt): close to the run that saw every sample
    assert np.abs(hist.G[-1] - full.G[-1]).max() < 1e-3
    assert np.abs(hist.y[-1] - full.y[-1]).max() < 1e-3


def test_gap_detected_from_the_stamps_when_indices_are_consecutive():
    ident = Identifier(lti_config())
    ident.update(0, [0.1, 0.0], [0.0], index=0)
    est = ident.update(5 * DT_NS, [0.1, 0.0], [0.0], index=1)
    assert est.samples_missed == 4 and ident.gaps == 1


@pytest.mark.parametrize('integrator', ['rk4', 'hamming'])
def test_gap_beyond_max_gap_restarts_the_integration(integrator):
    t, X, U = stream(300, 2, 1)
    ident = Identifier(lti_config(integrator=integrator, max_gap=5.0))
    before = ident.run(t[:100], X[:100], U[:100])
    restarts = ident.integrator_restarts
    est = ident.update(t[150], X[150], U[150], index=150)     # 50 dt later
    assert ident.gap_restarts == 1 and est.samples_missed == 50
    assert np.array_equal(est.G, before.G[-1]) and np.array_equal(est.H, before.H[-1])
    assert np.array_equal(est.y, X[150]) and np.array_equal(est.x_linear, X[150])
    if integrator == 'hamming':
        assert ident.integrator_restarts == restarts + 1
    rest = ident.run(t[151:], X[151:], U[151:])
    assert np.isfinite(rest.G).all()


def test_max_gap_and_limits_are_validated():
    from ebf_identifier.core.config import ConfigError
    with pytest.raises(ConfigError, match=r'max_gap: expected a finite number in \[1, '):
        lti_config(max_gap=0.5)
    with pytest.raises(ConfigError, match=r'x_max: expected a number or 2 numbers'):
        lti_config(x_max=[1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match=r"on_divergence: expected 'last' or 'initial'"):
        lti_config(on_divergence='panic')
    with pytest.raises(ConfigError, match=r'bound: expected at least max \|G0\|'):
        lti_config(G0=np.full((2, 2), 10.0), bound=5.0)


# ------------------------------------------------------------------ divergence
@pytest.fixture(scope='module')
def transition_hamming():
    """ebf_transition_row1_two with the thesis's fixed-step Hamming: it diverges."""
    sc = load_scenario('ebf_transition_row1_two').with_parameters(
        **{'identifier.integrator': 'hamming'})
    return sc, simulate_plant(sc)


def test_divergence_guard_catches_the_hamming_transition(transition_hamming):
    sc, s = transition_hamming
    ident = sc.make_identifier()
    with np.errstate(all='raise'):       # and no overflow warning escapes either
        hist = ident.run(s['t_ns'], s['x'], s['u'])
    assert ident.divergences >= 1
    index, reason = ident.last_divergence
    assert 0 < index <= s['index'][-1] and 'bound' in reason
    for key in ('G', 'H', 'y', 'e', 'x_linear', 'lyapunov'):
        assert np.isfinite(getattr(hist, key)).all(), key
    assert np.abs(hist.G).max() <= sc.identifier.bound
    # and with RK4 (the shipped scenario) the guard never fires
    rk4 = sc.with_parameters(**{'identifier.integrator': 'rk4'}).make_identifier()
    rk4.run(s['t_ns'], s['x'], s['u'])
    assert rk4.divergences == 0


def test_divergence_goes_back_to_the_initial_values_when_asked(transition_hamming):
    sc, s = transition_hamming
    sc = sc.with_parameters(**{'identifier.guard.reset': 'initial'})
    ident = sc.make_identifier()
    first = None
    for k in range(len(s['t'])):
        est = ident.update(s['t_ns'][k], s['x'][k], s['u'][k], index=k)
        if ident.divergences:
            first = est
            break
    assert first is not None
    assert np.array_equal(first.G, sc.identifier.G0) and np.array_equal(first.H, sc.identifier.H0)
    assert np.array_equal(first.y, s['x'][k]) and first.index == ident.last_divergence[0] == k


def test_divergence_goes_back_to_the_last_good_checkpoint():
    # a tight bound that G, H reach on this stream after a while: a "divergence" at ~1.6 s
    cfg = lti_config(bound=1.5, checkpoint_interval=10)
    t, X, U = stream(1000, 2, 1, amp=0.9)
    ident = Identifier(cfg)
    good = []
    for k in range(1000):
        est = ident.update(t[k], X[k], U[k])
        if ident.divergences:
            break
        good.append(est)
    assert ident.divergences == 1, 'the test needs a divergence'
    checkpoints = {g.index: g for g in good if g.index % 10 == 0}
    # G, H are those of a checkpoint 10-20 samples back, not the runaway ones
    matches = [i for i, g in checkpoints.items()
               if np.array_equal(est.G, g.G) and np.array_equal(est.H, g.H)]
    assert est.index > 50 and matches and 10 <= est.index - matches[0] <= 20
    assert np.abs(est.G).max() <= 1.5 and np.array_equal(est.y, X[est.index])


# ------------------------------------------------------------------ restart
def test_resume_from_an_estimate_continues_g_and_h():
    t, X, U = stream(300, 2, 1)
    cfg = lti_config()
    full = Identifier(cfg).run(t, X, U)
    first = Identifier(cfg)
    for k in range(150):
        last = first.update(t[k], X[k], U[k])
    # exact resume (x, u known): RK4 has no history, so the rest is bit-identical
    again = Identifier(cfg)
    again.resume_from(last, u=U[149])
    rest = again.run(t[150:], X[150:], U[150:], index=np.arange(150, 300))
    assert np.abs(rest.G - full.G[150:]).max() < 1e-12
    # resume from a message (u unknown) after 40 lost samples: G, H continue, y restarts
    node = Identifier(cfg)
    node.resume_from(dataclasses.replace(last, samples_missed=2, gains_revision=1))
    est = node.update(t[190], X[190], U[190], index=190)
    assert np.array_equal(est.G, last.G) and np.array_equal(est.y, X[190])
    assert est.samples_missed == 2 + 40 and est.gains_revision == 1
    assert node.gap_restarts == 0           # a resume, not a gap restart


def test_resume_refuses_non_finite_values():
    ident = Identifier(lti_config())
    with pytest.raises(ValueError, match='non-finite'):
        ident.resume_from(dataclasses.replace(
            Identifier(lti_config()).update(0, [0.0, 0.0], [0.0]), index=3, t_ns=3 * DT_NS,
            G=np.full((2, 2), np.nan)))
    assert not ident.started


def test_first_sample_after_zero_counts_the_missed_ones():
    ident = Identifier(lti_config())
    est = ident.update(50 * DT_NS, [0.0, 0.0], [0.0], index=50)
    assert est.samples_missed == 50
