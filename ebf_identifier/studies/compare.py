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

import math
import pathlib
import time

import numpy as np

from ebf_identifier.core.config import element_index
from ebf_identifier.core.linearize import jacobians_along
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.core.simulate import true_states_at
from ebf_identifier.offline.identify import free_run_tracked
from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.io.scenario_file import load_scenario

__all__ = ['AFTER_STARTUP', 'CONVERGE_TOLERANCE', 'HORIZONS', 'METRICS', 'MethodRun',
           'compare_scenario', 'scenario_files', 'score', 'settings_for', 'variation_time']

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


def settings_for(scenario, samples: dict) -> dict:
    """``identifier.*`` settings of each discrete method, by the document's rule.

    - RLS: ``lambda = 1 - dt / T`` (T: :func:`variation_time`; memory T), the defaults' P0
      and trace bound;
    - Kalman: ``R`` = the variance of the sensors' state noise (the largest
      ``sensors.x_sigma``), or (1e-5 rms x)^2 without sensors (the order of the plant
      integrator's error); ``Q_theta = (1 - lambda)^2 R / phi2``, the random walk whose
      steady-state gain gives the RLS memory (P_KF ~ R P_RLS and P_RLS ~ (1 - lambda) /
      phi2), ``phi2`` the mean square regressor element over the first 10 % of the samples
      (a calibration window, not a score);
    - gradient: ``gamma = min(1, p (1 - lambda))`` (p: the most unknowns in a row), the
      same memory along the best-excited direction of an evenly excited row;
      ``alpha = 1e-3 p phi2``, so that it matters only where the regressor vanishes.
    """
    dt = scenario.dt
    lam = 1.0 - dt / variation_time(scenario)
    X, U = samples['x'], samples['u']
    head = max(10, len(X) // 10)
    phi2 = float(np.mean(np.hstack([X[:head], U[:head]]) ** 2)) or 1e-12
    sigma = scenario.parameters.get('sensors.x_sigma') or []
    rms_x = float(np.sqrt(np.mean(X ** 2))) or 1.0
    R = max(sigma) ** 2 if sigma and max(sigma) > 0 else (1e-5 * rms_x) ** 2
    cfg = scenario.identifier
    mg, mh = cfg.mask_G * (cfg.gamma_base > 0), cfg.mask_H * (cfg.lambda_base > 0)
    p = int(max(1, (np.hstack([mg, mh]) > 0).sum(axis=1).max()))
    return {
        'rls': {'identifier.rls.forgetting': lam},
        'kalman': {'identifier.kalman.measurement_noise': R,
                   'identifier.kalman.process_noise': (1 - lam) ** 2 * R / phi2},
        'gradient': {'identifier.gradient.gain': min(1.0, p * (1 - lam)),
                     'identifier.gradient.alpha': 1e-3 * p * phi2},
        'lyapunov': {},
    }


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


def compare_scenario(path, duration_scale: float = 1.0, methods=METHODS) -> dict:
    """Run and score every method on one scenario; ``{'scenario', 'runs', 'truth', ...}``."""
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
        sc = base.with_parameters(**{'identifier.method': method, **settings[method]})
        est = sc.make_identifier()
        t0 = time.perf_counter()
        hist = est.run(samples['t_ns'], samples['x'], samples['u'], index=samples['index'])
        run = MethodRun(method, hist, time.perf_counter() - t0, settings[method])
        score(run, base, truth, after)
        runs[method] = run
    return {'scenario': base, 'runs': runs, 'truth': truth, 'samples': samples,
            'noisy': bool(base.parameters.get('sensors.x_sigma')),
            'variation_time': variation_time(base)}
