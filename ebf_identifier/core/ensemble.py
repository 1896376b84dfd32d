"""K identifiers on the same samples, advanced in one vectorised numpy step per sample.

An :class:`Ensemble` holds K members that share the samples ``(t_ns, x, u)`` but differ in
what a tuner or a sweep varies: the gains Gamma, Lambda and their schedules, the varying
elements, the initial values G0, H0, C and P, the robust adaptive laws (:mod:`.laws`), the
divergence guard (``bound``, ``on_divergence``, ``checkpoint_interval``) and the linear model
A, B. Each member gives what a single :class:`~.identifier.Identifier` with its settings
gives on the same samples, and for the Lyapunov identifier bit for bit: every operation of
the single path is done on a stack of K members with the same numpy operation (``np.matmul``
on stacks of matrices rounds as on one matrix; the element-wise products and the RK4 and
Hamming combinations are the same expressions), so the estimates are identical, not merely
close (``tests/unit/test_ensemble.py`` checks it for random gain sets).

What is shared and what is per member:

- *shared* (they decide what happens to a sample, so they must be equal for all members,
  else :class:`~ebf_identifier.core.errors.ConfigError`): n, m, the integrator, ``dt``,
  ``max_gap``, ``x_max``, ``u_max``, ``max_jump`` and the run's length. Admission
  (:mod:`.admission`), the timeline rule and the gap rule are therefore decided once per
  sample, and a rejected sample raises :class:`~.admission.SampleRejected` and changes no
  member, as for one identifier;
- *per member*: everything that depends on the member's state. The divergence guard checks
  every member after every step; a diverging member is marked (:attr:`Ensemble.divergences`,
  :attr:`Ensemble.last_divergence`), goes back to its own checkpoint (or G0, H0), and its
  Hamming history alone starts again (RK4 start-up steps for that member while the others
  go on with Hamming steps): the other members are not touched.

Integrators: ``'rk4'`` and ``'hamming'``. ``'hpcg'`` controls its sub-step by the error of
the whole state, so each member would take its own sub-steps: it is refused (use single
identifiers). The identifiability monitor (:mod:`.identifiability`) leaves the estimates
unchanged unless it freezes elements; a member with ``freeze_unexcited`` is refused, any other
monitor setting is ignored (the ensemble produces no identifiability reports).

The discrete estimators of :mod:`.estimators` (RLS, Kalman, normalised gradient) join the
ensemble through the same API (``methods``), each member as its own
:class:`~.estimators.DiscreteEstimator` stepped in the same sample loop: the results are
exactly those of the single estimator, but their cost is that of K single updates (their
step is a matrix exponential and logarithm per member and sample; vectorising it is the
next step, through a batched ``expm``).

With ``compiled=True`` (or ``EBF_COMPILED=1``) the members' right-hand side and Hamming's
predictor and corrector run as numba kernels (:mod:`.compiled_ensemble`, optional and
opt-in as for the single identifier): a compiled member is the compiled single identifier
bit for bit, and differs from the numpy member in the last bits.

(Over 800 lines: the identifier's sample rules, RK4 and Hamming with a history per member,
the laws and the guard on a stack share one state, which is clearest in one class, as in
:mod:`.identifier`.)

Use::

    ens = Ensemble.from_overrides(scenario.identifier, [{'Gamma': g} for g in gammas],
                                  A=scenario.A, B=scenario.B)
    res = ens.run(samples['t_ns'], samples['x'], samples['u'], keep=('e', 'G', 'H'))
    res.G[k], res.history['e'][k], res.diverged[k], res.e_rms[k]
"""

import bisect
from dataclasses import dataclass
import functools
from typing import Sequence

import numpy as np

from ebf_identifier.core.admission import check_sample
from ebf_identifier.core.admission import check_stamp
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.admission import Timeline
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.compiled import enabled_by_environment
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimators import make_estimator
from ebf_identifier.core.identifier import divergence_reason
from ebf_identifier.core.identifier import gap
from ebf_identifier.core.errors import ConfigError

__all__ = ['Ensemble', 'EnsembleResult', 'EnsembleStep', 'HISTORY_FIELDS', 'SHARED_SETTINGS']

#: Settings every member must share: they decide whether and how a sample is taken.
SHARED_SETTINGS = ('integrator', 'dt', 'max_gap', 'x_max', 'u_max', 'max_jump')
#: Per-sample fields :meth:`Ensemble.run` can keep (``keep``).
HISTORY_FIELDS = ('e', 'y', 'G', 'H', 'x_linear')
_INTEGRATORS = ('rk4', 'hamming')


@dataclass(frozen=True)
class EnsembleStep:
    """What :meth:`Ensemble.update` returns for one sample: K members stacked first.

    :ivar index: the sample's index; ``t_ns`` its stamp, ns.
    :ivar y: identifier states (K, n); ``e`` = y - x (K, n); ``x_linear`` (K, n).
    :ivar G: (K, n, n); ``H`` (K, n, m).
    :ivar diverged: (K,) bool, True for the members the guard reset at this sample.
    """

    index: int
    t_ns: int
    y: np.ndarray
    e: np.ndarray
    x_linear: np.ndarray
    G: np.ndarray
    H: np.ndarray
    diverged: np.ndarray


@dataclass(frozen=True)
class EnsembleResult:
    """What :meth:`Ensemble.run` returns: K members stacked first.

    :ivar G: final G of every member (K, n, n); ``H`` (K, n, m).
    :ivar index: indices (N',) of the samples kept in ``history`` (every ``stride``-th
        accepted one); ``t_ns`` their stamps (N',), ns; ``rows`` their positions (N',) in
        the arrays given to :meth:`Ensemble.run`.
    :ivar history: the kept fields (``keep``): ``'e'``, ``'y'``, ``'x_linear'``
        (K, N', n), ``'G'`` (K, N', n, n), ``'H'`` (K, N', n, m).
    :ivar e_rms: root mean square of e over every accepted sample (not only the kept
        ones), per member and state (K, n), units of the states.
    :ivar diverged: (K,) bool: the guard reset the member at least once in this run.
    :ivar divergences: (K,) int: guard interventions so far (since construction).
    :ivar last_divergence: per member, ``(index, reason)`` of the last one, or None.
    :ivar samples: accepted samples in this run; ``rejected``: ``(index, reason)`` of the
        samples skipped (``skip_rejected=True``).
    """

    G: np.ndarray
    H: np.ndarray
    index: np.ndarray
    t_ns: np.ndarray
    rows: np.ndarray
    history: dict
    e_rms: np.ndarray
    diverged: np.ndarray
    divergences: np.ndarray
    last_divergence: list
    samples: int
    rejected: list

    @property
    def K(self) -> int:
        """Number of members."""
        return self.G.shape[0]


def _reference_mv(M, v):
    """Row by row ``M[k] @ v[k]`` (or ``M[k] @ v`` for one shared vector): the single path."""
    return np.array([M[k] @ (v if v.ndim == 1 else v[k]) for k in range(len(M))])


@functools.lru_cache(maxsize=None)
def _fast_products(r: int, c: int) -> tuple[bool, bool]:
    """Whether, for (r, c) matrices, ``einsum('kij,kj->ki')`` and a flat (k r, c) @ (c,)
    product give what ``M[k] @ v`` gives bit for bit.

    They are several times faster than ``np.matmul`` on a stack of small matrices, but they
    sum in the order of other kernels, which agrees with the single product for some shapes
    and not others (it depends on numpy's and the BLAS's kernels, not on the values); so
    each is checked once per shape on random stacks and used only where it agrees.
    """
    rng = np.random.default_rng(0)
    per, flat = True, True
    for K in (257, 1024):
        M = rng.standard_normal((K, r, c))
        v = rng.standard_normal((K, c))
        w = rng.standard_normal(c)
        per &= np.array_equal(np.einsum('kij,kj->ki', M, v), _reference_mv(M, v))
        flat &= np.array_equal((M.reshape(K * r, c) @ w).reshape(K, r), _reference_mv(M, w))
    return bool(per), bool(flat)


def _mv(M, v, fast):
    """``M[k] @ v[k]`` per member (M (k, r, c), v (k, c)), as the single path rounds it."""
    if fast:
        return np.einsum('kij,kj->ki', M, v)
    return np.matmul(M, v[:, :, None])[:, :, 0]


def _mv_shared(M, v, fast):
    """``M[k] @ v`` per member with one vector v (c,), as the single path rounds it."""
    if fast:
        k, r, c = M.shape
        return (M.reshape(k * r, c) @ v).reshape(k, r)
    return np.matmul(M, v)


def _equal(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is None and b is None or (a is not None and b is not None
                                           and np.array_equal(a, b))
    return a == b


def _rows(sel, arr):
    """``arr`` restricted to the member rows ``sel`` (a slice(None) keeps the array)."""
    return arr if isinstance(sel, slice) else arr[sel]


class _Members:
    """The per-member parameters of the vectorised (Lyapunov) members, stacked, and the same
    for a subset of them (:meth:`take`): what :meth:`Ensemble._rhs` reads."""

    def __init__(self, configs, A, B):
        K = len(configs)
        c0 = configs[0]
        n, m = c0.n, c0.m
        self.K, self.n, self.m = K, n, m
        stack = np.stack
        self.C = stack([c.C for c in configs])
        self.P = stack([c.P for c in configs])
        self.A = A
        self.B = B
        # Gamma and Lambda side by side per member (K, n n + n m), as vec(G), vec(H) in the
        # state: the gains of eq. 30 and 31 in one product
        self.gains_base = np.concatenate([stack([c.gamma_base.ravel() for c in configs]),
                                          stack([c.lambda_base.ravel() for c in configs])],
                                         axis=1)
        self.G0 = stack([c.G0.ravel() for c in configs])
        self.H0 = stack([c.H0.ravel() for c in configs])
        self.bound = np.array([c.bound for c in configs])
        self.interval = np.array([c.checkpoint_interval for c in configs])
        self.use_last = np.array([c.on_divergence == 'last' for c in configs])
        # schedules: members with the same table get the same scheduled values
        groups: dict = {}
        for k, c in enumerate(configs):
            if c._table:
                groups.setdefault(c._table, []).append(k)
        self.schedules = [(slice(None) if len(ks) == K else np.array(ks), table)
                          for table, ks in groups.items()]
        # the robust laws (core.laws), per group of the members that have it
        laws = [c.robust_law for c in configs]
        self.norm = self._group(laws, 'norm', lambda v: (v[0], v[1]))
        self.dead = self._group(laws, 'dead', lambda v: (v[0], v[1], np.array(v[2])))
        self.leak = self._group(laws, 'leak', lambda v: (
            v[0], v[1], v[2], v[3], np.array(v[4]), np.array(v[5] == 'e1')))
        self.box = self._group(laws, 'box', lambda v: v)

    @staticmethod
    def _group(laws, name, parts):
        """``(rows, stacked parts...)`` of the members whose law has ``name``, or None."""
        ks = [k for k, law in enumerate(laws) if law is not None and getattr(law, name)]
        if not ks:
            return None
        stacked = [np.stack(p) for p in zip(*(parts(getattr(laws[k], name)) for k in ks))]
        rows = slice(None) if len(ks) == len(laws) else np.array(ks)
        return (rows, *stacked)

    def take(self, sel: np.ndarray) -> '_Members':
        """The parameters of the members ``sel`` (indices), for a step of a subset."""
        sub = object.__new__(_Members)
        sub.K, sub.n, sub.m = len(sel), self.n, self.m
        for name in ('C', 'P', 'gains_base'):
            setattr(sub, name, getattr(self, name)[sel])
        sub.A = self.A if self.A.ndim == 2 else self.A[sel]
        sub.B = self.B if self.B.ndim == 2 else self.B[sel]
        where = np.full(self.K, -1)
        where[sel] = np.arange(len(sel))
        for name in ('norm', 'dead', 'leak', 'box'):
            group = getattr(self, name)
            if group is None:
                setattr(sub, name, None)
                continue
            rows = np.arange(self.K) if isinstance(group[0], slice) else group[0]
            inside = where[rows] >= 0
            if not inside.any():
                setattr(sub, name, None)
                continue
            local = where[rows[inside]]
            rows_sub = slice(None) if len(local) == sub.K else local
            setattr(sub, name, (rows_sub, *(p[inside] for p in group[1:])))
        return sub


class Ensemble:
    """K identifiers on the same samples, one vectorised step per sample.

    :param configs: one :class:`~.config.IdentifierConfig` per member (K >= 1); the
        :data:`SHARED_SETTINGS` must be equal.
    :param A: the linear model's state matrix: (n, n) for all, (K, n, n) per member, or
        None (each member's G0, as :class:`~.identifier.Identifier` does); ``B`` likewise
        (n, m) / (K, n, m) / None (H0).
    :param samples_total: samples in the run (None: unknown), as for the identifier.
    :param methods: per member a :class:`~.estimators.MethodSettings` or None (the Lyapunov
        identifier); a discrete method's member is stepped as its own estimator.
    :param compiled: use the compiled kernels of :mod:`.compiled_ensemble` (numba) for the
        members' right-hand side and Hamming steps when no member has a robust law; None:
        as ``EBF_COMPILED`` says (off unless ``1``). The numpy code is the reference.
    :raises ImportError: ``compiled=True`` without numba.
    :raises ConfigError: no member, different shared settings, ``'hpcg'``, a member with
        ``freeze_unexcited``.
    """

    def __init__(self, configs: Sequence[IdentifierConfig], *, A=None, B=None,
                 samples_total: int | None = None, methods=None,
                 compiled: bool | None = None):
        configs = list(configs)
        if not configs:
            raise ConfigError('expected at least one member, got none', field='configs')
        c0 = configs[0]
        for k, c in enumerate(configs):
            if not isinstance(c, IdentifierConfig):
                raise ConfigError(f'member {k}: expected an IdentifierConfig, got {c!r}',
                                  field='configs')
            if (c.n, c.m) != (c0.n, c0.m):
                raise ConfigError(f'member {k}: n, m = {c.n}, {c.m}; member 0 has '
                                  f'{c0.n}, {c0.m}', field='configs')
            for name in SHARED_SETTINGS:
                if not _equal(getattr(c, name), getattr(c0, name)):
                    raise ConfigError(f'member {k}: {name} = {getattr(c, name)!r} differs from '
                                      f'member 0\'s {getattr(c0, name)!r}; members share how '
                                      f'samples are taken', field=name)
            if c.monitor is not None and c.monitor.enabled and c.monitor.freeze_unexcited:
                raise ConfigError(f'member {k}: freeze_unexcited needs the identifiability '
                                  'monitor of a single identifier', field='monitor')
        if c0.integrator not in _INTEGRATORS:
            raise ConfigError(f'expected one of {list(_INTEGRATORS)} (each member of '
                              f"'{c0.integrator}' would control its own sub-steps), got "
                              f'{c0.integrator!r}', field='integrator')
        methods = [None] * len(configs) if methods is None else list(methods)
        if len(methods) != len(configs):
            raise ConfigError(f'expected {len(configs)} methods (one per member), got '
                              f'{len(methods)}', field='methods')
        self.configs = configs
        self.K = len(configs)
        self.samples_total = None if samples_total is None else int(samples_total)
        n, m = c0.n, c0.m
        self._n, self._m = n, m
        nn, nm = n * n, n * m
        self._sy, self._sg = slice(0, n), slice(n, n + nn)
        self._sh, self._sl = slice(n + nn, n + nn + nm), slice(n + nn + nm, 2 * n + nn + nm)
        self._D = 2 * n + nn + nm
        # (P e)_i for each element of vec(G), vec(H), and the element of [x, u] it multiplies
        # (gathers: np.repeat and np.tile cost some 10 us of Python a call)
        self._rep_gh = np.concatenate([np.repeat(np.arange(n), n), np.repeat(np.arange(n), m)])
        self._tile_gh = np.concatenate([np.tile(np.arange(n), n), n + np.tile(np.arange(m), n)])
        # the faster stacked products where they round as the single path (_fast_products)
        self._fast_n = _fast_products(n, n)
        self._fast_m = _fast_products(n, m)
        self._common = c0
        self._dt_ns = c0.dt_ns
        self._hamming = c0.integrator == 'hamming'
        # the Lyapunov members are vectorised; the discrete ones are single estimators
        lyap = [k for k in range(self.K) if methods[k] is None or methods[k].method == 'lyapunov']
        self._lyap = np.array(lyap, dtype=int)
        self._discrete = [(k, make_estimator(configs[k], methods[k], A=self._member(A, k),
                                             B=self._member(B, k), samples_total=samples_total))
                          for k in sorted(set(range(self.K)) - set(lyap))]
        self._p = None
        if lyap:
            lc = [configs[k] for k in lyap]
            self._p = _Members(lc, self._stack(A, lc, 'A', (n, n), 'G0'),
                               self._stack(B, lc, 'B', (n, m), 'H0'))
        L = len(lyap)
        #: common counters, as the identifier's
        self.samples_missed = 0
        self.gaps = 0
        self.gap_restarts = 0
        self.timeline_restarts = 0
        self._timeline = Timeline()
        self._restart_next = False
        self._restart = False
        self._missed, self._steps = 0, 0.0
        self._last = None
        #: guard interventions per member (K,), and the last one's ``(index, reason)``
        self.divergences = np.zeros(self.K, dtype=int)
        self.last_divergence: list = [None] * self.K
        self._S = None
        self._gains = None
        # x_linear of every member the same (it depends on A, B, u and restarts only)
        self._xl_common = True
        self._min_bound = 0.0 if self._p is None else float(self._p.bound.min())
        if compiled is None:
            compiled = enabled_by_environment()
        #: the compiled kernels (:mod:`.compiled_ensemble`), or None: numpy (also when a
        #: member has a robust law, which the kernels do not have)
        self.kernels = None
        if compiled:
            from ebf_identifier.core.compiled_ensemble import kernels
            p = self._p
            if p is not None and p.norm is None and p.dead is None and p.leak is None \
                    and p.box is None:
                self.kernels = kernels()
        self._ck = np.zeros((L, 2, nn + nm))
        self._nck = np.zeros(L, dtype=int)
        self._ck_index = np.zeros(L, dtype=int)
        self._clear_history()

    @classmethod
    def from_overrides(cls, base: IdentifierConfig, overrides: Sequence[dict], **kwargs):
        """Members from one configuration and per member its changed fields
        (:meth:`~.config.IdentifierConfig.replace`: ``{'Gamma': ..., 'C': ...}``, validated
        by the same rules); ``kwargs`` as for the constructor."""
        return cls([base.replace(**o) for o in overrides], **kwargs)

    # ------------------------------------------------------------------ set-up helpers
    def _stack(self, M, configs, name, shape, default):
        if M is None:
            return np.stack([getattr(c, default) for c in configs])
        M = np.asarray(M, dtype=float)
        if M.shape == shape:
            return M
        if M.shape == (self.K,) + shape:
            return M[self._lyap]
        raise ConfigError(f'expected shape {shape} or {(self.K,) + shape}, got {M.shape}',
                          field=name)

    def _member(self, M, k):
        if M is None:
            return None
        M = np.asarray(M, dtype=float)
        return M[k] if M.ndim == 3 else M

    def _clear_history(self):
        L = len(self._lyap)
        self._ys: list = []
        self._fs: list = []
        self._free: list = []       # buffers (L, D) for the full-stack steps
        self._pc = None
        self._has_pc = np.zeros(L, dtype=bool)
        self._hl = np.zeros(L, dtype=int)        # points of history per member (0..4)
        self._h = None
        self._t_end = None

    @property
    def started(self) -> bool:
        """Whether the first sample has been seen."""
        return self._last is not None

    # ------------------------------------------------------------------ the model
    def _rhs(self, p: _Members, S, x, u, gains, out=None):
        """Eq. 26, 30, 31 and the linear model for the stacked states ``S`` (k, D) of the
        members ``p`` with their gains ``[vec(Gamma), vec(Lambda)]`` (k, n n + n m): the
        identifier's :meth:`~.identifier.Identifier.rhs`, member by member the same
        operations (into ``out`` when given)."""
        if out is None:
            out = np.empty_like(S)
        if self.kernels is not None:
            return self.kernels.rhs(S, np.concatenate((x, u)), gains, p.C, p.P,
                                    p.A if p.A.ndim == 3 else p.A[None],
                                    p.B if p.B.ndim == 3 else p.B[None], out)
        n, m = self._n, self._m
        k = S.shape[0]
        e = S[:, :n] - x
        fn, fs = self._fast_n
        Pe = _mv(p.P, e, fn)
        G = S[:, self._sg].reshape(k, n, n)
        H = S[:, self._sh].reshape(k, n, m)
        # ydot = C (y - x) + G x + H u                       (26)
        out[:, :n] = _mv(p.C, e, fn) + _mv_shared(G, x, fs) + _mv_shared(H, u, self._fast_m[1])
        # Gdot = -Gamma (*) (P e x^T); Hdot = -Lambda (*) (P e u^T)      (30, 31)
        # the outer products as rows of n n + n m elements, vec(Gdot) then vec(Hdot):
        # (P e)_i repeated against [-x tiled n times, -u tiled n times], then the gains;
        # the same products as Gamma_ij ((P e)_i (-x_j)), in loops long enough to be fast
        GHd = out[:, self._sg.start:self._sh.stop]
        np.multiply(Pe[:, self._rep_gh], np.negative(np.concatenate((x, u)))[self._tile_gh],
                    out=GHd)
        np.multiply(gains, GHd, out=GHd)
        Gd = out[:, self._sg]
        Hd = out[:, self._sh]
        if p.norm is not None or p.dead is not None or p.leak is not None or p.box is not None:
            Gd, Hd = Gd.reshape(k, n, n), Hd.reshape(k, n, m)
            self._modify(p, Gd, Hd, G, H, e, Pe, x, u)
        # linear model: x_lin_dot = A x_lin + B u
        xl = S[:, self._sl]
        if p.A.ndim == 2 and p.B.ndim == 2 and self._xl_common:
            # every member's x_linear is the same (no guard has restarted one at x): once
            out[:, self._sl] = p.A @ xl[0] + p.B @ u
        else:
            out[:, self._sl] = np.matmul(p.A, xl[:, :, None])[:, :, 0] + np.matmul(p.B, u)
        return out

    @staticmethod
    def _modify(p: _Members, Gd, Hd, G, H, e, Pe, x, u):
        """:func:`.laws.modify` for the members that have each modification, in its order
        (normalisation, dead zone, leakage, projection)."""
        if p.norm is not None:
            r, mg, mh = p.norm
            shrink = 1.0 - 1.0 / (1.0 + x @ x + u @ u)
            Gd[r] -= shrink * mg * _rows(r, Gd)
            Hd[r] -= shrink * mh * _rows(r, Hd)
        if p.dead is not None:
            r, keep_g, keep_h, d0 = p.dead
            er, per = _rows(r, e), _rows(r, Pe)
            ePe = np.matmul(er[:, None, :], per[:, :, None])[:, 0, 0]
            inside = np.flatnonzero(ePe < d0)
            if inside.size:
                rows = inside if isinstance(r, slice) else r[inside]
                Gd[rows] *= keep_g[inside]
                Hd[rows] *= keep_h[inside]
        if p.leak is not None:
            r, mg, mh, tg, th, rate, e1 = p.leak
            er = _rows(r, e)
            ee = np.matmul(er[:, None, :], er[:, :, None])[:, 0, 0]
            rr = np.where(e1, rate * np.sqrt(ee), rate)[:, None, None]
            Gd[r] -= rr * mg * (_rows(r, G) - tg)
            Hd[r] -= rr * mh * (_rows(r, H) - th)
        if p.box is not None:
            r, lo_g, hi_g, lo_h, hi_h = p.box
            Gr, Hr, Gdr, Hdr = _rows(r, G), _rows(r, H), _rows(r, Gd), _rows(r, Hd)
            Gd[r] = np.where(((Gr >= hi_g) & (Gdr > 0)) | ((Gr <= lo_g) & (Gdr < 0)), 0.0, Gdr)
            Hd[r] = np.where(((Hr >= hi_h) & (Hdr > 0)) | ((Hr <= lo_h) & (Hdr < 0)), 0.0, Hdr)

    def _gains_at(self, x, u):
        """Gamma, Lambda in force for ``x``, ``u`` per member, side by side (K, n n + n m):
        the configurations' :meth:`~.config.IdentifierConfig.gains`, one group of equal
        schedules at a time."""
        p = self._p
        if not p.schedules:
            return p.gains_base
        n, m = self._n, self._m
        gains = p.gains_base.copy()
        # views of the two blocks, written through
        gamma = gains[:, :n * n].reshape(-1, n, n)
        lam = gains[:, n * n:].reshape(-1, n, m)
        for rows, table in p.schedules:
            for is_g, r, c, is_x, j, lower, values, mask in table:
                i = bisect.bisect_right(lower, abs(x[j]) if is_x else abs(u[j])) - 1
                (gamma if is_g else lam)[rows, r, c] = values[i if i > 0 else 0] * mask
        return gains

    # ------------------------------------------------------------------ integration
    def _fun(self, t0, x0, u0, h, x, u):
        """The right-hand side of the interval from sample (x0, u0) to (x, u): the samples
        at the ends, a first-order hold between (as the identifier's ``_step``)."""
        gains = self._gains
        dx, du = x - x0, u - u0

        def fun(tau, S, p=None, sel=None, out=None):
            a = (tau - t0) / h
            if a <= 1e-9:
                xa, ua = x0, u0
            elif a >= 1.0 - 1e-9:
                xa, ua = x, u
            else:
                xa, ua = x0 + a * dx, u0 + a * du
            if sel is None:
                return self._rhs(self._p, S, xa, ua, gains, out=out)
            return self._rhs(p, S, xa, ua, gains[sel])
        return fun

    @staticmethod
    def _rk4(fun, t, y, h, **kw):
        # the same expressions as integrators.rk4_step
        k1 = fun(t, y, **kw)
        k2 = fun(t + 0.5 * h, y + (0.5 * h) * k1, **kw)
        k3 = fun(t + 0.5 * h, y + (0.5 * h) * k2, **kw)
        k4 = fun(t + h, y + h * k3, **kw)
        return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    # The full-stack steps below write into buffers of shape (L, D) taken from a pool and
    # given back when no longer needed: a chain of temporaries of that size costs a fresh
    # allocation (and its page faults) per operation, several times the arithmetic.
    def _buf(self):
        return self._free.pop() if self._free else np.empty((len(self._lyap), self._D))

    def _rk4_full(self, fun, t, y, h):
        """:meth:`_rk4` for every member, the same operations into buffers."""
        buf = self._buf
        k1 = fun(t, y, out=buf())
        a = buf()
        np.add(y, np.multiply(0.5 * h, k1, out=a), out=a)
        k2 = fun(t + 0.5 * h, a, out=buf())
        np.add(y, np.multiply(0.5 * h, k2, out=a), out=a)
        k3 = fun(t + 0.5 * h, a, out=buf())
        np.add(y, np.multiply(h, k3, out=a), out=a)
        k4 = fun(t + h, a, out=buf())
        # y + (h/6) (((k1 + 2 k2) + 2 k3) + k4)
        np.add(k1, np.multiply(2.0, k2, out=k2), out=k1)
        np.add(k1, np.multiply(2.0, k3, out=k3), out=k1)
        np.add(k1, k4, out=k1)
        out = buf()
        np.add(y, np.multiply(h / 6.0, k1, out=k1), out=out)
        self._free += [k1, k2, k3, k4, a]
        return out

    def _pmc_full(self, fun, t, h):
        """:meth:`_pmc` for every member (all with a complete history), into buffers."""
        buf = self._buf
        y_n3, y_n2, _, y_n = self._ys[-4:]
        f_n2, f_n1, f_n = self._fs[-3:]
        p, tmp = buf(), buf()
        has = self._has_pc
        if self.kernels is not None:
            # the same expressions, member by member (core.compiled_ensemble)
            mod, c, y = buf(), buf(), buf()
            if self._pc is None:
                pc, has = (y_n, y_n), np.zeros_like(has)
            else:
                pc = self._pc
            self.kernels.predict(y_n3, f_n2, f_n1, f_n, pc[0], pc[1], has, h, p, mod)
            f_m = fun(t + h, mod, out=buf())
            self.kernels.correct(y_n, y_n2, f_m, f_n, f_n1, p, h, c, y)
            self._free += [tmp, f_m, mod] + (list(self._pc) if self._pc is not None else [])
            return p, c, y
        # p = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2}); 2 f_n is kept for the corrector
        two_fn = buf()
        np.subtract(np.multiply(2.0, f_n, out=two_fn), f_n1, out=p)
        np.add(p, np.multiply(2.0, f_n2, out=tmp), out=p)
        np.add(y_n3, np.multiply(4.0 * h / 3.0, p, out=p), out=p)
        mod = p
        if self._pc is not None and has.any():
            mod = buf()
            np.subtract(p, np.multiply(112.0 / 121.0, np.subtract(
                self._pc[0], self._pc[1], out=mod), out=mod), out=mod)
            if not has.all():
                mod[~has] = p[~has]
        f_m = fun(t + h, mod, out=buf())
        c = buf()
        # c = (9 y_n - y_{n-2}) / 8 + 3h/8 (f(m) + 2 f_n - f_{n-1})
        np.divide(np.subtract(np.multiply(9.0, y_n, out=c), y_n2, out=c), 8.0, out=c)
        np.subtract(np.add(f_m, two_fn, out=tmp), f_n1, out=tmp)
        np.add(c, np.multiply(3.0 * h / 8.0, tmp, out=tmp), out=c)
        y = buf()
        # y = c + 9/121 (p - c)
        np.add(c, np.multiply(9.0 / 121.0, np.subtract(p, c, out=y), out=y), out=y)
        self._free += [tmp, f_m, two_fn] + ([mod] if mod is not p else [])
        if self._pc is not None:
            self._free += list(self._pc)
        return p, c, y

    def _on(self, fun, sel, what, t, S):
        """``what(fun, t, S[sel])`` for the members ``sel`` (a slice: all of them)."""
        if isinstance(sel, slice):
            return what(fun, t, S)
        p = self._p.take(sel)
        return what(lambda tau, y: fun(tau, y, p=p, sel=sel), t, S[sel])

    def _step(self, t0, x0, u0, h, x, u):
        """Integrate every member from the previous sample to this one."""
        fun = self._fun(t0, x0, u0, h, x, u)
        S = self._S
        L = S.shape[0]
        with np.errstate(over='ignore', invalid='ignore'):
            if not self._hamming:
                self._S = self._rk4_full(fun, t0, S, h)
            else:
                self._S = self._hamming_step(fun, t0, S, h, L)
        box = self._p.box
        if box is not None:
            # projection: the state never leaves its box (laws.clip)
            r, lo_g, hi_g, lo_h, hi_h = box
            n, m = self._n, self._m
            G = self._S[:, self._sg].reshape(L, n, n)
            H = self._S[:, self._sh].reshape(L, n, m)
            g, hh = _rows(r, G), _rows(r, H)
            # per member, as laws.clip: NaN compares False and is left for the guard
            out = (((g < lo_g) | (g > hi_g)).any(axis=(1, 2))
                   | ((hh < lo_h) | (hh > hi_h)).any(axis=(1, 2)))
            if out.any():
                G[r] = np.clip(g, lo_g, hi_g)
                H[r] = np.clip(hh, lo_h, hi_h)
                if self._hamming:
                    # as Identifier._step: a clipped member's multistep history belongs to
                    # the unclipped path, so it restarts alone (its x_linear then leaves
                    # the others')
                    moved = np.arange(L)[r][out]
                    self._hl[moved] = 0
                    self._xl_common = False

    def _hamming_step(self, fun, t, S, h, L):
        """One step of :class:`~.integrators.Hamming` for every member: RK4 start-up steps
        for the members whose history is short (all of them after a common restart, one
        after its divergence), Hamming's predictor-corrector for the others."""
        same = (self._h is not None and abs(h - self._h) <= 1e-9 * abs(self._h)
                and abs(t - self._t_end) <= 1e-9 * max(abs(h), 1e-300) + 1e-12 * abs(t))
        if not same or not self._ys:
            self._clear_history()
            self._ys = [S]
            self._fs = [fun(t, S, out=self._buf())]
            self._hl[:] = 1
        else:
            fresh = np.flatnonzero(self._hl == 0)
            if fresh.size:
                # a member reset by the guard starts its history again here
                self._ys[-1] = self._ys[-1].copy()
                self._fs[-1] = self._fs[-1].copy()
                self._ys[-1][fresh] = S[fresh]
                self._fs[-1][fresh] = self._on(fun, fresh, lambda f, tt, y: f(tt, y), t, S)
                self._hl[fresh] = 1
                self._has_pc[fresh] = False
        start = self._hl < 4
        if start.all():
            y_next = self._rk4_full(fun, t, S, h)
        elif not start.any():
            p, c, y_next = self._pmc_full(fun, t, h)
            self._pc = (p, c)
            self._has_pc[:] = True
        else:
            ham = np.flatnonzero(~start)
            p, c, y_h = self._pmc(fun, t, h, ham)
            y_next = np.empty_like(S)
            y_next[ham] = y_h
            rk = np.flatnonzero(start)
            y_next[rk] = self._on(fun, rk, lambda f, tt, y: self._rk4(f, tt, y, h), t, S)
            pp = np.zeros_like(S) if self._pc is None else self._pc[0].copy()
            cc = np.zeros_like(S) if self._pc is None else self._pc[1].copy()
            pp[ham], cc[ham] = p, c
            self._pc = (pp, cc)
            self._has_pc[~start] = True
        self._h, self._t_end = h, t + h
        self._ys.append(y_next)
        self._fs.append(fun(t + h, y_next, out=self._buf()))
        if len(self._ys) > 4:
            self._free.append(self._ys.pop(0))
        if len(self._fs) > 3:
            self._free.append(self._fs.pop(0))
        self._hl = np.minimum(self._hl + 1, 4)
        return y_next

    def _pmc(self, fun, t, h, sel):
        """:func:`~.integrators.hamming_pmc` for the members ``sel`` (history complete)."""
        y_n3, y_n2, _, y_n = (_rows(sel, y) for y in self._ys[-4:])
        f_n2, f_n1, f_n = (_rows(sel, f) for f in self._fs[-3:])
        p = y_n3 + (4.0 * h / 3.0) * (2.0 * f_n - f_n1 + 2.0 * f_n2)
        has = _rows(sel, self._has_pc)
        if self._pc is None or not has.any():
            mod = p
        else:
            mod = p - (112.0 / 121.0) * (_rows(sel, self._pc[0]) - _rows(sel, self._pc[1]))
            if not has.all():
                mod = np.where(has[:, None], mod, p)
        if isinstance(sel, slice):
            f_m = fun(t + h, mod)
        else:
            sub = self._p.take(sel)
            f_m = fun(t + h, mod, p=sub, sel=sel)
        c = (9.0 * y_n - y_n2) / 8.0 + (3.0 * h / 8.0) * (f_m + 2.0 * f_n - f_n1)
        return p, c, c + (9.0 / 121.0) * (p - c)

    # ------------------------------------------------------------------ the guard
    def _guard(self, index, x):
        """The identifier's divergence guard, member by member; returns the reset mask."""
        p, S = self._p, self._S
        sl = self._sl
        with np.errstate(invalid='ignore'):
            # two reductions when every member is inside the smallest bound (NaN fails it)
            mb = self._min_bound
            if S.max() <= mb and -mb <= S.min():
                ok = np.ones(S.shape[0], dtype=bool)
            else:
                ok = (np.abs(S[:, :sl.start]).max(axis=1) <= p.bound) & np.isfinite(
                    S[:, sl]).all(axis=1)
        if ok.all():
            due = index - self._ck_index >= p.interval
            if due.any():
                self._checkpoint(np.flatnonzero(due), index)
            return ok
        due = np.flatnonzero(ok & (index - self._ck_index >= p.interval))
        if due.size:
            self._checkpoint(due, index)
        bad = np.flatnonzero(~ok)
        S = S.copy()
        for j in bad:
            k = self._lyap[j]
            self.divergences[k] += 1
            self.last_divergence[k] = (int(index), divergence_reason(
                S[j], self._n, self._m, float(p.bound[j])))
            if p.use_last[j] and self._nck[j]:
                gh = self._ck[j, 0].copy()
                self._nck[j] = 1
            else:
                gh = np.concatenate([p.G0[j], p.H0[j]])
            xl = S[j, sl].copy()
            good = np.isfinite(xl).all() and np.abs(xl).max() <= p.bound[j]
            S[j, self._sy] = x
            S[j, self._sg.start:self._sh.stop] = gh
            S[j, sl] = xl if good else x
            # its history restarts alone, so its x_linear leaves the others'
            self._xl_common = False
            self._ck_index[j] = index
        self._S = S
        self._hl[bad] = 0
        return ok

    def _checkpoint(self, rows, index):
        gh = self._S[rows, self._sg.start:self._sh.stop]
        two = self._nck[rows] == 2
        self._ck[rows[two], 0] = self._ck[rows[two], 1]
        self._ck[rows, 1] = gh
        self._nck[rows] = 2
        self._ck_index[rows] = index

    # ------------------------------------------------------------------ samples
    def _advance(self, index, t_ns, x, u):
        """Take one admitted sample for every vectorised member; the reset mask (L,)."""
        L = len(self._lyap)
        reset = np.zeros(L, dtype=bool)
        if self._S is None:
            p = self._p
            S = np.empty((L, self._D))
            S[:, self._sy] = x
            S[:, self._sg] = p.G0
            S[:, self._sh] = p.H0
            S[:, self._sl] = x
            self._S = S
            self._ck[:, 0] = np.concatenate([p.G0, p.H0], axis=1)
            self._nck[:] = 1
            self._ck_index[:] = index
            self._gains = self._gains_at(x, u)
            return reset
        li, t0_ns, x0, u0 = self._last
        h_ns = t_ns - t0_ns
        if self._restart or (self._missed > 0 and self._steps > self._common.max_gap):
            S = self._S.copy()
            S[:, self._sy] = x
            S[:, self._sl] = x
            self._S = S
            self._clear_history()
        else:
            self._step(seconds(t0_ns), x0, u0, seconds(h_ns), x, u)
        self._gains = self._gains_at(x, u)
        return ~self._guard(index, x)

    def _take(self, index, t_ns, x, u):
        """Admission (once for all members), the common counters, then every member."""
        cfg = self._common
        try:
            check_sample(index, t_ns, x, u, self._last, cfg, self.samples_total)
        except SampleRejected as exc:
            if not (exc.confirmable and self._timeline.offer(index, t_ns, self._dt_ns,
                                                             cfg.max_jump)):
                raise
            self.timeline_restarts += 1
            self._restart_next = True
        else:
            self._timeline.clear()
        first = self._last is None
        self._restart = False
        if first:
            self.samples_missed += max(int(index), 0)
        else:
            li, t0_ns = self._last[0], self._last[1]
            h_ns = t_ns - t0_ns
            missed, steps = gap(index, li, h_ns, self._dt_ns)
            if missed > 0:
                self.gaps += 1
                self.samples_missed += missed
            self._missed, self._steps = missed, steps
            if self._restart_next or (missed > 0 and steps > cfg.max_gap):
                self.gap_restarts += int(not self._restart_next)
                self._restart = True
            self._restart_next = False
        reset = None
        if len(self._lyap):
            reset = self._advance(index, t_ns, x, u)
        self._last = (index, t_ns, x, u)
        outs = []
        for k, est in self._discrete:
            before = est.divergences
            outs.append((k, est._admit(index, t_ns, x.copy(), u.copy()),
                         est.divergences != before))
            self.divergences[k] = est.divergences
            self.last_divergence[k] = est.last_divergence
        return reset, outs

    def _stacked(self, reset, outs, x):
        """Per-member y, x_linear, G, H, diverged (K first) after a sample."""
        n, m, K = self._n, self._m, self.K
        y = np.empty((K, n))
        xl = np.empty((K, n))
        G = np.empty((K, n, n))
        H = np.empty((K, n, m))
        div = np.zeros(K, dtype=bool)
        if len(self._lyap):
            S, r = self._S, self._lyap
            y[r] = S[:, self._sy]
            xl[r] = S[:, self._sl]
            G[r] = S[:, self._sg].reshape(-1, n, n)
            H[r] = S[:, self._sh].reshape(-1, n, m)
            div[r] = reset
        for k, est, d in outs:
            y[k], xl[k], G[k], H[k], div[k] = est.y, est.x_linear, est.G, est.H, d
        return y, xl, G, H, div

    def update(self, t_ns: int, x, u, index: int | None = None) -> EnsembleStep:
        """Take one sample for every member (as :meth:`~.identifier.Identifier.update`).

        :raises SampleRejected: the sample is unusable; no member changes.
        """
        t_ns = check_stamp(t_ns)
        x = np.array(x, dtype=float).ravel()
        u = np.array(u, dtype=float).ravel()
        if index is None:
            index = 0 if self._last is None else self._last[0] + 1
        reset, outs = self._take(int(index), t_ns, x, u)
        y, xl, G, H, div = self._stacked(reset, outs, x)
        return EnsembleStep(index=int(index), t_ns=t_ns, y=y, e=y - x, x_linear=xl, G=G, H=H,
                            diverged=div)

    def run(self, t_ns, X, U, index=None, *, keep: Sequence[str] = ('e', 'G', 'H'),
            stride: int = 1, skip_rejected: bool = False) -> EnsembleResult:
        """Take N samples for every member; each member's estimates are those of
        :meth:`~.identifier.Identifier.run` with its settings.

        :param t_ns: stamps, integer ns (N,); ``X`` (N, n); ``U`` (N, m); ``index`` (N,)
            (default: after the last one).
        :param keep: fields kept per sample (:data:`HISTORY_FIELDS`); memory is
            K x N / stride x the field's size x 8 bytes.
        :param stride: keep every ``stride``-th accepted sample (the first one always).
        :param skip_rejected: skip a rejected sample (counted in ``rejected``) instead of
            raising :class:`~.admission.SampleRejected`, as the identifier node does.
        """
        t_ns = np.asarray(t_ns).ravel()
        if t_ns.size and t_ns.dtype.kind not in 'iu':
            raise TypeError(f't_ns: expected integer nanoseconds (see core.clock), got an '
                            f'array of {t_ns.dtype}')
        bad = [f for f in keep if f not in HISTORY_FIELDS]
        if bad:
            raise ValueError(f'keep: expected some of {list(HISTORY_FIELDS)}, got {bad[0]!r}')
        if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
            raise ValueError(f'stride: expected an integer >= 1, got {stride!r}')
        N, n, m, K = len(t_ns), self._n, self._m, self.K
        X = np.asarray(X, dtype=float).reshape(N, n)
        U = np.asarray(U, dtype=float).reshape(N, m)
        start = 0 if self._last is None else self._last[0] + 1
        idx = np.arange(start, start + N) if index is None else np.asarray(index, dtype=int)
        rows = (N + stride - 1) // stride
        dims = {'e': (n,), 'y': (n,), 'x_linear': (n,), 'G': (n, n), 'H': (n, m)}
        hist = {f: np.empty((K, rows) + dims[f]) for f in keep}
        kept_i, kept_t, kept_r = [], [], []
        sq = np.zeros((K, n))
        # with every member vectorised (no discrete one: no ``outs``), its fields are columns
        # of the stacked state
        where = {'y': (self._sy, (K, n)), 'x_linear': (self._sl, (K, n)),
                 'G': (self._sg, (K, n, n)), 'H': (self._sh, (K, n, m)), 'e': (None, None)}
        views = [(f, *where[f]) for f in keep]
        before = self.divergences.copy()
        rejected = []
        accepted = 0
        for k in range(N):
            xk, uk = X[k].copy(), U[k].copy()
            try:
                reset, outs = self._take(int(idx[k]), int(t_ns[k]), xk, uk)
            except SampleRejected as exc:
                if not skip_rejected:
                    raise
                rejected.append((int(idx[k]), exc.reason))
                continue
            want = accepted % stride == 0
            accepted += 1
            if not outs:
                # every member vectorised: e^2 accumulated, the kept fields copied from the
                # stacked state (no per-member arrays as _stacked makes them)
                S = self._S
                e = S[:, :n] - xk
                sq += e * e
                if want:
                    row = len(kept_i)
                    for f, cols, shape in views:
                        hist[f][:, row] = e if f == 'e' else S[:, cols].reshape(shape)
                    kept_i.append(int(idx[k]))
                    kept_t.append(int(t_ns[k]))
                    kept_r.append(k)
                continue
            y, xl, G, H, _ = self._stacked(reset, outs, xk)
            e = y - xk
            sq += e * e
            if want:
                row = len(kept_i)
                for f, v in (('e', e), ('y', y), ('x_linear', xl), ('G', G), ('H', H)):
                    if f in hist:
                        hist[f][:, row] = v
                kept_i.append(int(idx[k]))
                kept_t.append(int(t_ns[k]))
                kept_r.append(k)
        hist = {f: v[:, :len(kept_i)] for f, v in hist.items()}
        G, H = self.coefficients()
        return EnsembleResult(
            G=G, H=H, index=np.array(kept_i, dtype=np.int64),
            t_ns=np.array(kept_t, dtype=np.int64), rows=np.array(kept_r, dtype=int),
            history=hist,
            e_rms=np.sqrt(sq / max(accepted, 1)), diverged=self.divergences > before,
            divergences=self.divergences.copy(), last_divergence=list(self.last_divergence),
            samples=accepted, rejected=rejected)

    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of every member's current G (K, n, n) and H (K, n, m); G0, H0 before the
        first sample."""
        n, m = self._n, self._m
        G = np.stack([c.G0 for c in self.configs]).astype(float)
        H = np.stack([c.H0 for c in self.configs]).astype(float)
        if self._S is not None:
            G[self._lyap] = self._S[:, self._sg].reshape(-1, n, n)
            H[self._lyap] = self._S[:, self._sh].reshape(-1, n, m)
        for k, est in self._discrete:
            s = est.state_vector()
            if s is not None:
                G[k], H[k] = s[est._sg].reshape(n, n), s[est._sh].reshape(n, m)
        return G, H
