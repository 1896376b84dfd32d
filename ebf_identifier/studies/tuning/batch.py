"""Evaluate a batch of gain sets on one problem: the one place where members are run.

:func:`evaluate_batch` is what the tuner calls once per generation, what a sweep calls once
per batch and what a Dask worker runs as one task. Everything above it (the search, the
runners, the report) sees only :class:`MemberResult` objects, so the way the members are
computed can change here alone.

The members of a batch run as **one ensemble** (:class:`~ebf_identifier.core.ensemble.Ensemble`,
issue 15): every member advanced in one vectorised step per sample over the problem's
samples, rejected samples skipped, then each member's history scored with
:func:`~.objectives.scores`. A member of the ensemble is its single estimator bit for bit
(the numpy path; ``tests/unit/test_ensemble.py``), so the objectives are those of
:func:`run_member`, the single-estimator path of ``offline`` / ``replay --offline`` and the
identifier node (``tests/unit/test_tuning.py`` checks it, a diverging member included).

Where the ensemble does not apply, the members run as single estimators, one after the
other (:func:`run_member`), with the same results:

- the members do not share how samples are taken (a different ``dt``, integrator,
  ``max_gap``, ...), the integrator is ``'hpcg'`` or a member freezes unexcited elements
  (``identifier.monitor.freeze_unexcited``): the ensemble refuses those
  (:class:`~ebf_identifier.core.ensemble.Ensemble`), so the batch falls back;
- ``metrics`` with ``'claims'``: the claims are judged on the whole record of a run
  (:func:`~.objectives.thesis_claims`), which the single estimator gives;
- ``engine='single'`` asks for it (the reference, for tests and benchmarks).

With ``EBF_COMPILED=1`` the single estimators use the compiled kernels, the ensemble numpy
(both within the engine's documented rounding of each other).
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.build import build_method
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.ensemble import Ensemble
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.studies.tuning.objectives import objective_value
from ebf_identifier.studies.tuning.objectives import scores
from ebf_identifier.studies.tuning.objectives import thesis_claims

__all__ = ['ENGINES', 'MemberResult', 'RunHistory', 'evaluate_batch', 'run_ensemble',
           'run_member']

#: how a batch's members are run: all as one ensemble (falling back where it does not apply)
#: or each as its single estimator
ENGINES = ('ensemble', 'single')
#: bytes of kept history (e, G, H per member and sample) of one ensemble run at most; a
#: larger batch runs as several ensembles of fewer members, one after the other
ENSEMBLE_BYTES = 1 << 28


@dataclass(frozen=True)
class MemberResult:
    """The outcome of one member (gain set).

    :ivar member: the member's dotted parameter overrides.
    :ivar objective: the problem's objective with its penalty, %; ``inf`` if the member was
        refused.
    :ivar scores: every score computed (:mod:`.objectives`), % (``divergences``: a count).
    :ivar error: why the core refused the member's parameters (one line), else None.
    :ivar notes: with ``metrics`` including ``'claims'``: one line per thesis claim
        (:func:`~.objectives.thesis_claims`).
    """

    member: dict
    objective: float
    scores: dict = field(default_factory=dict)
    error: str | None = None
    notes: tuple = ()


def run_member(problem, member: dict):
    """Run one member over the problem's window with the single-estimator path.

    :returns: ``(history, positions, varying, divergences)``: the history over the accepted
        samples, each row's position in ``problem.samples``, the member's varying elements
        and the divergence guard's restarts.
    :raises ConfigError: the member's parameters are invalid.
    """
    scenario = problem.scenario(member)
    est = scenario.make_identifier()
    s = problem.samples
    ests, kept = [], []
    for k in range(problem.start, problem.stop):
        try:
            ests.append(est.update(int(s['t_ns'][k]), s['x'][k], s['u'][k],
                                   index=int(s['index'][k])))
        except SampleRejected:
            continue
        kept.append(k)
    positions = np.asarray(kept, dtype=int)
    history = history_from_estimates(ests, s['x'][positions], s['u'][positions])
    return (history, positions, scenario.identifier.varying(),
            int(getattr(est, 'divergences', 0)))


@dataclass(frozen=True)
class RunHistory:
    """The part of a member's history that :func:`~.objectives.scores` reads, over the
    accepted samples (N rows): ``index``, ``t_ns`` (N,), ``x`` (N, n), ``u`` (N, m),
    ``e`` (N, n), ``G`` (N, n, n), ``H`` (N, n, m)."""

    index: np.ndarray
    t_ns: np.ndarray
    x: np.ndarray
    u: np.ndarray
    e: np.ndarray
    G: np.ndarray
    H: np.ndarray


def _shared_or_stacked(mats):
    """One matrix if every member has the same, else the stack (K, ...)."""
    first = mats[0]
    if all(np.array_equal(M, first) for M in mats[1:]):
        return first
    return np.stack(mats)


def run_ensemble(problem, scenarios) -> list[tuple]:
    """Run the members' validated scenarios over the problem's window as one ensemble.

    :returns: per member ``(history, positions, varying, divergences)`` as
        :func:`run_member` returns them (``history`` a :class:`RunHistory`).
    :raises ConfigError: the ensemble refuses the members (see the module docstring).
    """
    s = problem.samples
    lo, hi = problem.start, problem.stop
    configs = [sc.identifier for sc in scenarios]
    ens = Ensemble(configs, A=_shared_or_stacked([sc.A for sc in scenarios]),
                   B=_shared_or_stacked([sc.B for sc in scenarios]),
                   methods=[build_method(sc.parameters) for sc in scenarios])
    res = ens.run(s['t_ns'][lo:hi], s['x'][lo:hi], s['u'][lo:hi], index=s['index'][lo:hi],
                  keep=('e', 'G', 'H'), skip_rejected=True)
    positions = lo + res.rows
    x, u = s['x'][positions], s['u'][positions]
    return [(RunHistory(index=res.index, t_ns=res.t_ns, x=x, u=u, e=res.history['e'][k],
                        G=res.history['G'][k], H=res.history['H'][k]),
             positions, configs[k].varying(), int(res.divergences[k]))
            for k in range(len(scenarios))]


def _runs(problem, members, engine):
    """Per member its run (as :func:`run_member`) or the ConfigError that refused it."""
    runs: list = [None] * len(members)
    scenarios = {}
    for j, member in enumerate(members):
        try:
            scenarios[j] = problem.scenario(member)
        except ConfigError as exc:
            runs[j] = exc
    todo = sorted(scenarios)
    if engine == 'ensemble' and todo:
        sc0 = scenarios[todo[0]].identifier
        N = max(problem.stop - problem.start, 1)
        per_member = N * 8 * (sc0.n * (1 + sc0.n + sc0.m))
        chunk = max(1, ENSEMBLE_BYTES // per_member)
        try:
            done = []
            for i in range(0, len(todo), chunk):
                part = todo[i:i + chunk]
                done += run_ensemble(problem, [scenarios[j] for j in part])
        except ConfigError:
            done = None                 # refused by the ensemble: single estimators
        if done is not None:
            for j, run in zip(todo, done):
                runs[j] = run
            return runs
    for j in todo:
        try:
            runs[j] = run_member(problem, members[j])
        except ConfigError as exc:
            runs[j] = exc
    return runs


def evaluate_batch(problem, members, metrics=None, engine: str = 'ensemble'
                   ) -> list[MemberResult]:
    """Evaluate every member (a dict of dotted overrides) on ``problem``, in order.

    Deterministic: the same problem and members give the same results in any process or
    on any worker (no clock, no global random state).

    :param metrics: scores beyond the objective's (:func:`~.objectives.scores`: names or
        ``'all'``; with ``'claims'`` also the thesis's claims on a whole run).
    :param engine: one of :data:`ENGINES` (the module docstring).
    :returns: one :class:`MemberResult` per member, in the members' order.
    """
    if engine not in ENGINES:
        raise ValueError(f'engine: expected one of {list(ENGINES)}, got {engine!r}')
    members = [dict(m) for m in members]
    claims = bool(metrics) and 'claims' in metrics and problem.stop - problem.start == len(
        problem.samples['t_ns'])
    out = []
    for member, run in zip(members, _runs(problem, members,
                                          'single' if claims else engine)):
        if isinstance(run, ConfigError):
            out.append(MemberResult(member=member, objective=math.inf, error=str(run)))
            continue
        history, positions, varying, divergences = run
        if len(positions) < 2:
            out.append(MemberResult(member=member, objective=math.inf,
                                    error='the identifier accepted fewer than 2 samples'))
            continue
        s = scores(problem, history, positions, varying, divergences, metrics)
        notes = ()
        if claims:
            held, notes = thesis_claims(problem.scenario(member), history)
            s |= held
        out.append(MemberResult(member=member, objective=objective_value(problem, s), scores=s,
                                notes=notes))
    return out
