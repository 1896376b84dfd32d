"""The sampled identifier on linear plants, where the thesis's claims are exact theorems."""

import numpy as np
import pytest

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.config import Schedule
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier import percent_error
from ebf_identifier.core.identifier import SampleRejected
from ebf_identifier.core.integrators import rk4_step

A_TRUE = np.array([[0.0, 1.0], [-2.0, -0.7]])
B_TRUE = np.array([[0.0], [1.5]])


def lti_samples(T=40.0, dt=0.01):
    """A stable 2-state LTI plant under a two-tone input, integrated finely with RK4.

    :return: ``(t_ns, X, U)``, stamps in integer ns.
    """
    def u_of(t):
        return np.array([np.sin(0.9 * t) + 0.6 * np.sin(2.3 * t + 0.4)])

    def f(t, x):
        return A_TRUE @ x + B_TRUE @ u_of(t)
    N = int(round(T / dt)) + 1
    t_ns = np.arange(N, dtype=np.int64) * dt_ns(dt)
    t = seconds(t_ns)
    X = np.zeros((N, 2))
    for k in range(1, N):
        X[k] = rk4_step(f, t[k - 1], X[k - 1], dt)
    U = np.array([u_of(tk) for tk in t])
    return t_ns, X, U


def config(**kw):
    base = dict(C=-5.0 * np.eye(2), P=np.eye(2), Gamma=np.full((2, 2), 20.0),
                Lambda=np.full((2, 1), 20.0), G0=np.zeros((2, 2)), H0=np.zeros((2, 1)),
                integrator='rk4')
    base.update(kw)
    return IdentifierConfig(**base)


@pytest.fixture(scope='module')
def lti():
    return lti_samples()


@pytest.mark.parametrize('integrator', ['rk4', 'hamming'])
def test_converges_to_constant_coefficients(lti, integrator):
    """Eq. 5, 6: with constant A, B and a rich input, G -> A and H -> B."""
    t, X, U = lti
    hist = Identifier(config(integrator=integrator)).run(t, X, U)
    assert np.abs(hist.G[-1] - A_TRUE).max() < 0.02
    assert np.abs(hist.H[-1] - B_TRUE).max() < 0.02
    # and from far away: the error at the start is much larger than at the end
    assert np.abs(hist.G[100] - A_TRUE).max() > 10 * np.abs(hist.G[-1] - A_TRUE).max()


def test_lyapunov_function_does_not_increase(lti):
    """Eq. 15 with element-wise gains: V = e'Pe + sum phi^2/gamma + sum psi^2/lambda."""
    t, X, U = lti
    cfg = config(P=np.diag([2.0, 1.0]), Gamma=np.array([[10.0, 5.0], [20.0, 40.0]]),
                 Lambda=np.array([[8.0], [30.0]]))
    hist = Identifier(cfg).run(t, X, U)
    phi, psi = hist.G - A_TRUE, hist.H - B_TRUE
    V = (np.einsum('ki,ij,kj->k', hist.e, cfg.P, hist.e)
         + (phi ** 2 / cfg.Gamma).sum(axis=(1, 2)) + (psi ** 2 / cfg.Lambda).sum(axis=(1, 2)))
    dV = np.diff(V)
    assert dV.max() < 1e-6 * V[0]        # non-increasing up to sampling/integration error
    assert V[-1] < 0.05 * V[0]


def test_zero_gain_element_keeps_its_initial_value(lti):
    t, X, U = lti
    G0 = np.array([[0.3, 1.0], [0.0, 0.0]])
    cfg = config(G0=G0, Gamma=np.array([[0.0, 0.0], [20.0, 20.0]]))
    hist = Identifier(cfg).run(t, X, U)
    assert np.all(hist.G[:, 0, :] == G0[0])          # bit-exact: its derivative is 0 * ...
    assert np.abs(hist.G[-1, 1] - G0[1]).max() > 0.5  # the others moved


def test_vary_masks_the_gains(lti):
    t, X, U = lti
    cfg = config(vary=('g21', 'h21'))
    hist = Identifier(cfg).run(t, X, U)
    assert np.all(hist.G[:, 0, :] == 0.0) and np.all(hist.G[:, 1, 1] == 0.0)
    assert np.all(hist.gamma[:, 1, 1] == 0.0) and np.all(hist.gamma[:, 1, 0] == 20.0)
    assert cfg.varying() == ['g21', 'h21']


@pytest.mark.parametrize('integrator', ['rk4', 'hamming'])
def test_update_and_run_are_identical(lti, integrator):
    t, X, U = lti
    cfg = config(integrator=integrator)
    batch = Identifier(cfg).run(t[:500], X[:500], U[:500])
    ident = Identifier(cfg)
    for k in range(500):
        est = ident.update(t[k], X[k], U[k])
        assert est.index == k
        assert np.array_equal(est.G, batch.G[k]) and np.array_equal(est.H, batch.H[k])
        assert np.array_equal(est.y, batch.y[k]) and est.lyapunov == batch.lyapunov[k]
        assert np.array_equal(est.x_linear, batch.x_linear[k])


def test_linear_model_matches_plant_when_it_is_the_plant(lti):
    """With A, B equal to the true ones, the linear model reproduces the LTI plant."""
    t, X, U = lti
    hist = Identifier(config(), A=A_TRUE, B=B_TRUE).run(t, X, U)
    # first-order hold of u in the midpoint stages: O(dt^2) against the exact input
    assert np.abs(hist.e_linear).max() < 1e-4


@pytest.mark.parametrize('bad, reason', [
    (dict(x=[np.nan, 0.0]), 'non_finite'),
    (dict(u=[np.inf]), 'non_finite'),
    (dict(x=[0.0, 0.0, 0.0]), 'shape'),
    (dict(u=[]), 'shape'),
    (dict(t=50_000_000), 'stamp_not_increasing'),
    (dict(t=100_000_000), 'stamp_not_increasing'),
], ids=['nan_x', 'inf_u', 'long_x', 'empty_u', 'backwards', 'repeated'])
def test_rejected_sample_changes_nothing(lti, bad, reason):
    t, X, U = lti
    ident = Identifier(config(integrator='hamming'))
    ident.run(t[:11], X[:11], U[:11])
    before = ident.state()
    sample = dict(t=t[10] if 't' not in bad else None, x=X[11], u=U[11])
    sample.update(bad)
    if sample['t'] is None:
        sample['t'] = t[11]
    with pytest.raises(SampleRejected) as info:
        ident.update(sample['t'], sample['x'], sample['u'])
    assert info.value.reason == reason
    after = ident.state()
    assert np.array_equal(before['s'], after['s']) and before['last'][1] == after['last'][1]
    # and the clean stream continues exactly as if nothing had happened
    ref = Identifier(config(integrator='hamming')).run(t[:40], X[:40], U[:40])
    rest = ident.run(t[11:40], X[11:40], U[11:40])
    assert np.array_equal(rest.G, ref.G[11:40])


def test_run_time_gain_change_applies_from_the_next_sample(lti):
    t, X, U = lti
    cfg = config()
    ident = Identifier(cfg)
    ident.run(t[:100], X[:100], U[:100])
    ident.set_config(cfg.replace(Gamma=np.full((2, 2), 2.0)))
    est = ident.update(t[100], X[100], U[100])
    assert est.gains_revision == 1 and np.all(est.gamma == 2.0)


@pytest.mark.parametrize('stamp', [0.01, np.float64(0.0), True, '0'],
                         ids=['float', 'numpy_float', 'bool', 'str'])
def test_stamp_must_be_integer_nanoseconds(stamp):
    with pytest.raises(TypeError, match=r't_ns: expected integer nanoseconds'):
        Identifier(config()).update(stamp, [0.0, 0.0], [0.0])


def test_run_refuses_stamps_in_seconds(lti):
    t_ns, X, U = lti
    with pytest.raises(TypeError, match=r't_ns: expected integer nanoseconds.*float64'):
        Identifier(config()).run(seconds(t_ns[:5]), X[:5], U[:5])


def test_percent_error_undefined_at_zero():
    pe = percent_error(np.array([0.1, 0.2, 0.0]), np.array([1.0, 0.0, 0.0]))
    assert pe[0] == pytest.approx(10.0) and np.isnan(pe[1]) and np.isnan(pe[2])


def test_normalised_error_is_relative_to_the_peak_so_far():
    cfg = config(error_floor=[1e-3, 1e-3])
    ident = Identifier(cfg)
    ident.update(0, [0.0, 0.0], [0.0])
    est = ident.update(10_000_000, [0.5, 0.0], [0.0])
    assert np.all(np.isfinite(est.normalized_error))
    assert est.normalized_error[0] == pytest.approx(100 * est.e[0] / 0.5)
    assert est.normalized_error[1] == pytest.approx(100 * est.e[1] / 1e-3)


# ----------------------------------------------------------------- validation
@pytest.mark.parametrize('change, message', [
    (dict(Gamma=np.array([[1.0, -1.0], [0.0, 0.0]])), r'Gamma: expected every gain >= 0, got '
                                                      r'Gamma\[0\]\[1\] = -1.0'),
    (dict(Lambda=np.array([[1.0], [np.nan]])), r'Lambda: expected finite values'),
    (dict(P=np.array([[1.0, 2.0], [2.0, 1.0]])), r'P: expected positive definite'),
    (dict(P=np.array([[1.0, 0.5], [0.0, 1.0]])), r'P: expected a symmetric matrix'),
    (dict(C=np.eye(2)), r'C: expected negative definite'),
    (dict(C=np.array([[-1.0, 0.0], [9.0, -1.0]]), P=np.diag([1.0, 30.0])),
     r'Q = -\(C\^T P \+ P C\) positive definite'),
    (dict(G0=np.zeros((3, 3))), r'G0: expected shape 2 x 2'),
    (dict(Lambda=np.zeros((2, 2))), r'Lambda: expected shape 2 x 1'),
    (dict(integrator='euler'), r"integrator: expected one of \[.hamming., .hpcg., .rk4.\], got 'euler'"),
    (dict(vary=('g31',)), r"element 'g31': outside G \(2 x 2\)"),
    (dict(vary=('g11',), Gamma=np.zeros((2, 2))), r'vary: g11 is listed as varying but its gain'),
    (dict(error_floor=[1.0]), r'error_floor: expected 2 finite values > 0'),
], ids=['negative_gamma', 'nan_lambda', 'P_indefinite', 'P_asymmetric', 'C_positive',
        'Q_indefinite', 'G0_shape', 'Lambda_shape', 'integrator', 'vary_outside', 'vary_zero_gain',
        'floor_length'])
def test_invalid_config_names_the_field(change, message):
    with pytest.raises(ConfigError, match=message):
        config(**change)


@pytest.mark.parametrize('kw, message', [
    (dict(lower=(0.0, 5.0, 5.0), values=(1.0, 2.0, 3.0)), 'strictly increasing'),
    (dict(lower=(1.0,), values=(1.0,)), 'first band to start at 0.0'),
    (dict(lower=(0.0, 1.0), values=(1.0,)), 'same non-zero length'),
    (dict(lower=(0.0,), values=(-1.0,)), r'values: expected finite values >= 0'),
    (dict(key='y1'), r'key: expected x<j> or u<j>'),
], ids=['not_increasing', 'not_from_zero', 'lengths', 'negative', 'bad_key'])
def test_invalid_schedule_names_the_field(kw, message):
    base = dict(element='gamma_11', key='x1', lower=(0.0, 5.0), values=(0.1, 0.01))
    base.update(kw)
    with pytest.raises(ConfigError, match=message):
        Schedule(**base)


def test_schedule_bands_follow_table_2():
    """Table 2's gamma_11: 0.1 below |x1| = 5, 0.01 to 20, 0.001 to 50, 0.0001 above."""
    s = Schedule(element='gamma_11', key='x1', lower=(0.0, 5.0, 20.0, 50.0),
                 values=(0.1, 0.01, 0.001, 0.0001))
    assert [s.value(v) for v in (0.0, 4.99, 5.0, 19.9, 20.0, 49.0, 50.0, 1e3)] == [
        0.1, 0.1, 0.01, 0.01, 0.001, 0.001, 0.0001, 0.0001]
    cfg = config(schedules=(s,))
    gamma, _ = cfg.gains(np.array([-30.0, 0.0]), np.array([0.0]))   # magnitude: |-30| = 30
    assert gamma[0, 0] == 0.001 and gamma[1, 1] == 20.0
