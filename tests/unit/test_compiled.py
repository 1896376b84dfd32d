"""The compiled kernels (core.compiled, numba, optional) against the numpy reference path.

The kernels sum matrix-vector products in loop order, numpy in its BLAS kernel's order, so
the two differ in the last bits; each bound below is what the difference is on these runs
with margin, against the range of the quantity. A wrong kernel (a sign, an index, a missed
term) differs at the size of the quantity itself.
"""

import numpy as np
import pytest

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.laws import LawConfig

pytest.importorskip('numba')

FIELDS = ('e', 'y', 'x_linear', 'G', 'H', 'percent_error', 'normalized_error',
          'normalized_error_linear', 'lyapunov')


def stream(N, n, m, seed=0, dt=0.01):
    rng = np.random.default_rng(seed)
    t_ns = np.arange(N, dtype=np.int64) * dt_ns(dt)
    t = seconds(t_ns)
    X = np.sin(np.outer(t, rng.uniform(0.3, 3.0, n)) + rng.uniform(0, 6, n))
    U = np.cos(np.outer(t, rng.uniform(0.3, 3.0, m)) + rng.uniform(0, 6, m))
    X[0, 0] = 0.0      # a percent error undefined (NaN) on both paths
    return t_ns, X, U


def assert_close(a, b, rel):
    """Every field within ``rel`` of its range; NaN where NaN."""
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert np.array_equal(np.isnan(x), np.isnan(y)), f
        ok = ~np.isnan(x)
        scale = max(np.abs(x[ok]).max(), 1e-300)
        assert np.abs(x[ok] - y[ok]).max() <= rel * scale, (f, np.abs(x[ok] - y[ok]).max() / scale)


@pytest.mark.parametrize('integrator', ['rk4', 'hamming', 'hpcg'])
def test_compiled_is_the_numpy_path_to_rounding(integrator):
    n, m = 3, 2
    rng = np.random.default_rng(4)
    cfg = IdentifierConfig(C=-4.0 * np.eye(n), P=np.diag([1.0, 2.0, 0.5]),
                           Gamma=rng.uniform(1, 30, (n, n)), Lambda=rng.uniform(1, 30, (n, m)),
                           G0=rng.normal(size=(n, n)), H0=rng.normal(size=(n, m)),
                           integrator=integrator, dt=0.01)
    # (hpcg takes many sub-steps at these gains: a shorter run)
    t_ns, X, U = stream(200 if integrator == 'hpcg' else 1500, n, m)
    ref = Identifier(cfg, compiled=False).run(t_ns, X, U)
    fast = Identifier(cfg, compiled=True).run(t_ns, X, U)
    # hpcg halves and doubles its sub-step on an error estimate of these roundings
    assert_close(ref, fast, 1e-10 if integrator == 'hpcg' else 1e-12)
    # not the same numbers by accident: the coefficients moved away from G0
    assert np.abs(ref.G[-1] - cfg.G0).max() > 0.05


def test_compiled_on_the_ebf_stol_sinusoid():
    """Table 2's gains (Gamma P up to 1e7) amplify rounding; still far below the
    identification error (1e-4 of V's range)."""
    from ebf_identifier.core.simulate import simulate_plant
    from ebf_identifier.scenario_io import load_scenario
    sc = load_scenario('ebf_sinusoid').with_parameters(**{'simulation.duration': 10.0})
    s = simulate_plant(sc)
    ref = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=False).run(s['t_ns'], s['x'],
                                                                       s['u'])
    fast = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=True).run(s['t_ns'], s['x'],
                                                                       s['u'])
    for f, rel in (('G', 1e-8), ('H', 0.0), ('y', 1e-10), ('x_linear', 1e-13)):
        a, b = getattr(ref, f), getattr(fast, f)
        assert np.abs(a - b).max() <= rel * np.abs(a).max(), f
    assert np.abs(ref.e - fast.e).max() < 1e-6 * np.abs(ref.e).max() + 1e-12


def test_a_robust_law_keeps_the_numpy_code():
    n, m = 2, 1
    cfg = IdentifierConfig(C=-5.0 * np.eye(n), P=np.eye(n), Gamma=np.full((n, n), 20.0),
                           Lambda=np.full((n, m), 20.0), G0=np.zeros((n, n)),
                           H0=np.zeros((n, m)), integrator='hamming', dt=0.01,
                           law=LawConfig(leakage='sigma', leakage_rate=0.5))
    t_ns, X, U = stream(300, n, m, seed=1)
    ref = Identifier(cfg, compiled=False).run(t_ns, X, U)
    fast = Identifier(cfg, compiled=True).run(t_ns, X, U)
    for f in ('G', 'H', 'y', 'e'):
        assert np.array_equal(getattr(ref, f), getattr(fast, f)), f
