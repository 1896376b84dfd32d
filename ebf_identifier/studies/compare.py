"""Every estimator on every thesis scenario, on the same samples, with the same metrics.

:func:`compare` runs the Lyapunov identifier and the discrete estimators
(:mod:`ebf_identifier.core.estimators`) on the samples of each scenario of ``config/`` and of
``config/noisy/`` (one plant simulation per scenario, measured by its sensors: every method
sees exactly the same samples), scores them (:func:`score`) and writes the document
(:mod:`ebf_identifier.studies.compare_doc`).

The settings of the discrete methods come from one rule (:func:`settings_for`), fixed before
any score is seen and written in the document; nothing is tuned on the run it is scored on.

The metrics (all over the samples after start-up, ``t >= AFTER_STARTUP``, the window of the
reproduction's comparisons):

- ``coef_jacobian``: rms over the varying elements of ``rms_t(estimate - J) / rms_t(J)``, %,
  J the local Jacobian of the true plant along the true trajectory
  (:func:`~ebf_identifier.core.linearize.jacobians_along`);
- ``coef_reference``: the same against the plant's reference coefficients (the secant
  coefficients of eq. 40 for the spring, what a model without an affine term through the
  reference can reach; the Jacobian for the EBF/STOL);
- ``free_1s``, ``free_5s``: rms free-run prediction error of ``xdot = G x + H u`` frozen at
  the start of each window of 1 s (5 s), run with the recorded inputs from the measured
  state, in % of the rms state, averaged over the states that move
  (:func:`~ebf_identifier.offline.identify.free_run_tracked`);
- ``ident_error``: rms of the estimator's own error ``e = y - x`` in % of the rms state: the
  model-reference error for the Lyapunov identifier, the one-step prediction error for the
  discrete methods (different quantities: compared within a family only);
- ``converge``: for a step scenario, the time after the step after which every varying
  element stays within :data:`CONVERGE_TOLERANCE` of its reference coefficient's largest
  magnitude (``inf``: it never does);
- ``us_per_sample``: wall-clock time of the estimator's run divided by its samples.
"""

import dataclasses
import math
import pathlib
import time

import numpy as np

from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.build import build_method
from ebf_identifier.core.build import METHOD_FIELDS
from ebf_identifier.core.config import element_index
from ebf_identifier.core.estimators import make_estimator
from ebf_identifier.core.linearize import jacobians_along
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.core.simulate import true_states_at
from ebf_identifier.offline.identify import free_run_tracked
from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.io.scenario_file import load_scenario

__all__ = ['AFTER_STARTUP', 'CONVERGE_TOLERANCE', 'HORIZONS', 'METRICS', 'MethodRun', 'SWEEP',
           'compare_scenario', 'integration_census', 'scenario_files', 'score', 'settings_for',
           'variation_time']

AFTER_STARTUP = 5.0          # s (reproduce.measures.AFTER_STARTUP)
HORIZONS = (1.0, 5.0)        # s, free-run horizons
CONVERGE_TOLERANCE = 0.05    # of the reference coefficient's largest magnitude
#: metric -> (label, unit); lower is better for every one
METRICS = {
    'coef_jacobian': ('coefficient error vs. local Jacobian', '%'),
    'coef_reference': ('coefficient error vs. reference coefficients', '%'),
    'free_1s': ('free-run error, 1 s', '%'),
    'free_5s': ('free-run error, 5 s', '%'),
    'ident_error': ('identification error e = y - x', '%'),
    'converge': ('time to converge after the step', 's'),
    'us_per_sample': ('compute per sample', 'us'),
}
METHODS = ('lyapunov', 'rls', 'kalman', 'gradient')
#: The sensitivity sweep of each discrete method's own settings around the rule's (factors
#: on the rule's memory T, on the gradient's gain; RLS's trace bound beside its default).
#: Kalman: Q_theta scales as 1 / T^2 for the memory T.
#: One variant each (the discrete methods cost 1 to 3 ms a sample; `make compare` already
#: runs four methods on 18 scenarios): RLS's trace bound (the wind-up), a longer Kalman
#: memory, a larger gradient gain.
SWEEP = {
    'rls': (('trace_max 1e4', {'identifier.rls.trace_max': 1e4}),),
    'kalman': (('memory 2T', {'memory': 2.0}),),
    'gradient': (('gain x2', {'gain': 2.0}),),
}


class MethodRun:
    """One method on one scenario: its history and its scores (``scores[metric]``)."""

    def __init__(self, method: str, history, elapsed: float, settings: dict):
        self.method, self.history, self.elapsed, self.settings = method, history, elapsed, settings
        self.scores: dict[str, float] = {}


def scenario_files() -> list[pathlib.Path]:
    """The thesis scenarios (``config/*.yaml``) and their noisy variants (``config/noisy/``)."""
    root = config_dir()
    return sorted(root.glob('*.yaml')) + sorted((root / 'noisy').glob('*.yaml'))


def variation_time(scenario) -> float:
    """The time scale over which the coefficients vary, s (the rule of the document).

    Sinusoid: period / (2 pi), the time for the phase to move one radian; ramp and
    transition: the ramp time / 4; step and hold: the slowest time constant of the linear
    model at the reference, 1 / min |Re eig A| (the settling to the new operating point).
    Clamped to [1 s, 10 s]: never shorter than the shortest horizon scored, never longer
    than a tenth of the runs.
    """
    kind, p = scenario.program_kind, scenario.program_params
    if kind == 'sinusoid':
        t = p['period'] / (2 * math.pi)
    elif kind in ('ramp', 'transition'):
        t = p['ramp_time'] / 4
    else:
        re = np.abs(np.linalg.eigvals(scenario.A).real)
        re = re[re > 1e-9]
        t = 1.0 / re.min() if re.size else 10.0
    return float(min(max(t, 1.0), 10.0))


def settings_for(scenario, samples: dict, memory: float = 1.0, gain: float = 1.0) -> dict:
    """``identifier.*`` settings of each discrete method, by the document's rule.

    - RLS: ``lambda = 1 - dt / T`` (T: :func:`variation_time` x ``memory``; memory T), the
      defaults' P0 and trace bound;
    - Kalman: ``R`` = the variance of the sensors' state noise (the largest
      ``sensors.x_sigma``), or (1e-5 rms x)^2 without sensors (the order of the plant
      integrator's error); per row i, ``Q_i = (1 - lambda)^2 R / phi2_i``, the random walk
      whose steady-state gain gives the memory T in that row (scalar steady state:
      ``phi^T K = sqrt(Q phi2 / R) = 1 - lambda``), ``phi2_i`` the mean square of row i's
      unknown regressors over the run: the excitation the filter sees, from the regressors
      alone (no error, no score enters it). One phi2 for all rows gave memories from 1.1 s
      to 97 s where T was 3.2 s; a calibration window at the start (the first 10 %) gave
      memories far below T where the excitation grows after it (a ramp, a phugoid);
    - gradient: ``gamma = min(1, p (1 - lambda)) x gain`` (p: the most unknowns in a row),
      the same memory along the best-excited direction of an evenly excited row;
      ``alpha = 1e-3 p phi2``, so that it matters only where the regressor vanishes.
    """
    dt = scenario.dt
    lam = 1.0 - dt / (variation_time(scenario) * memory)
    X, U = samples['x'], samples['u']
    head = max(10, len(X) // 10)
    phi = np.hstack([X[:head], U[:head]])
    phi2 = float(np.mean(phi ** 2)) or 1e-12
    sigma = scenario.parameters.get('sensors.x_sigma') or []
    rms_x = float(np.sqrt(np.mean(X ** 2))) or 1.0
    R = max(sigma) ** 2 if sigma and max(sigma) > 0 else (1e-5 * rms_x) ** 2
    cfg = scenario.identifier
    mg, mh = cfg.mask_G * (cfg.gamma_base > 0), cfg.mask_H * (cfg.lambda_base > 0)
    unknown = np.hstack([mg, mh]) > 0
    p = int(max(1, unknown.sum(axis=1).max()))
    q_rows = []
    every = np.hstack([X, U])
    for row in unknown:
        phi2_i = float(np.mean(every[:, row] ** 2)) if row.any() else phi2
        q_rows.append((1 - lam) ** 2 * R / (phi2_i or 1e-12))
    return {
        'rls': {'identifier.rls.forgetting': lam},
        'kalman': {'identifier.kalman.measurement_noise': R,
                   'identifier.kalman.process_noise': tuple(q_rows)},
        'gradient': {'identifier.gradient.gain': min(1.99, min(1.0, p * (1 - lam)) * gain),
                     'identifier.gradient.alpha': 1e-3 * p * phi2},
        'lyapunov': {},
    }


def _estimator(scenario, method: str, settings: dict):
    """The estimator of ``method`` with the scenario's configuration and ``settings``
    (dotted names, as :func:`settings_for` gives them; a per-row process noise too)."""
    base = build_method({**scenario.parameters, 'identifier.method': method})
    fields = {key: settings[name] for key, name in METHOD_FIELDS.items() if name in settings}
    return make_estimator(scenario.identifier, dataclasses.replace(base, **fields),
                          A=scenario.A, B=scenario.B)


def integration_census(scenario, samples: dict) -> dict:
    """How the Lyapunov identifier's integration really went on these samples: its
    integrator, the intervals integrated, the steps by Hamming's formula (``'hamming'``: a
    step whose history held four points and that did not restart it), the history restarts.

    With jittered stamps no interval equals the last, so fixed-step Hamming restarts at every
    sample and every step is an RK4 start-up step: the scenario has to say so.
    """
    est = scenario.make_identifier()
    name = scenario.identifier.integrator
    intervals = hamming = 0
    started = False
    for k in range(len(samples['t_ns'])):
        before = len(est.state()['integrator_history'] or ())
        restarts = est.integrator_restarts
        try:
            est.update(int(samples['t_ns'][k]), samples['x'][k], samples['u'][k],
                       index=int(samples['index'][k]))
        except SampleRejected:
            continue
        if started:
            intervals += 1
            hamming += int(name == 'hamming' and before == 4
                           and est.integrator_restarts == restarts)
        started = True
    return {'integrator': name, 'intervals': intervals,
            'hamming_steps': hamming if name == 'hamming' else 0,
            'restarts': int(est.integrator_restarts)}


def _truth(scenario, samples: dict):
    """The true plant's absolute states and inputs at the samples' indices (no sensors)."""
    return true_states_at(scenario, samples['index'])


def _relative_rms(est: np.ndarray, ref: np.ndarray) -> float:
    """rms over elements of rms_t(est - ref) / rms_t(ref), %; est, ref (N, k)."""
    scale = np.sqrt(np.mean(ref ** 2, axis=0))
    scale = np.maximum(scale, 1e-3 * max(scale.max(), 1e-12))
    rel = np.sqrt(np.mean((est - ref) ** 2, axis=0)) / scale
    return float(100 * np.sqrt(np.mean(rel ** 2)))


def score(run: MethodRun, scenario, truth, after: np.ndarray) -> None:
    """Fill ``run.scores`` (see the module docstring)."""
    h = run.history
    x_abs, u_abs, plant, J_A, J_B = truth
    names = scenario.identifier.varying()
    n, m = plant.n, plant.m
    est = np.empty((len(h.t), len(names)))
    jac = np.empty_like(est)
    for j, name in enumerate(names):
        which, r, c = element_index(name, n, m)
        est[:, j] = (h.G if which == 'G' else h.H)[:, r, c]
        jac[:, j] = (J_A if which == 'G' else J_B)[:, r, c]
    ref = reference_coefficients(plant, x_abs, u_abs, names)
    run.scores['coef_jacobian'] = _relative_rms(est[after], jac[after])
    run.scores['coef_reference'] = _relative_rms(est[after], ref[after])
    rms_x = np.sqrt(np.mean(h.x[after] ** 2, axis=0))
    moving = rms_x > 1e-9 * max(rms_x.max(), 1e-300)
    start = int(np.argmax(after))
    for horizon in HORIZONS:
        steps = max(1, int(round(horizon / scenario.dt)))
        e = free_run_tracked(h, scenario.dt, steps, start)
        run.scores[f'free_{horizon:g}s'] = float(100 * np.mean(e[moving] / rms_x[moving]))
    rms_e = np.sqrt(np.mean(h.e[after] ** 2, axis=0))
    run.scores['ident_error'] = float(100 * np.mean(rms_e[moving] / rms_x[moving]))
    run.scores['us_per_sample'] = 1e6 * run.elapsed / len(h.t)
    if scenario.program_kind == 'step':
        t0 = scenario.program_params.get('t0', 0.0)
        tol = CONVERGE_TOLERANCE * np.abs(ref).max(axis=0)
        bad = np.flatnonzero((np.abs(est - ref) > tol).any(axis=1) & (h.t >= t0))
        if not bad.size:
            run.scores['converge'] = 0.0
        elif bad[-1] == len(h.t) - 1:
            run.scores['converge'] = math.inf
        else:
            run.scores['converge'] = float(h.t[bad[-1] + 1] - t0)


def _run_method(method, scenario, samples, settings, truth, after) -> 'MethodRun':
    est = (scenario.make_identifier() if method == 'lyapunov'
           else _estimator(scenario, method, settings))
    t0 = time.perf_counter()
    hist = est.run(samples['t_ns'], samples['x'], samples['u'], index=samples['index'])
    run = MethodRun(method, hist, time.perf_counter() - t0, settings)
    score(run, scenario, truth, after)
    if method == 'lyapunov':
        run.scores['census'] = {'integrator': scenario.identifier.integrator,
                                'intervals': len(hist.t) - 1, 'hamming_steps': 0,
                                'restarts': int(est.integrator_restarts)}
    else:
        # the memory each row really had (s), over the samples after start-up
        first = int(np.argmax(after))
        run.scores['memory_rows'] = {str(i): v * scenario.dt
                                     for i, v in est.memory(first).items()}
    return run


def compare_scenario(path, duration_scale: float = 1.0, methods=METHODS,
                     sweep: dict | None = None) -> dict:
    """Run and score every method on one scenario; ``{'scenario', 'runs', 'truth', ...}``.

    :param sweep: the sensitivity sweep (default :data:`SWEEP`): per discrete method, its
        settings varied around the rule's; each variant's scores are in
        ``runs[method].scores['sweep']``.
    """
    base = load_scenario(path)
    if duration_scale != 1.0:
        base = base.with_parameters(**{'simulation.duration': max(
            base.dt * 10, round(base.duration * duration_scale / base.dt) * base.dt)})
    samples = simulate_plant(base)
    x_abs, u_abs, plant = _truth(base, samples)
    J_A, J_B = jacobians_along(plant, x_abs, u_abs, samples['t'])
    truth = (x_abs, u_abs, plant, J_A, J_B)
    after = samples['t'] >= min(AFTER_STARTUP, 0.5 * samples['t'][-1])
    settings = settings_for(base, samples)
    runs = {}
    for method in methods:
        runs[method] = _run_method(method, base, samples, settings[method], truth, after)
    runs_sweep = SWEEP if sweep is None else sweep
    for method, variants in runs_sweep.items():
        if method not in runs:
            continue
        out = {}
        for label, change in variants:
            factors = {k: v for k, v in change.items() if k in ('memory', 'gain')}
            var = dict(settings_for(base, samples, **factors)[method])
            var.update({k: v for k, v in change.items() if k not in factors})
            r = _run_method(method, base, samples, var, truth, after)
            out[label] = {k: v for k, v in r.scores.items() if k in METRICS or k == 'memory_rows'}
        runs[method].scores['sweep'] = out
    if 'lyapunov' in runs and base.identifier.integrator == 'hamming':
        # the steps by Hamming's formula need a look at the history at every sample
        runs['lyapunov'].scores['census'] = integration_census(base, samples)
    return {'scenario': base, 'runs': runs, 'truth': truth, 'samples': samples,
            'noisy': bool(base.parameters.get('sensors.x_sigma')),
            'variation_time': variation_time(base)}
