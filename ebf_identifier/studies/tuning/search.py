"""The gain space on a log scale, and CMA-ES over it (the ``cma`` package).

:class:`GainSpace` maps a point ``z`` (one coordinate per tuned gain, ``log10`` of it, and
``log10 |c|`` when C = c I is tuned) to a member: the dotted overrides of
``identifier.Gamma``, ``identifier.Lambda`` (and ``identifier.C``) over the problem's
parameters. Every coordinate lies within its bounds (CMA-ES's bound handling).

:func:`cma_search` is the tuner's loop: ask a generation of points, evaluate them as **one
batch** (one call of ``evaluate``: :func:`~.batch.evaluate_batch` in-process or one Dask
task), tell the objectives, until the budget of member evaluations is spent. With a seed
the search is reproducible: the same seed, problem and budget give the same members in the
same order, in-process or on a cluster. The starting point (the problem's own gains) is
injected into the first generation, so the best member is never worse than it.
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.errors import UserError
from ebf_identifier.studies.tuning.objectives import PENALTY_NON_FINITE

__all__ = ['GainSpace', 'Generation', 'SearchResult', 'cma_search']


@dataclass(frozen=True)
class GainSpace:
    """The tuned gains of a problem, on a log scale within bounds.

    :param elements: the elements whose gains (Gamma for ``g..``, Lambda for ``h..``) are
        tuned, e.g. ``('g21', 'g22')``.
    :param base: the problem's flat parameters (their Gamma, Lambda, C are the starting
        point and keep every untuned entry).
    :param tune_c: also tune C = c I (c < 0).
    :param gain_bounds: (lowest, highest) gain, both > 0.
    :param c_bounds: (lowest, highest) |c|, 1/s, both > 0.
    """

    elements: tuple
    base: dict
    tune_c: bool = False
    gain_bounds: tuple = (1e-2, 1e4)
    c_bounds: tuple = (0.5, 200.0)
    n: int = field(init=False)
    m: int = field(init=False)

    def __post_init__(self):
        for what, (lo, hi) in (('gain bounds', self.gain_bounds),
                               ('C bounds', self.c_bounds)):
            if not (0 < lo < hi and math.isfinite(hi)):
                raise UserError(f'{what} {lo!r}, {hi!r}: expected 0 < low < high')
        if not self.elements and not self.tune_c:
            raise UserError('nothing to tune: no element in --vary and no --tune-c')
        n = int(round(math.sqrt(len(self.base['identifier.C']))))
        m = len(self.base['identifier.Lambda']) // n
        object.__setattr__(self, 'n', n)
        object.__setattr__(self, 'm', m)

    @property
    def names(self) -> list[str]:
        """The coordinates' names: the elements, then ``'C'`` if tuned."""
        return list(self.elements) + (['C'] if self.tune_c else [])

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of ``z`` (log10)."""
        lo = [math.log10(self.gain_bounds[0])] * len(self.elements)
        hi = [math.log10(self.gain_bounds[1])] * len(self.elements)
        if self.tune_c:
            lo.append(math.log10(self.c_bounds[0]))
            hi.append(math.log10(self.c_bounds[1]))
        return np.array(lo), np.array(hi)

    def start(self) -> np.ndarray:
        """The point of the problem's own gains (clipped into the bounds; the middle of the
        bounds for a gain that is 0, e.g. one that was scheduled)."""
        lo, hi = self.bounds
        z = []
        for j, name in enumerate(self.names):
            if name == 'C':
                c = -float(np.mean(np.diag(self._matrix('identifier.C', self.n))))
                v = c if c > 0 else 0.0
            else:
                key, cols, r, c = self._where(name)
                v = float(self.base[key][r * cols + c])
            z.append(math.log10(v) if v > 0 else 0.5 * (lo[j] + hi[j]))
        return np.clip(np.array(z), lo, hi)

    def _matrix(self, key: str, cols: int) -> np.ndarray:
        return np.array(self.base[key], dtype=float).reshape(-1, cols)

    def _where(self, name: str):
        which, r, c = element_index(name, self.n, self.m)
        return ('identifier.Gamma', self.n, r, c) if which == 'G' else \
            ('identifier.Lambda', self.m, r, c)

    def values(self, z) -> dict:
        """``{name: value}`` of point ``z``: the gains, and ``'C'`` as c (negative)."""
        z = np.asarray(z, dtype=float)
        out = {}
        for j, name in enumerate(self.names):
            v = float(10.0 ** z[j])
            out[name] = -v if name == 'C' else v
        return out

    def member(self, z) -> dict:
        """The member of point ``z``: dotted overrides of Gamma, Lambda (and C)."""
        gamma = [float(v) for v in self.base['identifier.Gamma']]
        lam = [float(v) for v in self.base['identifier.Lambda']]
        out = {}
        for name, v in self.values(z).items():
            if name == 'C':
                out['identifier.C'] = [float(v) if i == j else 0.0
                                       for i in range(self.n) for j in range(self.n)]
                continue
            key, cols, r, c = self._where(name)
            (gamma if key == 'identifier.Gamma' else lam)[r * cols + c] = v
        out['identifier.Gamma'] = gamma
        out['identifier.Lambda'] = lam
        return out


@dataclass
class Generation:
    """One generation: its points, their values and results."""

    index: int
    points: list
    values: list
    results: list


@dataclass
class SearchResult:
    """The whole search: every generation, the best member, the evaluations spent."""

    space: GainSpace
    generations: list
    seed: int
    popsize: int

    def evaluated(self):
        """Every (generation, values, result), in order."""
        for g in self.generations:
            for v, r in zip(g.values, g.results):
                yield g.index, v, r

    @property
    def best(self):
        """``(values, result)`` of the lowest objective (the first of equals)."""
        best = None
        for _, v, r in self.evaluated():
            if best is None or r.objective < best[1].objective:
                best = (v, r)
        return best

    @property
    def evaluations(self) -> int:
        """Members evaluated."""
        return sum(len(g.results) for g in self.generations)


def cma_search(evaluate, space: GainSpace, budget: int, seed: int = 1,
               popsize: int | None = None, sigma0: float | None = None) -> SearchResult:
    """CMA-ES over ``space``: ask, ``evaluate(members)`` as one batch, tell.

    :param evaluate: ``evaluate(list of members) -> list of MemberResult`` (in order).
    :param budget: member evaluations at most (whole generations; at least one); the search
        ends earlier when CMA-ES stops by itself (converged).
    :param seed: >= 1 (``cma`` takes 0 as "from the clock").
    :param popsize: members per generation (default ``cma``'s, 4 + 3 ln d).
    :param sigma0: initial step in decades (default a quarter of the widest bound range).
    """
    import cma
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 1:
        raise UserError(f'--seed {seed!r}: expected an integer >= 1 (cma takes 0 as "from '
                        'the clock")')
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise UserError(f'--budget {budget!r}: expected a number of evaluations >= 1')
    lo, hi = space.bounds
    z0 = space.start()
    d = len(z0)
    # cma does not take one dimension: a second coordinate, ignored, makes it two
    pad = d == 1
    if pad:
        lo, hi, z0 = np.append(lo, 0.0), np.append(hi, 1.0), np.append(z0, 0.5)
    sigma = sigma0 if sigma0 is not None else 0.25 * float(np.max(hi - lo))
    opts = {'bounds': [list(lo), list(hi)], 'seed': seed, 'verbose': -9,
            'CMA_stds': list((hi - lo) / np.max(hi - lo))}
    if popsize is not None:
        if popsize < 2:
            raise UserError(f'--popsize {popsize!r}: expected >= 2')
        opts['popsize'] = int(popsize)
    es = cma.CMAEvolutionStrategy(list(z0), sigma, opts)
    # the starting gains are one member of the first generation: the tuned gains are never
    # worse on the fitted part than the scenario's own
    es.inject([list(z0)], force=True)
    lam = es.popsize
    result = SearchResult(space=space, generations=[], seed=seed, popsize=lam)
    spent = 0
    while spent == 0 or spent + lam <= budget:
        asked = es.ask()
        points = [np.asarray(p, dtype=float)[:d] for p in asked]
        results = list(evaluate([space.member(z) for z in points]))
        f = [r.objective if math.isfinite(r.objective) else 10 * PENALTY_NON_FINITE
             for r in results]
        es.tell(asked, f)
        result.generations.append(Generation(index=len(result.generations), points=points,
                                             values=[space.values(z) for z in points],
                                             results=results))
        spent += lam
        if es.stop():                   # converged (tolfun, tolx, ...): no budget set in cma
            break
    return result
