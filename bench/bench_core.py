"""Benchmark of the numpy core (and its optional compiled kernels) against scipy's solve_ivp.

Prints ratios against baselines measured in the same run (the machines are shared and noisy,
so only ratios mean something; the load average is printed):

1. the sampled update for n = 4, m = 3 (the EBF/STOL identifier): median microseconds per
   sample of ``Identifier.update`` (Hamming; the least of 5 alternating runs), on the numpy
   reference path and with the compiled kernels (``compiled=True``, numba; skipped without
   it), against the goal of 20 us, and against solve_ivp(RK45) integrating the same
   identifier ODE across the same sample intervals at a tolerance that reaches the same
   accuracy; and once more with the scenario as shipped, whose Table 2 schedules are
   evaluated at every sample;
2. a whole 100 s EBF/STOL joint run (plant + identifier + linear model, one ODE) with the
   project's fixed-step Hamming, ``run_joint`` on the numpy path and compiled (one kernel
   for the whole loop), against solve_ivp(RK45) at the tolerance that reaches the same
   accuracy, on two right-hand sides of the same ODE: the numpy one (the plant's ``f`` and
   the identifier's ``rhs``: the reference ODE) and the compiled joint one
   (``compiled.kernels().joint_f``: the fastest there is). The goal (3 times faster than
   RK45 at equal accuracy) is judged against RK45 on the compiled rhs: the same function,
   the other integrator, so that the ratio measures the integration and not numpy's call
   overhead; the ratio against RK45 on the numpy reference ODE is printed beside it.

Whole runs are timed in process CPU time (``time.process_time``, best of 3; 2 for RK45 on
the numpy rhs, which takes seconds), which a busy shared machine distorts less than wall
time; the per-sample update is the median of wall times of single calls.

Accuracy is measured against DOP853 at rtol 1e-12 on the same ODE. To make "the same ODE"
exact, the gain schedules are frozen here (they switch gains at step boundaries, which an
adaptive solver would not see at the same instants): each scheduled gain of Table 2 is fixed
at the value of the band its signal reaches at its peak in this run.

Run: ``tools/env.sh python bench/bench_core.py``.
"""

import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario
import benchdoc

GOAL_US = 20.0
#: rounds of the per-sample timing (the least median of them is printed)
ROUNDS = 5


def compiled_available() -> bool:
    try:
        from ebf_identifier.core.compiled import kernels
        kernels()
        return True
    except ImportError:
        return False


def scenario(duration):
    """EBF sinusoid with every scheduled gain fixed at the band its signal peaks in."""
    from ebf_identifier.core.scenario import from_parameters
    base = load_scenario('ebf_sinusoid').with_parameters(**{'simulation.duration': duration})
    s = simulate_plant(base)
    cfg = base.identifier
    peak_x, peak_u = np.abs(s['x']).max(axis=0), np.abs(s['u']).max(axis=0)
    gamma, lam = cfg.gains(peak_x, peak_u)
    flat = {k: v for k, v in base.parameters.items() if not k.startswith('identifier.schedule.')}
    flat.update({'identifier.schedules': [], 'identifier.Gamma': gamma.ravel().tolist(),
                 'identifier.Lambda': lam.ravel().tolist()})
    return from_parameters(flat)


def max_err(a, b):
    return float(np.max(np.abs(a - b) / (np.abs(b).max(axis=0) + 1e-300)))


def per_sample_update(sc, t, X, U, compiled, repeats=3):
    """Median us per sample of Identifier.update (the least of ``repeats`` runs, each with a
    fresh identifier: the one least disturbed by other work), and the states it produced."""
    if compiled:
        # the kernels' first call compiles them or loads them from numba's cache: not timed
        Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=True).run(t[:8], X[:8], U[:8])
    medians = []
    for _ in range(repeats):
        ident = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=compiled)
        per, states = [], []
        for k in range(len(t)):
            t0 = time.perf_counter()
            est = ident.update(t[k], X[k], U[k])
            per.append(time.perf_counter() - t0)
            states.append(np.concatenate([est.y, est.G.ravel(), est.H.ravel()]))
        medians.append(np.median(per) * 1e6)
    return float(min(medians)), np.array(states)


def bench_sampled(duration=20.0, compiled=False):
    sc = scenario(duration)
    s = simulate_plant(sc)
    t, X, U = s['t_ns'], s['x'], s['u']
    shipped = load_scenario('ebf_sinusoid').with_parameters(
        **{'simulation.duration': duration})
    # rounds of one run of each variant, alternating, so that a burst of other work on the
    # shared machine slows one round of all of them rather than every run of one
    ours_us, ours = {}, {}
    for _ in range(ROUNDS):
        for c in (False, True) if compiled else (False,):
            for name, case in (('frozen', sc), ('shipped', shipped)):
                us, states = per_sample_update(case, t, X, U, c, repeats=1)
                key = c if name == 'frozen' else ('shipped', c)
                ours_us[key] = min(ours_us.get(key, us), us)
                if name == 'frozen':
                    ours[c] = states

    # the same ODE for scipy: identifier RHS with x, u linear between samples
    ref_ident = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=False)
    gamma, lam = ref_ident.config.gains(X[0], U[0])
    n, m = 4, 3
    z0 = np.concatenate([X[0], ref_ident.config.G0.ravel(), ref_ident.config.H0.ravel(), X[0]])
    dt = sc.dt

    def rhs(tau, z):
        a = min(max(tau / dt, 0.0), len(t) - 1.0)
        k = min(int(a), len(t) - 2)
        w = a - k
        x = X[k] + w * (X[k + 1] - X[k])
        u = U[k] + w * (U[k + 1] - U[k])
        return ref_ident.rhs(z, x, u, gamma, lam)

    def solve(method, rtol, atol):
        sol = solve_ivp(rhs, (0.0, t[-1] / 1e9), z0, method=method, t_eval=t / 1e9, rtol=rtol,
                        atol=atol)
        return sol.y.T[:, :n + n * n + n * m]

    ref = solve('DOP853', 1e-12, 1e-14)
    our_err = max_err(ours[False], ref)
    chosen = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        if max_err(solve('RK45', rtol, rtol * 1e-3), ref) <= our_err:
            chosen = rtol
            break
    t0 = time.process_time()
    solve('RK45', chosen or 1e-11, (chosen or 1e-11) * 1e-3)
    rk45_us = (time.process_time() - t0) / len(t) * 1e6
    diff = max_err(ours[True], ours[False]) if True in ours else None
    return ours_us, rk45_us, our_err, chosen, diff


def best_cpu(fn, repeats):
    """The least process CPU time of ``repeats`` calls of ``fn``, and its last result."""
    best = None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        spent = time.process_time() - t0
        best = spent if best is None else min(best, spent)
    return best, out


def bench_joint(duration=100.0, compiled=False):
    """Our joint runs (numpy, compiled) and solve_ivp RK45 on the numpy joint rhs and on the
    compiled one, at the tolerance where RK45 is as accurate as ours."""
    sc = scenario(duration)
    plant = sc.make_plant()
    program = sc.make_program(plant)
    ident = Identifier(sc.identifier, A=sc.A, B=sc.B, compiled=False)
    cfg = ident.config
    gamma, lam = cfg.gains(np.zeros(4), np.zeros(3))
    x_ref, u_ref = plant.x_ref, plant.u_ref
    n = 4

    def numpy_rhs(tau, z):
        u_abs = program.u(tau)
        dz = np.empty_like(z)
        dz[:n] = plant.f(tau, z[:n], u_abs)
        dz[n:] = ident.rhs(z[n:], z[:n] - x_ref, u_abs - u_ref, gamma, lam)
        return dz

    rhs = {'numpy': numpy_rhs}
    if compiled:
        from ebf_identifier.core.compiled import joint_system
        from ebf_identifier.core.compiled import kernels
        k = kernels()
        sysp = joint_system(plant, program)
        gl = np.hstack((gamma, lam))
        mats = np.hstack((cfg.C, cfg.P, sc.A, sc.B))

        def compiled_rhs(tau, z):
            return k.joint_f(tau, z, sysp, gl, mats, np.empty_like(z))
        rhs['compiled'] = compiled_rhs
    fastest = rhs['compiled' if compiled else 'numpy']
    z0 = np.concatenate([x_ref, np.zeros(4), cfg.G0.ravel(), cfg.H0.ravel(), np.zeros(4)])
    t_eval = seconds(sample_time_ns(np.arange(sc.samples_total), dt_ns(sc.dt)))

    def solve(fun, method, rtol, atol):
        sol = solve_ivp(fun, (0.0, t_eval[-1]), z0, method=method, t_eval=t_eval, rtol=rtol,
                        atol=atol)
        return sol.y.T

    # the yardstick: DOP853 at rtol 1e-12 (on the fastest rhs: the same ODE)
    ref = solve(fastest, 'DOP853', 1e-12, 1e-14)
    out, timed, states = {}, {}, {}
    for c in (False, True) if compiled else (False,):
        if c:
            run_joint(sc.with_parameters(**{'simulation.duration': 0.1}), compiled=True)
        ours_s, hist = best_cpu(lambda: run_joint(sc, compiled=c), 3)
        ours = np.concatenate([hist.x + x_ref, hist.y, hist.G.reshape(len(t_eval), -1),
                               hist.H.reshape(len(t_eval), -1)], axis=1)
        our_err = max_err(ours, ref[:, :ours.shape[1]])
        chosen = None
        for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
            got = solve(fastest, 'RK45', rtol, rtol * 1e-3)[:, :ours.shape[1]]
            if max_err(got, ref[:, :ours.shape[1]]) <= our_err:
                chosen = rtol
                break
        rtol = chosen or 1e-10
        for name, fun in rhs.items():
            if (name, rtol) not in timed:
                timed[name, rtol] = best_cpu(lambda: solve(fun, 'RK45', rtol, rtol * 1e-3),
                                             2 if name == 'numpy' else 3)[0]
        out[c] = ours_s, {name: timed[name, rtol] for name in rhs}, our_err, chosen
        states[c] = ours
    diff = max_err(states[True], states[False]) if compiled else None
    return out, diff


def main():
    compiled = compiled_available()
    print(f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; compiled kernels '
          f'(numba): {"yes" if compiled else "not installed"}')
    ours_us, rk45_us, err, rtol, diff = bench_sampled(compiled=compiled)
    print('sampled update, EBF/STOL n = 4, m = 3 (Hamming, dt = 0.01 s, 20 s of samples)')
    for c, us in ours_us.items():
        if isinstance(c, tuple):
            continue
        name = 'compiled' if c else 'numpy'
        print(f'  Identifier.update ({name:8s}) median {us:7.1f} us/sample   goal {GOAL_US:.0f} us:'
              f' goal / ours {GOAL_US / us:5.2f}   RK45 / ours {rk45_us / us:6.2f}')
    for c in (False, True):
        if ('shipped', c) in ours_us:
            us = ours_us['shipped', c]
            print(f'  Identifier.update ({"compiled" if c else "numpy":8s}) with Table 2\'s '
                  f'schedules as shipped: median {us:7.1f} us/sample   goal / ours '
                  f'{GOAL_US / us:5.2f}')
    print(f'  solve_ivp RK45               cpu    {rk45_us:7.1f} us/sample   at rtol {rtol} '
          f'(same accuracy: max rel. error {err:.1e} vs DOP853 1e-12)')
    if diff is not None:
        print(f'  compiled against numpy: max difference {diff:.1e} of each quantity\'s range')
    print('joint 100 s EBF/STOL run (plant + identifier + linear model, one ODE; best of 3 '
          'process CPU times)')
    joint, diff = bench_joint(compiled=compiled)
    for c, (ours_s, rk45, err, rtol) in joint.items():
        name = 'compiled' if c else 'numpy'
        print(f'  run_joint Hamming ({name:8s}) cpu {ours_s:7.3f} s   (max rel. error {err:.1e} '
              f'against DOP853 1e-12; RK45 as accurate at rtol {rtol})')
        for rname, rk45_s in rk45.items():
            print(f'    solve_ivp RK45 on the {rname:8s} joint rhs {rk45_s:7.3f} s   '
                  f'RK45 / ours {rk45_s / ours_s:6.2f}')
    if True in joint:
        ours_s, rk45 = joint[True][:2]
        print(f'  goal: compiled run_joint 3 times faster than RK45 on the same (compiled) rhs: '
              f'RK45 / ours {rk45["compiled"] / ours_s:.1f} (goal 3); against RK45 on the numpy '
              f'reference ODE {rk45["numpy"] / ours_s:.1f}')
        print(f'  compiled run_joint against numpy run_joint: max difference {diff:.1e} of each '
              f'quantity\'s range (x, y, G, H)')

if __name__ == '__main__':
    sys.exit(benchdoc.run(main, __file__))
