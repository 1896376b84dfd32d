"""The convergence study: every reported number against the integrator, and against Radau.

The reproduction's primary column is the joint integration of plant, identifier and linear
model (:func:`~ebf_identifier.core.simulate.run_joint`), gains evaluated at each sample and
held over the step to the next. :func:`joint_radau` solves that same system with scipy's
``solve_ivp(method='Radau', rtol=1e-10)``, one solve per sample interval (so the held gains
and the samples are exactly the project's), with the identifier error ``e = y - x`` as a
state of its own so that its tolerance is absolute and small (``y = e + x`` is rounding-exact
against the errors measured). :func:`numbers` collects every number the document reports
for a scenario: the raw values behind each claim's text (:attr:`~.measures.Outcome.values`)
and the experiment's error and coefficient tables. :func:`deviations` compares them with the
converged ones.

``tools/convergence_study.py`` runs the study (Radau for every scenario, the HPCG scenarios at
several tolerances) and writes :data:`CONVERGENCE_FILE`; ``reproduce`` reads it, checks its
own numbers against the converged ones and prints both in ``docs/reproduction.md``.
"""

import math
import pathlib

import numpy as np
import yaml

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.estimate import history_from_estimates

__all__ = ['CONVERGENCE_FILE', 'FLOOR', 'RADAU_RTOL', 'TOLERANCES', 'WITHIN', 'deviations',
           'joint_radau', 'load_convergence', 'numbers', 'worst']

#: The study's results, relative to the scenario folder (beside the claims table).
CONVERGENCE_FILE = pathlib.Path('claims', 'convergence.yaml')
RADAU_RTOL = 1e-10
#: HPCG tolerances of the sweep
TOLERANCES = (1e-5, 1e-6, 1e-7, 1e-8)
#: a reported number must be within this (relative) of its converged value
WITHIN = 0.01
#: numbers at or below this magnitude in their unit are rounding (the exact attitude row's
#: errors, 1e-15 rad): not compared
FLOOR = 1e-12

_TABLE_ERRORS = ('max_id', 'rms_id', 'max_linear', 'rms_linear', 'ratio_rms')
_TABLE_COEFS = ('final', 'mean', 'reference_final', 'reference_mean')


def joint_radau(scenario, rtol: float = RADAU_RTOL):
    """The joint run of ``scenario`` by Radau, one ``solve_ivp`` per sample interval.

    :return: a :class:`~ebf_identifier.core.estimate.History`, as
        :func:`~ebf_identifier.core.simulate.run_joint` returns.
    """
    from scipy.integrate import solve_ivp
    ident = scenario.make_identifier()
    plant = scenario.make_plant()
    program = scenario.make_program(plant)
    n = plant.n
    x_ref, u_ref = np.asarray(plant.x_ref, float), np.asarray(plant.u_ref, float)
    step_ns, N = dt_ns(scenario.dt), scenario.samples_total
    h = seconds(step_ns)
    u0 = np.asarray(program.u(0.0), dtype=float)
    first = ident.update(0, np.zeros(n), u0 - u_ref, index=0)
    s0 = ident.state_vector()
    # w = [x_abs, e, vec(G), vec(H), x_lin]: e = y - x in place of y
    w = np.concatenate([x_ref, s0[:n], s0[n:]])
    scale = np.abs(w)
    scale[n:2 * n] = 1e-5                      # e: absolute tolerance rtol * 1e-5
    scale[2 * n:] = np.maximum(scale[2 * n:], 1.0)
    scale[:n] = np.maximum(scale[:n], 1.0)
    atol = rtol * scale

    def fun(t, w, gamma, lam):
        x_abs = w[:n]
        u_abs = np.asarray(program.u(t), dtype=float)
        xdot = plant.f(t, x_abs, u_abs)
        x = x_abs - x_ref
        s = np.concatenate([w[n:2 * n] + x, w[2 * n:]])
        sdot = ident.rhs(s, x, u_abs - u_ref, gamma, lam)
        return np.concatenate([xdot, sdot[:n] - xdot, sdot[n:]])

    def jacobian(t, w, gamma, lam):
        # forward differences, once per interval (Radau's Newton iteration needs only an
        # approximation; the solution's accuracy is rtol's)
        f0 = fun(t, w, gamma, lam)
        J = np.empty((w.size, w.size))
        for i in range(w.size):
            d = 1e-8 * max(abs(w[i]), scale[i])
            wi = w.copy()
            wi[i] += d
            J[:, i] = (fun(t, wi, gamma, lam) - f0) / d
        return J

    ests, xs, us = [first], [np.zeros(n)], [u0 - u_ref]
    for k in range(1, N):
        t0 = seconds(sample_time_ns(k - 1, step_ns))
        x0 = w[:n] - x_ref
        gamma, lam = ident.config.gains(x0, np.asarray(program.u(t0)) - u_ref)
        J = jacobian(t0, w, gamma, lam)
        sol = solve_ivp(fun, (t0, t0 + h), w, method='Radau', rtol=rtol, atol=atol,
                        args=(gamma, lam), jac=J)
        if not sol.success:
            sol = solve_ivp(fun, (t0, t0 + h), w, method='Radau', rtol=rtol, atol=atol,
                            args=(gamma, lam))
        if not sol.success:
            raise RuntimeError(f'{scenario.name}: Radau failed at t = {t0:.3f} s: '
                               f'{sol.message}')
        w = sol.y[:, -1]
        t_ns = sample_time_ns(k, step_ns)
        x = w[:n] - x_ref
        u = np.asarray(program.u(seconds(t_ns)), dtype=float) - u_ref
        s = np.concatenate([w[n:2 * n] + x, w[2 * n:]])
        ests.append(ident.load_state(s, t_ns, x, u, index=k))
        xs.append(x)
        us.append(u)
    return history_from_estimates(ests, np.array(xs), np.array(us))


def numbers(row: dict) -> dict[str, float]:
    """Every number the document reports for one judged row (:func:`~.runner.judge`): the
    raw values of its claims and its error and coefficient tables, by name."""
    out = {}
    for k, (claim, outcome) in enumerate(row['outcomes'], 1):
        for name, v in outcome.values.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                out[f'({k}) {name}'] = float(v)
    summary = row['run'].summary
    for e in summary['errors']:
        for key in _TABLE_ERRORS:
            out[f'{e["state"]} {key}'] = float(e[key])
    for c in summary['coefficients']:
        for key in _TABLE_COEFS:
            out[f'{c["element"]} {key}'] = float(c[key])
    return out


def deviations(values: dict, converged: dict) -> dict[str, float]:
    """Relative deviation of each number from its converged value, for the numbers both
    have that are finite and above :data:`FLOOR` in the converged run."""
    out = {}
    for key, ref in converged.items():
        v = values.get(key)
        if v is None or not (math.isfinite(ref) and math.isfinite(v)) or abs(ref) <= FLOOR:
            continue
        out[key] = abs(v - ref) / abs(ref)
    return out


def worst(devs: dict) -> tuple[str, float]:
    """The number with the largest deviation, and it (``('-', 0.0)`` for none)."""
    if not devs:
        return '-', 0.0
    key = max(devs, key=devs.get)
    return key, devs[key]


def load_convergence(path) -> dict | None:
    """The study's file (None when there is none)."""
    path = pathlib.Path(path)
    if not path.is_file():
        return None
    return yaml.safe_load(path.read_text()) or None
