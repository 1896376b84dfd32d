"""The compiled kernels (core.compiled, numba, optional) against the numpy reference path:
the sampled update, and the joint run's plant, program, gains, joint right-hand side and
whole loop (simulate.run_joint).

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

pytest.importorskip('numba', reason='numba (optional) is not installed: no compiled path to '
                    'compare with the numpy reference')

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
                           integrator=integrator, dt_ns=dt_ns(0.01))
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
    from ebf_identifier.io.scenario_file import load_scenario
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
                           H0=np.zeros((n, m)), integrator='hamming', dt_ns=dt_ns(0.01),
                           law=LawConfig(leakage='sigma', leakage_rate=0.5))
    t_ns, X, U = stream(300, n, m, seed=1)
    ref = Identifier(cfg, compiled=False).run(t_ns, X, U)
    fast = Identifier(cfg, compiled=True).run(t_ns, X, U)
    for f in ('G', 'H', 'y', 'e'):
        assert np.array_equal(getattr(ref, f), getattr(fast, f)), f


# ---------------------------------------------------------------------------- joint run
def _kernels():
    from ebf_identifier.core.compiled import kernels
    return kernels()


PLANTS = [('spring', {'eps1': 0.2, 'eps2': 0.3}), ('spring', {}),
          ('ebf_stol', {}), ('ebf_stol', {'thrust_input': 'CT', 'pitch_sign': 'U'})]


@pytest.mark.parametrize('name,params', PLANTS, ids=['spring-eps', 'spring', 'ebf-T-S',
                                                     'ebf-CT-U'])
def test_compiled_plant_rhs_is_the_numpy_model(name, params):
    from ebf_identifier.core.compiled import plant_parameters
    from ebf_identifier.core.plants import make_plant
    plant = make_plant(name, **params)
    pp = plant_parameters(plant)
    rng = np.random.default_rng(7)
    scale_x = np.array([40.0, 0.1, 0.1, 0.1])[:plant.n] if name == 'ebf_stol' else np.ones(2)
    scale_u = np.array([0.2, 3.0, 10.0])[:plant.m] if name == 'ebf_stol' else np.ones(1)
    worst = 0.0
    for _ in range(200):
        x = plant.x_ref + scale_x * rng.uniform(-1, 1, plant.n)
        u = plant.u_ref + scale_u * rng.uniform(-1, 1, plant.m)
        ref = plant.f(0.0, x, u)
        got = _kernels().plant_f(pp, x, u, np.empty(plant.n))
        worst = max(worst, float(np.max(np.abs(got - ref) / (np.abs(ref) + 1e-300))))
        # a wrong coefficient, sign or index is wrong at the size of the terms
    assert worst <= 1e-13, worst


@pytest.mark.parametrize('kind,params', [
    ('hold', {}), ('step', {'amplitude': 0.4, 't0': 1.5}),
    ('ramp', {'amplitude': [0.1, -2.0, 3.0], 'ramp_time': 10.0}),
    ('sinusoid', {'amplitude': 0.1, 'period': 20.0, 'index': 1, 'cycles': 2}),
    ('sinusoid', {'amplitude': [0.1, 0.2, -0.3], 'period': 7.0}),
    ('transition', {'u_target': [0.25, -11.3, 45.0], 'ramp_time': 50.0})],
    ids=['hold', 'step', 'ramp', 'sinusoid-cycles', 'sinusoid-vector', 'transition'])
def test_compiled_program_is_the_numpy_program(kind, params):
    from ebf_identifier.core.compiled import program_parameters
    from ebf_identifier.core.programs import make_program
    program = make_program(kind, u_ref=np.array([0.5399, -3.976, 49.97]), **params)
    qq = program_parameters(program)
    for t in np.r_[-1.0, 0.0, np.linspace(0.0, 60.0, 601), 1.5, 40.0, 14.0, 80.0]:
        ref = program.u(t)
        got = _kernels().program_u(qq, t, np.empty(3))
        assert np.allclose(got, ref, rtol=1e-15, atol=1e-15), (t, got, ref)


def test_compiled_gains_are_the_schedules_of_table_2():
    from ebf_identifier.core.compiled import schedule_tables
    from ebf_identifier.io.scenario_file import load_scenario
    cfg = load_scenario('ebf_sinusoid').identifier
    rows, bands = schedule_tables(cfg)
    assert len(rows) == 9
    base = np.hstack((cfg.gamma_base, cfg.lambda_base))
    rng = np.random.default_rng(3)
    seen = set()
    for k in range(400):
        # magnitudes across every band, and exactly on a bound
        x = rng.choice([-1, 1], 4) * rng.uniform(0, 1, 4) ** 3 * np.array([80.0, 0.1, 0.1, 0.1])
        u = rng.choice([-1, 1], 3) * rng.uniform(0, 1, 3) ** 3 * np.array([0.3, 5.0, 5.0])
        if k == 0:
            x[:] = [5.0, 0.015, 0.0, 0.04]
        gamma, lam = cfg.gains(x, u)
        got = _kernels().gains(rows, bands, base, np.concatenate((x, u)), 4, np.empty((4, 7)))
        assert np.array_equal(got, np.hstack((gamma, lam))), (x, u)
        seen.add(got.tobytes())
    assert len(seen) > 10      # many band combinations met, not one


def test_compiled_joint_rhs_is_plant_and_identifier():
    """The joint right-hand side (what solve_ivp integrates in bench_core.py)."""
    from ebf_identifier.core.compiled import joint_system
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('ebf_sinusoid')
    plant = sc.make_plant()
    program = sc.make_program(plant)
    ident = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=False)
    cfg = ident.config
    gamma, lam = cfg.gains(np.zeros(4), np.zeros(3))
    sysp = joint_system(plant, program)
    mats = np.hstack((cfg.C, cfg.P, sc.A, sc.B))
    rng = np.random.default_rng(5)
    for t in (0.0, 3.3, 17.0):
        z = np.concatenate([plant.x_ref + rng.normal(0, 0.05, 4) * [100, 1, 1, 1],
                            rng.normal(0, 0.1, 4), cfg.G0.ravel() + rng.normal(0, 0.1, 16),
                            cfg.H0.ravel() + rng.normal(0, 0.1, 12), rng.normal(0, 0.1, 4)])
        u_abs = program.u(t)
        ref = np.concatenate([plant.f(t, z[:4], u_abs),
                              ident.rhs(z[4:], z[:4] - plant.x_ref, u_abs - plant.u_ref,
                                        gamma, lam)])
        got = _kernels().joint_f(t, z, sysp, np.hstack((gamma, lam)), mats, np.empty_like(z))
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


JOINT = [('ebf_sinusoid', {'identifier.integrator': 'hamming'},   # the file: hpcg (issue 27)
          {'G': 1e-9, 'y': 1e-12, 'e': 1e-9}),
         ('ebf_sinusoid', {'identifier.integrator': 'rk4'}, {'G': 1e-9, 'y': 1e-12, 'e': 1e-9}),
         ('spring_stiffness_damping_ramp', {}, {'G': 1e-12, 'y': 1e-12, 'e': 1e-10}),
         ('spring_stiffness_input_step', {}, {'G': 1e-12, 'y': 1e-12, 'e': 1e-10})]


@pytest.mark.parametrize('name,changes,rel', JOINT,
                         ids=['ebf-hamming', 'ebf-rk4', 'spring-ramp-rk4', 'spring-step-rk4'])
def test_compiled_joint_run_is_the_numpy_run(name, changes, rel, monkeypatch):
    """The whole compiled loop (plant, program, Table 2's schedules, identifier, RK4 or
    Hamming started by RK4) against the numpy loop, every field of every estimate."""
    from ebf_identifier.core import simulate
    from ebf_identifier.core.estimate import FIELDS
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario(name).with_parameters(**{'simulation.duration': 10.0, **changes})
    calls = []
    real = simulate.joint_run
    monkeypatch.setattr(simulate, 'joint_run', lambda *a: calls.append(1) or real(*a))
    ref = simulate.run_joint(sc, compiled=False)
    assert not calls
    fast = simulate.run_joint(sc, compiled=True)
    assert calls == [1]
    for f in ['x', 'u'] + [spec.name for spec in FIELDS]:
        a, b = np.asarray(getattr(ref, f), float), np.asarray(getattr(fast, f), float)
        assert a.shape == b.shape, f
        assert np.array_equal(np.isnan(a), np.isnan(b)), f
        ok = ~np.isnan(a)
        scale = max(np.abs(a[ok]).max(), 1e-300) if ok.any() else 1.0
        # e, and what is made of it, is the small difference of y and x: against y's range
        if f in ('e', 'e_linear', 'percent_error', 'percent_error_linear', 'normalized_error',
                 'normalized_error_linear', 'lyapunov'):
            tol = rel['e'] * scale if f != 'e' else rel['e'] * np.abs(ref.y).max()
            tol = max(tol, rel['e'] * scale)
        else:
            tol = rel.get(f, 1e-12) * scale
        assert np.abs(a[ok] - b[ok]).max() <= tol, (f, np.abs(a[ok] - b[ok]).max() / scale)
    # the coefficients moved: the comparison is not of two idle runs
    assert np.abs(ref.G[-1] - ref.G[0]).max() > 0.03


@pytest.mark.parametrize('changes', [{'identifier.integrator': 'hpcg'},
                                     {'identifier.law.leakage.kind': 'sigma',
                                      'identifier.law.leakage.rate': 0.1}],
                         ids=['hpcg', 'robust-law'])
def test_compiled_joint_run_keeps_the_numpy_loop_where_the_kernel_does_not_apply(
        changes, monkeypatch):
    from ebf_identifier.core import simulate
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('spring_stiffness_ramp').with_parameters(
        **{'simulation.duration': 2.0, **changes})
    monkeypatch.setattr(simulate, 'joint_run', lambda *a: pytest.fail('kernel used'))
    ref, fast = simulate.run_joint(sc, compiled=False), simulate.run_joint(sc, compiled=True)
    assert np.array_equal(ref.G, fast.G) and np.array_equal(ref.y, fast.y)


def test_compiled_update_looks_up_the_gains_of_the_schedules():
    """The compiled update finds Table 2's bands by a kernel: the gains in force at every
    sample are the configuration's, also after a run-time change of a schedule."""
    from ebf_identifier.core.schedule import Schedule
    from ebf_identifier.core.simulate import simulate_plant
    from ebf_identifier.io.scenario_file import load_scenario
    sc = load_scenario('ebf_sinusoid').with_parameters(**{'simulation.duration': 6.0})
    s = simulate_plant(sc)
    t_ns, X, U = s['t_ns'], s['x'], s['u']
    new = sc.identifier.replace(schedules=[
        Schedule(element='gamma_11', key='x1', lower=[0.0, 1.0, 2.0, 3.0, 4.0],
                 values=[0.2, 0.1, 0.05, 0.02, 0.01])])
    runs = []
    for compiled in (False, True):
        ident = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=compiled)
        first = ident.run(t_ns[:300], X[:300], U[:300])
        ident.set_config(new)
        runs.append((first, ident.run(t_ns[300:], X[300:], U[300:])))
    for ref, fast in zip(*runs):
        assert np.array_equal(ref.gamma, fast.gamma) and np.array_equal(ref.lam, fast.lam)
    # the schedules switched bands, and the change took effect
    ref = runs[0]
    assert len({g.tobytes() for g in ref[1].gamma}) > 1
    assert {g.tobytes() for g in ref[1].gamma} - {g.tobytes() for g in ref[0].gamma}


@pytest.mark.parametrize('on_divergence', ['last', 'initial'])
def test_compiled_update_guards_a_runaway_as_numpy_does(on_divergence):
    """Gains far too high make the identifier run away: the guard trips at the same samples
    on both paths and puts back the same G, H (the outputs made before the guard's test are
    made again from the state it restores)."""
    n, m = 2, 1
    cfg = IdentifierConfig(C=-2.0 * np.eye(n), P=np.eye(n), Gamma=np.full((n, n), 3e4),
                           Lambda=np.full((n, m), 3e4), G0=np.zeros((n, n)),
                           H0=np.zeros((n, m)), integrator='hamming', dt_ns=dt_ns(0.01),
                           bound=50.0, on_divergence=on_divergence, checkpoint_interval=20)
    t_ns, X, U = stream(600, n, m, seed=2)
    X, U = 3.0 * X, 3.0 * U
    ref_id, fast_id = Identifier(cfg, compiled=False), Identifier(cfg, compiled=True)
    ref, fast = ref_id.run(t_ns, X, U), fast_id.run(t_ns, X, U)
    assert ref_id.divergences > 2
    assert fast_id.divergences == ref_id.divergences
    assert fast_id.last_divergence[0] == ref_id.last_divergence[0]
    assert np.all(np.abs(fast.G) <= cfg.bound) and np.all(np.isfinite(fast.y))
    assert np.abs(ref.G - fast.G).max() <= 1e-9 * np.abs(ref.G).max()
    assert np.abs(ref.e - fast.e).max() <= 1e-9 * np.abs(ref.y).max()
