"""Evaluate a batch of gain sets on one problem: the one place where members are run.

:func:`evaluate_batch` is what the tuner calls once per generation, what a sweep calls once
per batch and what a Dask worker runs as one task. Everything above it (the search, the
runners, the report) sees only :class:`MemberResult` objects, so the way the members are
computed can change here alone.

Today each member runs the single estimator of its scenario
(:meth:`~ebf_identifier.core.scenario.Scenario.make_identifier`, the
:class:`~ebf_identifier.core.identifier.Identifier` for the thesis's method) over the
problem's samples, one ``update`` per sample with rejected samples skipped, exactly as
``offline`` / ``replay --offline`` and the identifier node compute it. **This is the place
to switch to the ensemble engine** (issue 15, parts 1-2): advance all members of the batch
in one vectorised step per sample, then score each member's history with
:func:`~.objectives.scores` as below. The members' results must not change beyond the
engine's documented rounding (1e-12 relative).
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.tuning.objectives import objective_value
from ebf_identifier.tuning.objectives import scores
from ebf_identifier.tuning.objectives import thesis_claims

__all__ = ['MemberResult', 'evaluate_batch', 'run_member']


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


def evaluate_batch(problem, members, metrics=None) -> list[MemberResult]:
    """Evaluate every member (a dict of dotted overrides) on ``problem``, in order.

    Deterministic: the same problem and members give the same results in any process or
    on any worker (no clock, no global random state).

    :param metrics: scores beyond the objective's (:func:`~.objectives.scores`: names or
        ``'all'``; with ``'claims'`` also the thesis's claims on a whole run).
    :returns: one :class:`MemberResult` per member, in the members' order.
    """
    out = []
    for member in members:
        member = dict(member)
        try:
            history, positions, varying, divergences = run_member(problem, member)
        except ConfigError as exc:
            out.append(MemberResult(member=member, objective=math.inf, error=str(exc)))
            continue
        if len(positions) < 2:
            out.append(MemberResult(member=member, objective=math.inf,
                                    error='the identifier accepted fewer than 2 samples'))
            continue
        s = scores(problem, history, positions, varying, divergences, metrics)
        notes = ()
        if metrics and 'claims' in metrics and problem.stop - problem.start == len(
                problem.samples['t_ns']):
            held, notes = thesis_claims(problem.scenario(member), history)
            s |= held
        out.append(MemberResult(member=member, objective=objective_value(problem, s), scores=s,
                                notes=notes))
    return out
