"""The scores of one member's run, and the objective the tuner minimises.

Every score is in percent and lower is better; all are computed over the scored samples of
the :class:`~.problem.Problem` only (``score_from`` on), so a held-out part is never seen by
the fit:

- ``free_run``: the model ``xdot = G x + H u`` frozen at the start of each window of
  ``horizon`` s runs free with the recorded inputs from the measured state; its rms error per
  state in % of the rms state, averaged over the states that move
  (:func:`~ebf_identifier.offline.identify.free_run_tracked`, as ``compare`` scores it);
- ``ident_error``: the rms of ``e = y - x`` in % of the rms state, likewise averaged;
- ``coef_jacobian``: rms over the varying elements of ``rms_t(estimate - J) / rms_t(J)``, J
  the local Jacobian along the true trajectory (only when the data came from a simulator);
- ``drift``: how much the varying elements grew over the scored part: per element
  ``max(0, rms(last quarter) / rms(first quarter) - 1)``, averaged, in %: a runaway
  (parameter drift) scores high, an element that tracks a bounded variation about 0;
- ``divergences``: the divergence guard's restarts (a count).

The objective is the chosen score plus the penalty
``PENALTY_PER_DIVERGENCE * divergences + drift_weight * drift``; a score that is not finite
(a model that blew up in the free run) counts as :data:`PENALTY_NON_FINITE`.
"""

import math

import numpy as np

from ebf_identifier.core.schedule import element_index
from ebf_identifier.offline.identify import free_run_tracked

__all__ = ['PENALTY_NON_FINITE', 'PENALTY_PER_DIVERGENCE', 'objective_value', 'relative_rms',
           'scores', 'thesis_claims']

#: % added to the objective for each restart of the divergence guard
PENALTY_PER_DIVERGENCE = 100.0
#: % that a non-finite score counts as
PENALTY_NON_FINITE = 1e4


def relative_rms(est: np.ndarray, ref: np.ndarray) -> float:
    """rms over elements of rms_t(est - ref) / rms_t(ref), %; est, ref (N, k)
    (as :func:`ebf_identifier.studies.compare.score` computes ``coef_jacobian``)."""
    scale = np.sqrt(np.mean(ref ** 2, axis=0))
    scale = np.maximum(scale, 1e-3 * max(scale.max(), 1e-12))
    rel = np.sqrt(np.mean((est - ref) ** 2, axis=0)) / scale
    return float(100 * np.sqrt(np.mean(rel ** 2)))


def _element_series(history, names, n, m):
    out = np.empty((len(history.t_ns), len(names)))
    for j, name in enumerate(names):
        which, r, c = element_index(name, n, m)
        out[:, j] = (history.G if which == 'G' else history.H)[:, r, c]
    return out


def _drift(series: np.ndarray) -> float:
    """Growth of the elements' rms from the first to the last quarter, %."""
    q = len(series) // 4
    if q < 1 or series.shape[1] == 0:
        return 0.0
    first = np.sqrt(np.mean(series[:q] ** 2, axis=0))
    last = np.sqrt(np.mean(series[-q:] ** 2, axis=0))
    floor = 1e-9 * max(float(np.max(np.abs(series))), 1e-300)
    growth = np.maximum(0.0, last / np.maximum(first, floor) - 1.0)
    return float(100 * np.mean(growth))


def scores(problem, history, positions: np.ndarray, varying, divergences: int,
           metrics=None) -> dict:
    """The scores (module docstring) of a run.

    :param problem: the :class:`~.problem.Problem`.
    :param history: the identifier's history over the accepted samples of the window.
    :param positions: each history row's position in ``problem.samples`` (N,).
    :param varying: names of the varying elements of the member.
    :param divergences: restarts of the divergence guard.
    :param metrics: the scores to compute beside the objective's, ``ident_error`` and
        ``drift``: names, or ``'all'`` for every one the data allow (``'claims'`` is
        :func:`thesis_claims`, computed by the batch evaluator).
    """
    want = {problem.objective, 'ident_error', 'drift'}
    metrics = {metrics} if isinstance(metrics, str) else set(metrics or ())
    if 'all' in metrics:
        want |= {'free_run'} | ({'coef_jacobian'} if problem.jacobian else set())
    want |= metrics - {'all', 'claims'}
    rows = np.flatnonzero(positions >= problem.score_from)
    out = {'divergences': int(divergences)}
    if rows.size < 2:
        return out | {k: math.inf for k in want}
    first = int(rows[0])
    n, m = history.x.shape[1], history.u.shape[1]
    X = history.x[rows]
    rms_x = np.sqrt(np.mean(X ** 2, axis=0))
    moving = rms_x > 1e-9 * max(rms_x.max(), 1e-300)
    if not moving.any():
        moving = np.ones_like(moving)
        rms_x = np.ones_like(rms_x)
    if 'ident_error' in want:
        rms_e = np.sqrt(np.mean(history.e[rows] ** 2, axis=0))
        out['ident_error'] = float(100 * np.mean(rms_e[moving] / rms_x[moving]))
    if 'free_run' in want:
        dt = float(problem.parameters['simulation.dt'])
        steps = max(1, int(round(problem.horizon / dt)))
        with np.errstate(over='ignore', invalid='ignore'):
            e = free_run_tracked(history, dt, steps, first)
        out['free_run'] = float(100 * np.mean(e[moving] / rms_x[moving]))
    series = _element_series(history, varying, n, m)[rows]
    if 'coef_jacobian' in want and problem.jacobian is not None:
        J_A, J_B = problem.jacobian
        jac = np.empty_like(series)
        for j, name in enumerate(varying):
            which, r, c = element_index(name, n, m)
            jac[:, j] = (J_A if which == 'G' else J_B)[positions[rows], r, c]
        out['coef_jacobian'] = relative_rms(series, jac) if varying else math.inf
    if 'drift' in want:
        out['drift'] = _drift(series)
    return out


def objective_value(problem, s: dict) -> float:
    """The objective of scores ``s``: the chosen score plus the divergence and drift penalty."""
    base = s.get(problem.objective, math.inf)
    if not math.isfinite(base):
        base = PENALTY_NON_FINITE
    drift = s.get('drift', 0.0)
    drift = drift if math.isfinite(drift) else PENALTY_NON_FINITE
    return float(base + PENALTY_PER_DIVERGENCE * s.get('divergences', 0)
                 + problem.drift_weight * drift)


def thesis_claims(scenario, history) -> tuple[dict, tuple]:
    """The thesis's claims about ``scenario`` (``config/claims/thesis.yaml``, as
    ``reproduce`` judges them) judged on a member's whole run.

    :returns: ``({'claims_held': k, 'claims': n}, notes)``, ``notes`` one line per claim
        (``'yes: <measured>'``, ``'no: ...'`` or ``'n/a: ...'``); ``({}, ())`` for a scenario
        without claims.
    """
    from ebf_identifier.offline.report import summarise
    from ebf_identifier.studies.reproduce.measures import Run
    from ebf_identifier.studies.reproduce.runner import claims_table
    from ebf_identifier.io.results import from_history
    claims = claims_table().get(scenario.name)
    if not claims:
        return {}, ()
    plant = scenario.make_plant()
    with np.errstate(all='ignore'):
        data = from_history(history, plant.x_ref, plant.u_ref)
        run = Run(scenario=scenario, plant=plant, data=data,
                  summary=summarise(data, scenario, plant))
        outcomes = [c.apply(run, {}) for c in claims]
    notes = tuple(f'{"n/a" if o.ok is None else "yes" if o.ok else "no"}: {o.measured}'
                  for o in outcomes)
    return {'claims_held': sum(1 for o in outcomes if o.ok), 'claims': len(outcomes)}, notes
