"""Benchmark of the numpy core against scipy's solve_ivp (RK45) on the same ODE.

Prints ratios against baselines measured in the same run (the machines are shared and noisy,
so only ratios mean something):

1. the sampled update for n = 4, m = 3 (the EBF/STOL identifier): median microseconds per
   sample of ``Identifier.update`` (Hamming) against solve_ivp(RK45) integrating the same
   identifier ODE across the same sample intervals, at a tolerance that reaches the same
   accuracy (goal: under 20 us per sample);
2. a whole 100 s EBF/STOL joint run (plant + identifier + linear model, one ODE) with the
   project's fixed-step Hamming against solve_ivp(RK45) at the tolerance that reaches the
   same accuracy.

Accuracy is measured against DOP853 at rtol 1e-12 on the same ODE. To make "the same ODE"
exact, the gain schedules are frozen here (they switch gains at step boundaries, which an
adaptive solver would not see at the same instants): each scheduled gain of Table 2 is fixed
at the value of the band its signal reaches at its peak in this run.

Run: ``tools/env.sh python bench/bench_core.py``.
"""

import time

import numpy as np
from scipy.integrate import solve_ivp

from ebf_identifier.scenario_io import load_scenario
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.core.simulate import simulate_plant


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


def bench_sampled(duration=20.0):
    sc = scenario(duration)
    s = simulate_plant(sc)
    t, X, U = s['t_ns'], s['x'], s['u']
    ident = sc.make_identifier()
    per = []
    states = []
    for k in range(len(t)):
        t0 = time.perf_counter()
        est = ident.update(t[k], X[k], U[k])
        per.append(time.perf_counter() - t0)
        states.append(np.concatenate([est.y, est.G.ravel(), est.H.ravel()]))
    ours = np.array(states)
    ours_us = float(np.median(per) * 1e6)

    # the same ODE for scipy: identifier RHS with x, u linear between samples
    ref_ident = sc.make_identifier()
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
        return ref_ident._rhs(z, x, u, gamma, lam)

    def solve(method, rtol, atol):
        sol = solve_ivp(rhs, (0.0, t[-1]), z0, method=method, t_eval=t, rtol=rtol, atol=atol)
        return sol.y.T[:, :n + n * n + n * m]

    ref = solve('DOP853', 1e-12, 1e-14)
    our_err = max_err(ours, ref)
    chosen = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        if max_err(solve('RK45', rtol, rtol * 1e-3), ref) <= our_err:
            chosen = rtol
            break
    t0 = time.perf_counter()
    solve('RK45', chosen or 1e-11, (chosen or 1e-11) * 1e-3)
    rk45_us = (time.perf_counter() - t0) / len(t) * 1e6
    return ours_us, rk45_us, our_err, chosen


def bench_joint(duration=100.0):
    sc = scenario(duration)
    t0 = time.perf_counter()
    hist = run_joint(sc)
    ours_s = time.perf_counter() - t0
    ident = sc.make_identifier()
    plant = sc.make_plant()
    program = sc.make_program(plant)
    gamma, lam = ident.config.gains(np.zeros(4), np.zeros(3))
    x_ref, u_ref = plant.x_ref, plant.u_ref
    n = 4

    def rhs(tau, z):
        u_abs = program.u(tau)
        out = np.empty_like(z)
        out[:n] = plant.f(tau, z[:n], u_abs)
        out[n:] = ident._rhs(z[n:], z[:n] - x_ref, u_abs - u_ref, gamma, lam)
        return out

    z0 = np.concatenate([x_ref, np.zeros(4), ident.config.G0.ravel(), ident.config.H0.ravel(),
                         np.zeros(4)])
    t_eval = hist.t

    def solve(method, rtol, atol):
        sol = solve_ivp(rhs, (0.0, t_eval[-1]), z0, method=method, t_eval=t_eval, rtol=rtol,
                        atol=atol)
        return sol.y.T

    ours = np.concatenate([hist.x + x_ref, hist.y, hist.G.reshape(len(t_eval), -1),
                           hist.H.reshape(len(t_eval), -1)], axis=1)
    ref = solve('DOP853', 1e-12, 1e-14)[:, :ours.shape[1]]
    our_err = max_err(ours, ref)
    chosen = None
    for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
        if max_err(solve('RK45', rtol, rtol * 1e-3)[:, :ours.shape[1]], ref) <= our_err:
            chosen = rtol
            break
    t0 = time.perf_counter()
    solve('RK45', chosen or 1e-10, (chosen or 1e-10) * 1e-3)
    rk45_s = time.perf_counter() - t0
    return ours_s, rk45_s, our_err, chosen


def main():
    ours_us, rk45_us, err, rtol = bench_sampled()
    print('sampled update, EBF/STOL n = 4, m = 3 (Hamming, dt = 0.01 s, 20 s of samples)')
    print(f'  Identifier.update  median {ours_us:8.1f} us/sample   (goal < 20 us)')
    print(f'  solve_ivp RK45     mean   {rk45_us:8.1f} us/sample   at rtol {rtol} '
          f'(same accuracy: max rel. error {err:.1e} vs DOP853 1e-12)')
    print(f'  ratio RK45 / ours: {rk45_us / ours_us:.2f}')
    ours_s, rk45_s, err, rtol = bench_joint()
    print('joint 100 s EBF/STOL run (plant + identifier + linear model, one ODE)')
    print(f'  run_joint Hamming  {ours_s:8.2f} s')
    print(f'  solve_ivp RK45     {rk45_s:8.2f} s   at rtol {rtol} (same accuracy: max rel. '
          f'error {err:.1e})')
    print(f'  ratio RK45 / ours: {rk45_s / ours_s:.2f}')


if __name__ == '__main__':
    main()
