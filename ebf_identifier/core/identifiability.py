"""The identifiability monitor: which varying elements of G and H the recent data supports.

The identifier fits row i of ``ydot = C e + G x + H u`` through the regressor
``phi = [x; u]`` (n + m). Over a sliding window of ``window`` seconds the monitor keeps the
(uncentred) Gram matrix ``S = sum_k phi_k phi_k^T`` by recursive sums: the samples that
entered the window since the last report add ``B_in^T B_in`` and those that left it subtract
``B_out^T B_out`` (one matrix product each, at the report), so a sample costs O((n + m)^2),
not a recomputation of the window; between reports a sample is only written into a ring
buffer. To bound the rounding of the running difference, ``S`` is summed afresh from the
window's samples once per window length (O((n + m)^2) per sample on average). The model has
no intercept, so the Gram matrix is not centred: a constant non-zero signal is excitation,
two signals proportional to each other are not separable.

At the publishing rate (``rate`` Hz, on sample time, so a live run, a replay and an offline
run report at the same samples) :meth:`Monitor.report` computes from ``S``:

- ``min_eig``: the smallest eigenvalue of the mean Gram ``S / N`` (mixed units of the
  regressors squared) and ``cond``: the condition number of the uncentred correlation
  matrix ``R = D^-1/2 S D^-1/2`` (``D = diag S``) of the excited regressors, unit-free;
  the same per row of G/H over the regressors of its varying elements (``row_min_eig``,
  ``row_cond``);
- per varying element ``(i, j)`` an excitation level ``rms_j * sqrt(1 / (R_i^-1)_jj)``: the
  RMS of the part of ``phi_j`` that the row's other varying regressors do not explain (units
  of ``phi_j``; ``sqrt(1 / (R^-1)_jj) = sqrt(1 - R^2_j|others)``);
- a verdict per element: *unexcited* (``rms_j <= floor_j``, or its adaptation rate below
  ``relative_floor^2`` of its row's fastest, below:
  ``h13 unexcited: u3 constant``), *confounded* (two varying elements of one row whose
  regressors have ``|corr| >= max_corr``: ``g21 and h21 confounded: x1 and u1 collinear
  (|corr| 0.9998)``, or a row whose correlation matrix has ``cond >= max_cond``), else
  *supported*; and one line joining the problems.

The floor is relative (issue 27): an absolute floor in the units of each regressor flagged
the spring's damping step 15 to 20 s after x2 had died out (rms x2 below 1e-3 of its start
at 31 s, the flag at 45 to 50 s). Relative to the adaptation rate: element ``(i, j)``
learns at the rate ``r_ij = gamma_ij P_ii rms_j^2 / |c_ii|`` (its parameter error decays so
under the quasi-static error ``e_i = phi~ phi_j / |c_ii|``), and it is unexcited when
``r_ij <= relative_floor^2 * max_k r_ik`` over the varying elements k of its row (P_ii and
c_ii are the row's and cancel, so only the gains are needed). At equal gains that is
``rms_j <= relative_floor * max_k rms_k``; with the default 1e-3 the row's Gram matrix, in
the gains' metric, then has a condition number above 1e6, the default ``max_cond``: one
resolution limit for a single regressor and for a set of them. The rate and not the raw
regressors, because the gains carry the regressors' units (Table 2 chose them so that Gdot
is of the order of G): the raw comparison flags g12 of the EBF/STOL's row 1 (gamma in rad
against V in ft/s) as unexcited while it adapts well. Without gains (``gains=None``) the
regressors are compared as they are. A row with one varying element has only the absolute
floor.

The eigen-decompositions run only in :meth:`Monitor.report`, not per sample. The default rate,
2 Hz, is a tenth of the default window (5 s): consecutive reports share 90 % of their samples,
so a faster rate shows little more, while the report's cost, amortised, would approach that
of the update itself (``bench/bench_laws.py``).
"""

from dataclasses import dataclass
import math

import numpy as np

from ebf_identifier.core.clock import ns
from ebf_identifier.core.clock import period_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.errors import ConfigError

__all__ = ['CONFOUNDED', 'Identifiability', 'Monitor', 'MonitorConfig', 'SUPPORTED',
           'UNEXCITED', 'monitor_reports', 'regressor_names']

#: Element status codes (``Identifiability.status``).
SUPPORTED, UNEXCITED, CONFOUNDED = 0, 1, 2
#: Default floor of a regressor's RMS (units of the regressor).
_FLOOR = 1e-6


def _positive(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0):
        raise ConfigError(f'expected a finite number > 0, got {value!r}', field=name)
    return float(value)


@dataclass(frozen=True, kw_only=True)
class MonitorConfig:
    """Settings of the monitor (scenario parameters ``identifier.monitor.*``).

    :param enabled: run the monitor.
    :param window: length of the sliding window, s, > 0.
    :param rate: reports per second of sample time, Hz, > 0.
    :param floor: per regressor ``[x; u]`` (n + m values, or one for all) the RMS at or below
        which it counts as unexcited (units of the regressor); empty: 1e-6 each.
    :param relative_floor: an element whose adaptation rate ``gamma_ij rms_j^2`` is at or
        below ``relative_floor^2`` of its row's fastest is unexcited, in [0, 1); 0: off.
    :param max_corr: ``|corr|`` at or above which two regressors are collinear, in (0, 1].
    :param max_cond: condition number of a row's correlation matrix at or above which its
        elements are confounded, > 1.
    :param freeze_unexcited: freeze adaptation of the elements reported unexcited.
    """

    enabled: bool = True
    window: float = 5.0
    rate: float = 2.0
    floor: tuple[float, ...] = ()
    relative_floor: float = 1e-3
    max_corr: float = 0.999
    max_cond: float = 1e6
    freeze_unexcited: bool = False

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ('enabled', 'freeze_unexcited'):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f'expected true or false, got {getattr(self, name)!r}',
                                  field=f'monitor.{name}')
        set_(self, 'window', _positive(self.window, 'monitor.window'))
        set_(self, 'rate', _positive(self.rate, 'monitor.rate'))
        try:
            floor = tuple(float(v) for v in self.floor)
        except (TypeError, ValueError):
            raise ConfigError(f'expected a list of numbers, got {self.floor!r}',
                              field='monitor.floor') from None
        if not all(math.isfinite(v) and v >= 0 for v in floor):
            raise ConfigError(f'expected finite values >= 0, got {list(floor)!r}',
                              field='monitor.floor')
        set_(self, 'floor', floor)
        r = self.relative_floor
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 <= r < 1:
            raise ConfigError(f'expected a number in [0, 1), got {r!r}',
                              field='monitor.relative_floor')
        set_(self, 'relative_floor', float(r))
        c = self.max_corr
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not 0 < c <= 1:
            raise ConfigError(f'expected a number in (0, 1], got {c!r}', field='monitor.max_corr')
        k = self.max_cond
        if isinstance(k, bool) or not isinstance(k, (int, float)) or not (
                math.isfinite(k) and k > 1):
            raise ConfigError(f'expected a finite number > 1, got {k!r}',
                              field='monitor.max_cond')
        set_(self, 'max_corr', float(c))
        set_(self, 'max_cond', float(k))

    def floors(self, n: int, m: int) -> np.ndarray:
        """The floor of each regressor, (n + m,)."""
        if not self.floor:
            return np.full(n + m, _FLOOR)
        if len(self.floor) == 1:
            return np.full(n + m, self.floor[0])
        if len(self.floor) != n + m:
            raise ConfigError(f'expected {n + m} values (n + m, or one for all), got '
                              f'{len(self.floor)}', field='monitor.floor')
        return np.array(self.floor)


def regressor_names(n: int, m: int) -> list[str]:
    """``['x1', ..., 'xn', 'u1', ..., 'um']``."""
    return [f'x{i + 1}' for i in range(n)] + [f'u{j + 1}' for j in range(m)]


@dataclass(frozen=True)
class Identifiability:
    """One report of the monitor (the ``Identifiability`` message, as arrays).

    :ivar index: index of the last sample in the window; ``t_ns`` its stamp, ns.
    :ivar window_samples: samples in the window; ``window_s``: the time it spans, s.
    :ivar regressor_rms: RMS of each regressor ``[x; u]`` over the window, (n + m,).
    :ivar min_eig: smallest eigenvalue of the mean Gram ``S / N``; ``cond``: condition
        number of the correlation matrix of the excited regressors (inf: singular).
    :ivar row_min_eig: per row of G/H (n,), over its varying regressors (nan: none);
        ``row_cond`` likewise.
    :ivar elements: the varying elements; ``excitation``: their excitation levels;
        ``status``: :data:`SUPPORTED`, :data:`UNEXCITED` or :data:`CONFOUNDED`;
        ``reasons``: why ('' when supported); ``frozen``: adaptation frozen (bool).
    :ivar verdict: the problems in one line.
    """

    index: int
    t_ns: int
    window_samples: int
    window_s: float
    regressor_rms: np.ndarray
    min_eig: float
    cond: float
    row_min_eig: np.ndarray
    row_cond: np.ndarray
    elements: tuple[str, ...]
    excitation: np.ndarray
    status: np.ndarray
    reasons: tuple[str, ...]
    frozen: np.ndarray
    verdict: str

    def supported(self) -> list[str]:
        """The elements the window's data supports."""
        return [e for e, s in zip(self.elements, self.status) if s == SUPPORTED]


def _corr_eig(S: np.ndarray, idx: list[int]):
    """Eigen-decomposition of the correlation matrix of regressors ``idx`` of Gram ``S``."""
    sub = S[np.ix_(idx, idx)]
    d = np.sqrt(np.diag(sub))
    R = sub / np.outer(d, d)
    w, V = np.linalg.eigh(0.5 * (R + R.T))
    return R, w, V


def _cond(w: np.ndarray) -> float:
    lo = w.min()
    return float(w.max() / lo) if lo > 0 else math.inf


class Monitor:
    """The sliding-window monitor of :mod:`this module <.identifiability>`.

    :param config: its settings.
    :param n: states; ``m``: inputs.
    :param varying: names of the varying elements (``'g21'``).
    :param gains: ``(Gamma, Lambda)``, (n, n) and (n, m), the adaptation gains that weigh
        the regressors in the relative floor; None: every regressor weighs 1.
    """

    def __init__(self, config: MonitorConfig, n: int, m: int, varying, gains=None):
        self.config = config
        self._gains = None if gains is None else np.hstack(
            [np.asarray(gains[0], float).reshape(n, n), np.asarray(gains[1], float).reshape(n, m)])
        self.n, self.m = n, m
        self._p = n + m
        self._floor = config.floors(n, m)
        self._window_ns = ns(config.window)
        self._period_ns = period_ns(config.rate)
        self._next_ns = None
        # ring buffer of stamps and regressors; absolute sample counts: the window is
        # [lo, count), S covers [lo, synced)
        self._cap = 64
        self._t = np.empty(self._cap, dtype=np.int64)
        self._phi = np.empty((self._cap, self._p))
        self._lo = self._synced = self._count = 0
        self._S = np.zeros((self._p, self._p))
        self._since_exact = 0
        self._names = regressor_names(n, m)
        self.set_elements(varying)

    def set_elements(self, varying) -> None:
        """The varying elements (after a run-time change of ``vary``)."""
        self.elements = tuple(varying)
        # per element: (row, regressor column in [x; u])
        self._where = []
        for name in self.elements:
            which, r, c = element_index(name, self.n, self.m)
            self._where.append((r, c if which == 'G' else self.n + c))

    def add(self, t_ns: int, x, u) -> None:
        """Take one sample's regressor ``[x; u]`` (into the ring buffer; the sums are
        brought up to date at the next report)."""
        if self._count - self._lo == self._cap:
            self._grow()
        i = self._count % self._cap
        self._t[i] = t_ns
        self._phi[i, :self.n] = x
        self._phi[i, self.n:] = u
        self._count += 1

    def _grow(self) -> None:
        rows = np.arange(self._lo, self._count) % self._cap
        t, phi = self._t[rows], self._phi[rows]
        self._cap *= 2
        self._t = np.empty(self._cap, dtype=np.int64)
        self._phi = np.empty((self._cap, self._p))
        new = np.arange(self._lo, self._count) % self._cap
        self._t[new], self._phi[new] = t, phi

    def _rows(self, a: int, b: int) -> np.ndarray:
        return self._phi[np.arange(a, b) % self._cap]

    def _sync(self) -> None:
        """S of the window ending at the last sample: add the samples that entered, subtract
        those that left (recursive sums), or sum afresh once per window length."""
        count = self._count
        if count == 0:
            return
        start = int(self._t[(count - 1) % self._cap]) - self._window_ns
        lo = self._lo
        while lo < count - 1 and self._t[lo % self._cap] <= start:
            lo += 1
        self._since_exact += count - self._synced
        if self._since_exact >= count - lo:
            block = self._rows(lo, count)
            self._S = block.T @ block
            self._since_exact = 0
        else:
            # S += B_in^T B_in - B_out^T B_out
            new = self._rows(self._synced, count)
            old = self._rows(self._lo, lo)
            self._S += new.T @ new - old.T @ old
        self._lo, self._synced = lo, count

    def due(self, t_ns: int) -> bool:
        """Whether a report is due at sample stamp ``t_ns`` (every 1/rate s of sample
        time); advances the schedule when it is."""
        if self._next_ns is None or t_ns >= self._next_ns:
            self._next_ns = (t_ns // self._period_ns + 1) * self._period_ns
            return True
        return False

    def report(self, index: int, t_ns: int) -> Identifiability:
        """The report of the current window (eigen-decompositions happen here only)."""
        cfg = self.config
        self._sync()
        N = self._count - self._lo
        S = self._S
        diag = np.maximum(np.diag(S), 0.0)
        rms = np.sqrt(diag / max(N, 1))
        excited = rms > self._floor
        names = self._names
        min_eig = float(np.linalg.eigvalsh(S / max(N, 1)).min()) if N else 0.0
        idx = [int(i) for i in np.flatnonzero(excited)]
        cond = _cond(_corr_eig(S, idx)[1]) if idx else math.inf
        k = len(self.elements)
        excitation = np.zeros(k)
        status = np.full(k, SUPPORTED, dtype=np.int64)
        reasons = [''] * k
        row_min = np.full(self.n, np.nan)
        row_cond = np.full(self.n, np.nan)
        problems = []
        for row in range(self.n):
            mine = [a for a, (r, _) in enumerate(self._where) if r == row]
            if not mine:
                continue
            cols = [self._where[a][1] for a in mine]
            # one element: its Gram is the scalar S_jj (no decomposition needed)
            row_min[row] = (diag[cols[0]] if len(cols) == 1 else float(
                np.linalg.eigvalsh(S[np.ix_(cols, cols)]).min())) / max(N, 1)
            # the floor: absolute, or the adaptation rate gamma_ij rms_j^2 at or below
            # relative_floor^2 of the row's fastest (gains None: 1 each)
            g = np.ones(len(cols)) if self._gains is None else self._gains[row, cols]
            rate = g * rms[cols] ** 2
            top = float(rate.max())
            low = {}
            for a, c, r in zip(mine, cols, rate):
                if not rms[c] > self._floor[c]:
                    why = f'{names[c]} constant (rms {rms[c]:.2g} <= {self._floor[c]:.2g})'
                elif not r > cfg.relative_floor ** 2 * top:
                    why = (f'{names[c]} unexcited against its row (adaptation rate '
                           f'{r / top:.2g} of the fastest <= {cfg.relative_floor ** 2:g})')
                else:
                    continue
                low[a] = c
                status[a] = UNEXCITED
                reasons[a] = why
                problems.append(f'{self.elements[a]} unexcited: {why}')
            live = [(a, c) for a, c in zip(mine, cols) if a not in low]
            if not live:
                continue
            if len(live) == 1:
                row_cond[row], excitation[live[0][0]] = 1.0, rms[live[0][1]]
                continue
            R, w, V = _corr_eig(S, [c for _, c in live])
            row_cond[row] = _cond(w)
            # (R^-1)_jj = sum_k V_jk^2 / w_k; excitation = rms_j / sqrt((R^-1)_jj)
            inv_diag = (V ** 2 / np.maximum(w, 1e-300)).sum(axis=1)
            for (a, c), q in zip(live, inv_diag):
                excitation[a] = rms[c] / math.sqrt(q)
            flagged = set()
            for p in range(len(live)):
                for q in range(p + 1, len(live)):
                    corr = abs(R[p, q])
                    if corr >= cfg.max_corr:
                        (a, ca), (b, cb) = live[p], live[q]
                        why = f'{names[ca]} and {names[cb]} collinear (|corr| {corr:.4f})'
                        problems.append(f'{self.elements[a]} and {self.elements[b]} '
                                        f'confounded: {why}')
                        for e in (a, b):
                            status[e] = CONFOUNDED
                            reasons[e] = reasons[e] or why
                            flagged.add(e)
            if len(live) > 2 and not flagged and row_cond[row] >= cfg.max_cond:
                els = [self.elements[a] for a, _ in live]
                why = (f'{", ".join(names[c] for _, c in live)} nearly dependent '
                       f'(cond {row_cond[row]:.3g})')
                problems.append(f'{", ".join(els)} confounded: {why}')
                for a, _ in live:
                    status[a], reasons[a] = CONFOUNDED, why
        span = seconds(int(self._t[(self._count - 1) % self._cap])
                       - int(self._t[self._lo % self._cap])) if N else 0.0
        frozen = (status == UNEXCITED) if cfg.freeze_unexcited else np.zeros(k, dtype=bool)
        return Identifiability(
            index=int(index), t_ns=int(t_ns), window_samples=N, window_s=span,
            regressor_rms=rms, min_eig=min_eig, cond=cond, row_min_eig=row_min,
            row_cond=row_cond, elements=self.elements, excitation=excitation, status=status,
            reasons=tuple(reasons), frozen=frozen,
            verdict='; '.join(problems) or 'every varying element supported')

    def keep_masks(self, report: Identifiability):
        """``(keep_G, keep_H)``: 0.0 for the elements ``report`` freezes, 1.0 elsewhere;
        None when none is frozen."""
        if not report.frozen.any():
            return None
        kg, kh = np.ones((self.n, self.n)), np.ones((self.n, self.m))
        for name, f in zip(report.elements, report.frozen):
            if f:
                which, r, c = element_index(name, self.n, self.m)
                (kg if which == 'G' else kh)[r, c] = 0.0
        return kg, kh


def monitor_reports(config: MonitorConfig, varying, t_ns, X, U, index=None,
                    gains=None) -> list:
    """The monitor's reports over a whole run of samples ``t_ns`` (N,), ``X`` (N, n),
    ``U`` (N, m), at the samples where they are due: what the identifier reports live
    (``gains``: as :class:`Monitor`'s)."""
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float)
    mon = Monitor(config, X.shape[1], U.shape[1], varying, gains)
    idx = np.arange(len(X)) if index is None else np.asarray(index)
    out = []
    for k in range(len(X)):
        t = int(t_ns[k])
        mon.add(t, X[k], U[k])
        if mon.due(t):
            out.append(mon.report(int(idx[k]), t))
    return out
