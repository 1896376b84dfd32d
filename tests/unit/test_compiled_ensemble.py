"""The compiled ensemble kernels (core.compiled_ensemble, numba, optional).

A compiled member sums its matrix-vector products in loop order, as the compiled single
identifier's kernels (core.compiled) do, and evaluates the same element-wise expressions:
so it is that identifier bit for bit, and differs from the numpy ensemble (and the numpy
single) in the last bits only. A wrong kernel (a sign, an index, a missed term, a member
given another's gains) differs at the size of the quantity itself.
"""

import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.ensemble import Ensemble
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.laws import LawConfig

pytest.importorskip('numba')

FIELDS = ('e', 'y', 'x_linear', 'G', 'H')
DT = 0.01


def stream(N, n, m, seed=0):
    rng = np.random.default_rng(seed)
    t_ns = np.arange(N, dtype=np.int64) * dt_ns(DT)
    t = seconds(t_ns)
    X = np.sin(np.outer(t, rng.uniform(0.3, 3.0, n)) + rng.uniform(0, 6, n))
    U = np.cos(np.outer(t, rng.uniform(0.3, 3.0, m)) + rng.uniform(0, 6, m))
    return t_ns, X, U


def members(n, m, K, seed=2):
    """K members with their own gains, C, P, G0 and H0 (dense P: every term of P e counts)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(K):
        Q = rng.normal(size=(n, n))
        out.append({'Gamma': 10.0 ** rng.uniform(0, 1.5, (n, n)),
                    'Lambda': 10.0 ** rng.uniform(0, 1.5, (n, m)),
                    'C': -np.diag(rng.uniform(2.0, 8.0, n)), 'P': np.eye(n) + 0.1 * Q @ Q.T,
                    'G0': rng.normal(size=(n, n)), 'H0': rng.normal(size=(n, m))})
    return out


def base(n=3, m=2, **kw):
    return IdentifierConfig(**{'C': -4.0 * np.eye(n), 'P': np.eye(n),
                               'Gamma': np.full((n, n), 10.0), 'Lambda': np.full((n, m), 10.0),
                               'G0': np.zeros((n, n)), 'H0': np.zeros((n, m)),
                               'dt_ns': dt_ns(DT)} | kw)


@pytest.mark.parametrize('integrator', ['rk4', 'hamming'])
def test_compiled_members_are_the_compiled_singles_and_the_numpy_path_to_rounding(integrator):
    n, m = 3, 2
    cfg = base(n, m, integrator=integrator)
    over = members(n, m, 5)
    # a member that diverges: the guard resets it alone (its Hamming history restarts)
    over.append({'Gamma': np.full((n, n), 1e7), 'Lambda': np.full((n, m), 1e7)})
    cfg = cfg.replace(bound=50.0, x_max=10.0, checkpoint_interval=20)
    t_ns, X, U = stream(600, n, m)
    A = np.diag([-1.0, -2.0, -0.5])
    fast_ens = Ensemble.from_overrides(cfg, over, A=A, compiled=True)
    assert fast_ens.kernels is not None
    fast = fast_ens.run(t_ns, X, U, keep=FIELDS)
    ref = Ensemble.from_overrides(cfg, over, A=A, compiled=False).run(t_ns, X, U, keep=FIELDS)
    assert fast.diverged.tolist() == [False] * 5 + [True]
    assert np.array_equal(fast.divergences, ref.divergences)
    for k, c in enumerate(fast_ens.configs):
        single = Identifier(c, A=A, compiled=True).run(t_ns, X, U)
        for f in FIELDS:
            assert np.array_equal(fast.history[f][k], getattr(single, f)), (k, f)
        assert fast.last_divergence[k] == ref.last_divergence[k]
    calm = slice(0, 5)
    for f in FIELDS:
        a, b = ref.history[f][calm], fast.history[f][calm]
        # e = y - x: its rounding is that of y
        scale = np.abs(ref.history['y' if f == 'e' else f][calm]).max()
        assert np.abs(a - b).max() <= 1e-12 * scale, (f, np.abs(a - b).max() / scale)
    # not the same numbers by accident: the members moved apart, away from G0
    assert np.abs(fast.G[0] - over[0]['G0']).max() > 0.05
    assert len({tuple(g.ravel()) for g in fast.G[calm]}) == 5


def test_compiled_on_the_ebf_stol_with_schedules():
    """Table 2's schedules and gains (Gamma P up to 1e7, which amplify rounding), per
    member A and B: the compiled singles exactly, the numpy path far below e."""
    from ebf_identifier.core.simulate import simulate_plant
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('ebf_sinusoid').with_parameters(   # the file identifies with hpcg
        **{'simulation.duration': 3.0, 'identifier.integrator': 'hamming'})
    s = simulate_plant(sc)
    cfg = sc.identifier
    over = [{}, {'Gamma': cfg.Gamma * 3.0}, {'Lambda': cfg.Lambda * 0.2}]
    A = np.stack([sc.A, 1.1 * sc.A, sc.A])
    B = np.stack([sc.B, sc.B, 0.9 * sc.B])
    ens = Ensemble.from_overrides(cfg, over, A=A, B=B, compiled=True)
    fast = ens.run(s['t_ns'], s['x'], s['u'], keep=FIELDS)
    ref = Ensemble.from_overrides(cfg, over, A=A, B=B, compiled=False).run(
        s['t_ns'], s['x'], s['u'], keep=FIELDS)
    for k, c in enumerate(ens.configs):
        single = Identifier(c, A=A[k], B=B[k], compiled=True).run(s['t_ns'], s['x'], s['u'])
        for f in FIELDS:
            assert np.array_equal(fast.history[f][k], getattr(single, f)), (k, f)
    for f, rel in (('G', 1e-8), ('H', 1e-12), ('y', 1e-10), ('x_linear', 1e-13)):
        a, b = ref.history[f], fast.history[f]
        assert np.abs(a - b).max() <= rel * np.abs(a).max(), f
    assert np.abs(ref.history['e'] - fast.history['e']).max() < 1e-6 * np.abs(
        ref.history['e']).max() + 1e-12
    assert not np.array_equal(ref.history['x_linear'][1], ref.history['x_linear'][0])


def test_a_member_with_a_robust_law_keeps_the_numpy_code():
    cfg = base(2, 1, integrator='hamming')
    over = [{}, {'law': LawConfig(leakage='sigma', leakage_rate=0.5)}]
    t_ns, X, U = stream(200, 2, 1, seed=1)
    ens = Ensemble.from_overrides(cfg, over, compiled=True)
    assert ens.kernels is None
    a = ens.run(t_ns, X, U, keep=FIELDS)
    b = Ensemble.from_overrides(cfg, over, compiled=False).run(t_ns, X, U, keep=FIELDS)
    for f in FIELDS:
        assert np.array_equal(a.history[f], b.history[f]), f


def test_the_numpy_ensemble_imports_no_numba():
    code = ('import sys; import numpy as np; '
            'from ebf_identifier.core.config import IdentifierConfig; '
            'from ebf_identifier.core.ensemble import Ensemble; '
            "c = IdentifierConfig(C=-np.eye(1), P=np.eye(1), Gamma=np.ones((1, 1)), "
            "Lambda=np.ones((1, 1)), G0=np.zeros((1, 1)), H0=np.zeros((1, 1)), dt_ns=10**7); "
            'e = Ensemble([c, c]); '
            "e.run(np.arange(5) * 10**7, np.ones((5, 1)), np.ones((5, 1))); "
            "print(e.kernels is None, 'numba' in sys.modules, "
            "'ebf_identifier.core.compiled_ensemble' in sys.modules)")
    env = {k: v for k, v in __import__('os').environ.items() if k != 'EBF_COMPILED'}
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=env, check=True, timeout=120)
    assert out.stdout.split() == ['True', 'False', 'False']
