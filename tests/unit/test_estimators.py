"""The discrete estimators (core.estimators): recovery, tracking, the Kalman gain, the masks,
the shared admission, the ZOH conversion and the settings' one-line errors."""

import math

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimators import DiscreteEstimator
from ebf_identifier.core.estimators import make_estimator
from ebf_identifier.core.estimators import MethodSettings
from ebf_identifier.core.estimators.rules import KalmanRow
from ebf_identifier.core.estimators.zoh import continuous
from ebf_identifier.core.estimators.zoh import discrete
from ebf_identifier.core.estimators.zoh import expm
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.io.scenario_file import load_scenario
from tests.unit.test_fit import sampled

A = np.array([[0.0, 1.0], [-4.0, -0.6]])
B = np.array([[0.0], [2.0]])
DT = 0.01


def config_for(G0, H0, vary, dt=DT):
    n, m = np.shape(H0)
    return IdentifierConfig(C=-np.eye(n), P=np.eye(n), Gamma=np.ones((n, n)),
                            Lambda=np.ones((n, m)), G0=G0, H0=H0, vary=vary,
                            dt_ns=None if dt is None else dt_ns(dt))


def feed(est, X, U, dt=DT):
    t_ns = sample_time_ns(np.arange(len(X)), round(dt * 1e9))
    return est.run(t_ns, X, U)


def test_expm_and_the_zoh_round_trip_hold_where_G_is_singular():
    rng = np.random.default_rng(3)
    for scale in (0.01, 1.0, 30.0):
        M = rng.standard_normal((5, 5)) * scale
        ref = scipy_expm(M)
        assert np.abs(expm(M) - ref).max() <= 1e-12 * np.abs(ref).max()
    # G = 0 (an integrator, the G0 = 0 scenarios): (Phi - I)^-1 would not exist
    for G in (np.zeros((2, 2)), A):
        Phi, Gd = discrete(G, B, DT)
        G2, H2 = continuous(Phi, Gd, DT)
        np.testing.assert_allclose(G2, G, atol=1e-9)
        np.testing.assert_allclose(H2, B, atol=1e-9)


def _error_bound(settings, X, U, theta_err0, p_over_r):
    """Derived bound on the final parameter error of row 2 on noise-free data.

    RLS with lambda = 1 (and the Kalman filter with Q = 0, which is RLS with P / R) gives
    exactly theta_N - theta = (I + (P0/R) S)^-1 (theta_0 - theta), S = sum phi phi^T, so
    |err| <= |err_0| / (1 + (P0/R) lambda_min(S)). The normalised gradient's error obeys
    err_{k+1} = (I - gamma phi phi^T / (alpha + |phi|^2)) err_k: the product of those
    matrices over the data bounds it.
    """
    Phi = np.hstack([X[:-1], U[:-1]])
    if settings.method == 'gradient':
        s = settings
        M = np.eye(Phi.shape[1])
        for phi in Phi:
            M = (np.eye(len(phi)) - s.gain * np.outer(phi, phi) / (s.alpha + phi @ phi)) @ M
        return np.linalg.norm(M, 2) * theta_err0
    lmin = np.linalg.eigvalsh(Phi.T @ Phi).min()
    return theta_err0 / (1.0 + p_over_r * lmin)


@pytest.mark.parametrize('method', ['rls', 'kalman', 'gradient'])
def test_each_method_recovers_a_constant_linear_system(method):
    X, U = sampled(A, B, DT, 1200 if method == 'gradient' else 400)
    G0, H0 = np.array([[0.0, 1.0], [-1.0, -2.0]]), np.array([[0.0], [1.0]])
    # P0 / R = 1e4 for both: larger, and the rounding of P's update exceeds the bound
    settings = MethodSettings(method=method, forgetting=1.0, rls_p0=1e4, process_noise=0.0,
                              measurement_noise=1e-6, kalman_p0=1e-2, gain=1.0)
    est = make_estimator(config_for(G0, H0, ['g21', 'g22', 'h21']), settings)
    hist = feed(est, X, U)
    Phi_t, Gd_t = discrete(A, B, DT)
    Phi_0, Gd_0 = discrete(G0, H0, DT)
    err0 = np.linalg.norm(np.r_[Phi_0[1] - Phi_t[1], Gd_0[1] - Gd_t[1]])
    bound = _error_bound(settings, X, U, err0, 1e4)
    Phi_e, Gd_e = est.discrete_estimate()
    # the estimated discrete row 2 within the bound (plus rounding); row 1 of G, H is fixed
    got = np.linalg.norm(np.r_[Phi_e[1] - Phi_t[1], Gd_e[1] - Gd_t[1]])
    assert got <= bound + 1e-10, (got, bound)
    assert bound < 1e-2 * err0           # the data did excite: the test says something
    # G, H: a first-order bound of log at Phi ~ I is |dG| <= |dPhi| / dt (twice, for the
    # second-order terms at |A dt| ~ 0.04)
    assert np.abs(hist.G[-1] - A).max() <= 2 * (bound + 1e-10) / DT
    assert np.abs(hist.H[-1] - B).max() <= 2 * (bound + 1e-10) / DT


def test_rls_follows_a_step_in_A_within_a_few_memories():
    """After N samples the data before a step weigh lambda^N of the information; at
    N = 5 / (1 - lambda) that is e^-5 ~ 0.7 %, so the estimate is within a few percent of the
    new value (5 % asserted)."""
    lam = 0.98
    g1, g2, b = -1.0, -3.0, 1.0
    k0, N = 400, int(5 / (1 - lam))
    rng = np.random.default_rng(1)
    U = np.repeat(rng.choice([-1.0, 1.0], size=(k0 + N + 1) // 5 + 1), 5)[:k0 + N + 1, None]
    X = np.zeros((len(U), 1))
    for k in range(len(U) - 1):
        Phi, Gd = discrete(np.array([[g1 if k < k0 else g2]]), np.array([[b]]), DT)
        X[k + 1] = Phi @ X[k] + Gd @ U[k]
    est = make_estimator(config_for([[g1]], [[b]], ['g11', 'h11']),
                         MethodSettings(method='rls', forgetting=lam))
    hist = feed(est, X, U)
    assert abs(hist.G[k0, 0, 0] - g1) < 0.01 * abs(g2 - g1)    # converged before the step
    assert abs(hist.G[k0 + N, 0, 0] - g2) < 0.05 * abs(g2 - g1)
    # and not already one memory after it: the forgetting, not luck, did it
    assert abs(hist.G[k0 + int(0.2 / (1 - lam)), 0, 0] - g2) > 0.05 * abs(g2 - g1)


def test_the_kalman_gain_reaches_the_scalar_riccati_solution():
    """theta a random walk (Q), y = theta + v (R), phi = 1: the prior variance M solves
    M = M R / (M + R) + Q, i.e. M = (Q + sqrt(Q^2 + 4 Q R)) / 2, and K = M / (M + R)."""
    q, r = 1e-3, 0.5
    row = KalmanRow(np.zeros(1), MethodSettings(method='kalman', process_noise=q,
                                                measurement_noise=r, kalman_p0=10.0))
    for _ in range(2000):
        row.update(np.ones(1), 0.0)
    M = (q + math.sqrt(q * q + 4 * q * r)) / 2
    assert row.K[0] == pytest.approx(M / (M + r), rel=1e-12)


@pytest.mark.parametrize('method', ['rls', 'kalman', 'gradient'])
def test_a_fixed_element_never_moves(method):
    sc = load_scenario('spring_stiffness_G0_zero_step').with_parameters(**{
        'simulation.duration': 4.0, 'identifier.method': method})
    from ebf_identifier.core.simulate import run_sampled
    hist = run_sampled(sc)
    cfg = sc.identifier
    fixed_g = cfg.mask_G * (cfg.Gamma > 0) == 0
    fixed_h = cfg.mask_H * (cfg.Lambda > 0) == 0
    assert np.array_equal(hist.G[:, fixed_g], np.broadcast_to(cfg.G0[fixed_g], hist.G[:, fixed_g].shape))
    assert np.array_equal(hist.H[:, fixed_h], np.broadcast_to(cfg.H0[fixed_h], hist.H[:, fixed_h].shape))
    # and the varying ones did move
    assert np.abs(hist.G[-1] - cfg.G0).max() > 0.1


def test_the_same_admission_and_the_default_is_the_identifier_itself():
    sc = load_scenario('spring_stiffness_step')
    assert type(sc.make_identifier()) is Identifier
    est = sc.with_parameters(**{'identifier.method': 'rls'}).make_identifier()
    assert isinstance(est, DiscreteEstimator) and est.method == 'rls'
    first = est.update(0, [0.0, 0.0], [0.4], index=0)
    assert first.method == 'rls'
    before = est.state()
    with pytest.raises(SampleRejected) as exc:
        est.update(20_000_000, [np.nan, 0.0], [0.4], index=1)
    assert exc.value.reason == 'non_finite'
    after = est.state()
    assert np.array_equal(before['s'], after['s']) and before['counters'] == after['counters']
    with pytest.raises(SampleRejected) as exc:
        est.update(0, [0.0, 0.0], [0.4], index=1)
    assert exc.value.reason == 'stamp_not_increasing'


@pytest.mark.parametrize('name, value', [
    ('identifier.method', 'lms'), ('identifier.rls.forgetting', 0.0),
    ('identifier.rls.forgetting', 1.01), ('identifier.gradient.gain', 2.0),
    ('identifier.kalman.measurement_noise', 0.0), ('identifier.kalman.process_noise', -1.0),
    ('identifier.rls.p0', 1e7)])
def test_a_bad_setting_is_one_line_naming_it(name, value):
    sc = load_scenario('spring_stiffness_step')
    with pytest.raises(ConfigError) as exc:
        sc.with_parameters(**{name: value})
    text = str(exc.value)
    assert '\n' not in text and name in text and repr(value) in text


def test_rls_without_excitation_keeps_trace_P_within_its_bound():
    """No excitation: P grows as lambda^-k (wind-up) until the bound scales it back."""
    from ebf_identifier.core.estimators.rules import RLSRow
    s = MethodSettings(method='rls', forgetting=0.9, rls_p0=1.0, trace_max=100.0)
    row = RLSRow(np.zeros(2), s)
    for _ in range(200):
        row.update(np.zeros(2), 0.0)
        assert np.trace(row.P) <= s.trace_max * (1 + 1e-12)
    # 2 / 0.9^k passes 100 after 38 samples: the bound acted, and keeps acting
    assert row.resets == 200 - 37
