"""Narendra's Lyapunov model-reference identifier, driven by samples.

The identifier (thesis eq. 26, 30, 31; Narendra & Kudva 1974)::

    ydot = C (y - x) + G x + H u                    (26)
    Gdot = -Gamma (*) (P e x^T)                     (30)
    Hdot = -Lambda (*) (P e u^T)                    (31)
    e    = y - x

with ``x`` (n) and ``u`` (m) the state and input *perturbations* from the reference point
and ``(*)`` the element-by-element product. With C negative definite, P positive definite
and Q = -(C^T P + P C) positive definite, ``V = e^T P e + sum |phi_i|^2 + sum |psi_i|^2``
(eq. 9) does not increase while A, B are constant, so the error equation is globally
stable (eq. 15); when the coefficients vary, the error stays bounded near zero.

Beside it, the linear model of the experiment, ``x_lin_dot = A x_lin + B u`` with A, B the
linearisation at the reference, is integrated from the same inputs, so every estimate
carries both errors, as the thesis reports them.

:class:`Identifier` sees only samples ``(t_k, x_k, u_k)``, as the identifier node does.
:meth:`Identifier.update` takes one sample and returns one :class:`Estimate`;
:meth:`Identifier.run` takes arrays of samples and returns a :class:`History`. Both use the
same step (:meth:`Identifier._advance`), so their results are identical.

Between two samples the identifier ODE is integrated over the real elapsed time
``h = t_{k+1} - t_k`` by the configured integrator:

- ``hamming`` evaluates the right-hand side only at sample times, so it uses the samples
  exactly;
- ``rk4`` also needs ``x`` and ``u`` at ``t_k + h/2``; they are interpolated linearly between
  the two samples (first-order hold). That is the one approximation of sampled against
  joint integration (see :mod:`ebf_identifier.core.simulate` for the joint one).

Gains (schedules of Table 2) are evaluated from the sample at the start of each interval and
held over it.

Robustness (docs/failure.md). Every sample is checked before it is used; a bad one raises
:class:`SampleRejected` with a reason code and leaves the state exactly as it was:

- ``'shape'``: x or u of the wrong length (also a dimension change mid-run);
- ``'non_finite'``: NaN or infinity in t, x or u;
- ``'stamp_not_increasing'``: a stamp that repeats or goes backwards;
- ``'index_not_increasing'``: a sample index that repeats or goes backwards;
- ``'envelope'``: ``|x_i| > x_max_i`` or ``|u_j| > u_max_j`` (an absurd magnitude).

A *gap* (samples missing between two accepted ones, from the indices or, with ``dt``
known, from the stamps) adds to :attr:`Identifier.samples_missed`. Up to ``max_gap`` dt it is
integrated over the real elapsed time (Hamming restarts its history, as for any change of
step); beyond it the identifier does not integrate across it: the integrator history is
reset, ``y`` and ``x_linear`` start again at the new sample, G and H are kept
(:attr:`Identifier.gap_restarts`).

The *divergence guard* checks the state after every step: when an element of y, G or H is
beyond ``bound`` in magnitude or anything is non-finite, G and H go back to the last good
checkpoint (taken every ``checkpoint_interval`` samples; the older of the last two, so
that it predates the runaway) or to G0, H0 (``on_divergence='initial'``), y and x_linear
restart at the sample, the integrator history is reset, and
:attr:`Identifier.divergences` / :attr:`Identifier.last_divergence` record it. No
non-finite value is ever kept in the state or returned.
"""

from dataclasses import dataclass
import math

import numpy as np

from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.integrators import make_integrator

__all__ = ['Estimate', 'History', 'Identifier', 'REJECT_REASONS', 'SampleRejected',
           'percent_error']

#: Every reason a sample can be rejected for.
REJECT_REASONS = ('shape', 'non_finite', 'stamp_not_increasing', 'index_not_increasing',
                  'envelope')


class SampleRejected(ValueError):
    """A sample was not used; the identifier state is exactly as it was before it.

    :ivar reason: a short machine-readable code, one of :data:`REJECT_REASONS`.
    """

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def percent_error(err: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Eq. 49: ``100 e_i / x_i`` in percent; NaN where ``x_i == 0`` (undefined there).

    Also NaN where the quotient overflows (``x_i`` subnormal): never infinite.
    """
    with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
        out = 100.0 * err / x
    # x_i = 0 gives inf or nan (0/0), an overflow inf: all undefined
    out[~np.isfinite(out)] = np.nan
    return out


@dataclass(frozen=True)
class Estimate:
    """The identifier's output for one sample (the IdentifierEstimate message, as arrays).

    Matrices are (n, n) / (n, m) arrays; errors in the units of the states; percent errors
    in percent.
    """

    index: int
    t: float
    G: np.ndarray
    H: np.ndarray
    y: np.ndarray
    e: np.ndarray
    x_linear: np.ndarray
    e_linear: np.ndarray
    percent_error: np.ndarray
    percent_error_linear: np.ndarray
    normalized_error: np.ndarray
    normalized_error_linear: np.ndarray
    lyapunov: float
    gamma: np.ndarray
    lam: np.ndarray
    gains_revision: int
    samples_missed: int


@dataclass(frozen=True)
class History:
    """Estimates of a whole run, stacked along the first axis (N samples)."""

    index: np.ndarray
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    G: np.ndarray
    H: np.ndarray
    y: np.ndarray
    e: np.ndarray
    x_linear: np.ndarray
    e_linear: np.ndarray
    percent_error: np.ndarray
    percent_error_linear: np.ndarray
    normalized_error: np.ndarray
    normalized_error_linear: np.ndarray
    lyapunov: np.ndarray
    gamma: np.ndarray
    lam: np.ndarray


class Identifier:
    """The sampled identifier: one :meth:`update` per sample.

    :param config: gains, initial values, integrator.
    :param A: linear-model state matrix (n, n); defaults to ``config.G0``.
    :param B: linear-model input matrix (n, m); defaults to ``config.H0``.
    """

    def __init__(self, config: IdentifierConfig, *, A=None, B=None):
        self.config = config
        n, m = config.n, config.m
        self.A = np.array(config.G0 if A is None else A, dtype=float).reshape(n, n)
        self.B = np.array(config.H0 if B is None else B, dtype=float).reshape(n, m)
        self._n, self._m = n, m
        nn, nm = n * n, n * m
        # slices of the flat state s = [y, vec(G), vec(H), x_lin]
        self._sy = slice(0, n)
        self._sg = slice(n, n + nn)
        self._sh = slice(n + nn, n + nn + nm)
        self._sl = slice(n + nn + nm, 2 * n + nn + nm)
        self._integrator = make_integrator(config.integrator)
        self.gains_revision = 0
        #: samples not processed before the last accepted one (index or stamp gaps)
        self.samples_missed = 0
        #: gaps seen, and those beyond ``max_gap`` (integration started again)
        self.gaps = 0
        self.gap_restarts = 0
        #: divergence-guard interventions, and the last one as ``(index, reason)``
        self.divergences = 0
        self.last_divergence: tuple[int, str] | None = None
        self._pending_config: IdentifierConfig | None = None
        self._s: np.ndarray | None = None
        self._last: tuple[int, float, np.ndarray, np.ndarray] | None = None
        self._peak = np.zeros(n)
        self._gains = None
        self._restart_next = False
        # checkpoints of (G, H) for the divergence guard: [older, newer], and the index
        # of the newer one
        self._checkpoints: list[tuple[np.ndarray, np.ndarray]] = []
        self._checkpoint_index = -1

    # ------------------------------------------------------------------ state
    @property
    def started(self) -> bool:
        """Whether the first sample has been seen."""
        return self._s is not None

    @property
    def integrator_restarts(self) -> int:
        """How often the multistep history was restarted (0 for RK4)."""
        return self._integrator.restarts

    def state(self) -> dict:
        """A copy of everything the next update depends on (for checks and restarts)."""
        return {
            's': None if self._s is None else self._s.copy(),
            'last': None if self._last is None else (
                self._last[0], self._last[1], self._last[2].copy(), self._last[3].copy()),
            'peak': self._peak.copy(),
            'counters': (self.samples_missed, self.gaps, self.gap_restarts, self.divergences,
                         self.gains_revision, self._restart_next),
            'checkpoints': [(g.copy(), h.copy()) for g, h in self._checkpoints],
            'integrator_history': self._integrator_history(),
        }

    def _integrator_history(self):
        ys = getattr(self._integrator, '_ys', None)
        return None if ys is None else [y.copy() for y in ys]

    def resume(self, *, index: int, t: float, x, u, G, H, y, x_linear, peak=None,
               samples_missed: int = 0, gains_revision: int = 0) -> None:
        """Continue from a published estimate (a restart after a crash).

        The multistep history is not in the estimate, so a Hamming integrator starts again
        with RK4 steps from here.

        :param u: the input of that sample; ``None`` when it is not known (an estimate carries
            no u): the next sample then starts the integration again (as after a gap beyond
            ``max_gap``: y and x_linear restart at it, G and H continue from here).
        :param samples_missed: the estimate's count, continued from.
        :param gains_revision: the estimate's revision, continued from.
        :raises ValueError: for non-finite values or wrong shapes.
        """
        n, m = self._n, self._m
        s = np.empty(self._sl.stop)
        s[self._sy] = np.asarray(y, dtype=float).reshape(n)
        s[self._sg] = np.asarray(G, dtype=float).reshape(n * n)
        s[self._sh] = np.asarray(H, dtype=float).reshape(n * m)
        s[self._sl] = np.asarray(x_linear, dtype=float).reshape(n)
        x = np.asarray(x, dtype=float).reshape(n).copy()
        known_u = u is not None
        u = np.zeros(m) if u is None else np.asarray(u, dtype=float).reshape(m).copy()
        if not (np.isfinite(s).all() and np.isfinite(x).all() and np.isfinite(u).all()
                and math.isfinite(float(t))):
            raise ValueError('resume: non-finite values in the estimate')
        self._s = s
        self._last = (int(index), float(t), x, u)
        self._peak = np.abs(x) if peak is None else np.asarray(peak, float).copy()
        self._gains = self.config.gains(x, u)
        self._restart_next = not known_u
        self.samples_missed = int(samples_missed)
        self.gains_revision = int(gains_revision)
        self._checkpoints = [(s[self._sg].copy(), s[self._sh].copy())]
        self._checkpoint_index = int(index)
        self._integrator.reset()

    def set_config(self, config: IdentifierConfig) -> None:
        """Use new gains from the next sample on (applied at a sample boundary).

        :raises ValueError: if the dimensions differ.
        """
        if (config.n, config.m) != (self._n, self._m):
            raise ValueError(f'new config has n, m = {config.n}, {config.m}; the identifier '
                             f'runs with {self._n}, {self._m}')
        self._pending_config = config

    # ------------------------------------------------------------------ model
    def _rhs(self, s, x, u, gamma, lam):
        n, m = self._n, self._m
        cfg = self.config
        sg, sh, sl = self._sg, self._sh, self._sl
        e = s[:n] - x
        Pe = cfg.P @ e
        out = np.empty_like(s)
        # ydot = C (y - x) + G x + H u                       (26)
        out[:n] = cfg.C @ e + s[sg].reshape(n, n) @ x + s[sh].reshape(n, m) @ u
        # Gdot = -Gamma (*) (P e x^T)                        (30)
        np.multiply(gamma, np.multiply.outer(Pe, -x), out=out[sg].reshape(n, n))
        # Hdot = -Lambda (*) (P e u^T)                       (31)
        np.multiply(lam, np.multiply.outer(Pe, -u), out=out[sh].reshape(n, m))
        # linear model: x_lin_dot = A x_lin + B u
        out[sl] = self.A @ s[sl] + self.B @ u
        return out

    # ------------------------------------------------------------------ samples
    def _check(self, index, t, x, u):
        n, m = self._n, self._m
        if x.shape != (n,) or u.shape != (m,):
            what = 'a dimension change mid-run: ' if self._last is not None else ''
            raise SampleRejected(
                'shape', f'sample {index}: {what}expected x of length {n} and u of length {m}, '
                f'got {x.size} and {u.size}')
        if not (math.isfinite(t) and np.isfinite(x).all() and np.isfinite(u).all()):
            raise SampleRejected('non_finite', f'sample {index}: non-finite t, x or u')
        if self._last is not None:
            if not t > self._last[1]:
                raise SampleRejected(
                    'stamp_not_increasing', f'sample {index}: stamp {t!r} s is not after the '
                    f'previous sample\'s {self._last[1]!r} s')
            if not index > self._last[0]:
                raise SampleRejected(
                    'index_not_increasing', f'sample {index}: index is not after the previous '
                    f'sample\'s {self._last[0]}')
        cfg = self.config
        if not ((np.abs(x) <= cfg.x_max).all() and (np.abs(u) <= cfg.u_max).all()):
            bad_x = np.flatnonzero(np.abs(x) > cfg.x_max)
            if bad_x.size:
                i = int(bad_x[0])
                what = f'|x{i + 1}| = {abs(x[i]):.6g} > x_max {cfg.x_max[i]:.6g}'
            else:
                j = int(np.flatnonzero(np.abs(u) > cfg.u_max)[0])
                what = f'|u{j + 1}| = {abs(u[j]):.6g} > u_max {cfg.u_max[j]:.6g}'
            raise SampleRejected('envelope', f'sample {index}: {what} (outside the sample '
                                 'envelope)')

    def _advance(self, index, t, x, u) -> Estimate:
        """Take one checked sample: integrate from the previous one, then evaluate outputs."""
        if self._s is None:
            s = np.empty(self._sl.stop)
            s[self._sy] = x
            s[self._sg] = self.config.G0.ravel()
            s[self._sh] = self.config.H0.ravel()
            s[self._sl] = x
            self._s = s
            # a first sample after index 0: the ones before it were missed
            self.samples_missed += max(int(index), 0)
            gamma, lam = self.config.gains(x, u)
            self._checkpoints = [(self.config.G0.copy(), self.config.H0.copy())]
            self._checkpoint_index = index
        else:
            li, t0, x0, u0 = self._last
            h = t - t0
            dt = self.config.dt
            steps = h / dt if dt is not None else float(index - li)
            missed = index - li - 1
            if dt is not None:
                missed = max(missed, int(round(steps)) - 1)
            if missed > 0:
                self.gaps += 1
                self.samples_missed += missed
            if self._restart_next or (missed > 0 and steps > self.config.max_gap):
                self._restart_at(x)
                self.gap_restarts += int(not self._restart_next)
                self._restart_next = False
            else:
                self._step(t0, x0, u0, h, x, u)
            if self._pending_config is not None:
                if self._pending_config.integrator != self.config.integrator:
                    self._integrator = make_integrator(self._pending_config.integrator)
                self.config = self._pending_config
                self._pending_config = None
                self.gains_revision += 1
            gamma, lam = self.config.gains(x, u)
            self._guard(index, x)
        self._last = (index, t, x, u)
        self._gains = (gamma, lam)
        return self._outputs(index, t, x, gamma, lam)

    def _restart_at(self, x) -> None:
        """Start the integration again at sample state ``x``: y, x_linear = x; G, H kept."""
        s = self._s.copy()
        s[self._sy] = x
        s[self._sl] = x
        self._s = s
        self._integrator.reset()

    def _guard(self, index, x) -> None:
        """The divergence guard: back to a good G, H when the state runs away."""
        s = self._s
        cfg = self.config
        # one pass: NaN compares False, so "not <= bound" also catches non-finite values
        if np.abs(s[:self._sl.start]).max() <= cfg.bound and np.isfinite(s[self._sl]).all():
            if index - self._checkpoint_index >= cfg.checkpoint_interval:
                self._checkpoints = (self._checkpoints + [
                    (s[self._sg].copy(), s[self._sh].copy())])[-2:]
                self._checkpoint_index = index
            return
        self.divergences += 1
        self.last_divergence = (int(index), self._divergence_reason(s))
        if cfg.on_divergence == 'last' and self._checkpoints:
            G, H = self._checkpoints[0]
            self._checkpoints = self._checkpoints[:1]
        else:
            G, H = cfg.G0, cfg.H0
        good = np.empty_like(s)
        good[self._sy] = x
        good[self._sg] = np.ravel(G)
        good[self._sh] = np.ravel(H)
        xl = s[self._sl]
        good[self._sl] = xl if np.isfinite(xl).all() and np.abs(xl).max() <= cfg.bound else x
        self._s = good
        self._checkpoint_index = index
        self._integrator.reset()

    def _divergence_reason(self, s) -> str:
        n, m = self._n, self._m
        for name, sl, shape in (('y', self._sy, (n,)), ('G', self._sg, (n, n)),
                                ('H', self._sh, (n, m)), ('x_linear', self._sl, (n,))):
            part = s[sl]
            bad = np.flatnonzero(~np.isfinite(part))
            if bad.size:
                where = np.unravel_index(int(bad[0]), shape)
                return f'{name}{list(map(int, where))} is not finite'
            if name != 'x_linear':
                big = np.flatnonzero(np.abs(part) > self.config.bound)
                if big.size:
                    where = np.unravel_index(int(big[0]), shape)
                    return (f'|{name}{list(map(int, where))}| = {abs(part[big[0]]):.3g} > bound '
                            f'{self.config.bound:.3g}')
        return 'state out of bounds'

    def _step(self, t0, x0, u0, h, x, u) -> None:
        """Integrate the identifier ODE from the previous sample to this one."""
        # the gains in force at the previous sample (published with its estimate)
        gamma, lam = self._gains
        rhs = self._rhs
        dx, du = x - x0, u - u0

        def fun(tau, s):
            # The samples themselves at the ends of the interval (all Hamming needs);
            # a first-order hold in between (RK4's midpoint stages).
            a = (tau - t0) / h
            if a <= 1e-9:
                return rhs(s, x0, u0, gamma, lam)
            if a >= 1.0 - 1e-9:
                return rhs(s, x, u, gamma, lam)
            return rhs(s, x0 + a * dx, u0 + a * du, gamma, lam)
        # a runaway overflows quietly here; the guard right after handles it
        with np.errstate(over='ignore', invalid='ignore'):
            self._s = self._integrator.step(fun, t0, self._s, h)

    def _outputs(self, index, t, x, gamma, lam) -> Estimate:
        n, m = self._n, self._m
        s = self._s
        y = s[self._sy].copy()
        xl = s[self._sl].copy()
        e = y - x
        el = xl - x
        np.maximum(self._peak, np.abs(x), out=self._peak)
        denom = np.maximum(self._peak, self.config.error_floor)
        pe = percent_error(np.stack((e, el)), x)
        return Estimate(
            index=index, t=t,
            G=s[self._sg].reshape(n, n).copy(), H=s[self._sh].reshape(n, m).copy(),
            y=y, e=e, x_linear=xl, e_linear=el,
            percent_error=pe[0], percent_error_linear=pe[1],
            normalized_error=100.0 * e / denom, normalized_error_linear=100.0 * el / denom,
            lyapunov=float(e @ self.config.P @ e),
            # gains() returns the config's read-only arrays or fresh ones: no copy needed
            gamma=gamma, lam=lam,
            gains_revision=self.gains_revision, samples_missed=self.samples_missed)

    def update(self, t: float, x, u, index: int | None = None) -> Estimate:
        """Take one sample and return the estimate at its time.

        :param t: sample time, s (strictly increasing).
        :param x: state perturbation, shape (n,).
        :param u: input perturbation, shape (m,).
        :param index: sample index (default: previous + 1, or 0).
        :raises SampleRejected: the sample is unusable; the state is unchanged.
        """
        x = np.array(x, dtype=float).ravel()
        u = np.array(u, dtype=float).ravel()
        if index is None:
            index = 0 if self._last is None else self._last[0] + 1
        t = float(t)
        self._check(index, t, x, u)
        return self._advance(index, t, x, u)

    def run(self, t, X, U, index=None) -> History:
        """Take N samples at once; identical to N calls of :meth:`update`.

        :param t: sample times, shape (N,).
        :param X: state perturbations, shape (N, n).
        :param U: input perturbations, shape (N, m).
        :param index: sample indices, shape (N,) (default 0..N-1 after the last one).
        """
        t = np.asarray(t, dtype=float).ravel()
        X = np.asarray(X, dtype=float).reshape(len(t), self._n)
        U = np.asarray(U, dtype=float).reshape(len(t), self._m)
        N, n, m = len(t), self._n, self._m
        start = 0 if self._last is None else self._last[0] + 1
        idx = np.arange(start, start + N) if index is None else np.asarray(index, dtype=int)
        out = {k: np.empty((N, n)) for k in (
            'y', 'e', 'x_linear', 'e_linear', 'percent_error', 'percent_error_linear',
            'normalized_error', 'normalized_error_linear')}
        G = np.empty((N, n, n))
        H = np.empty((N, n, m))
        gam = np.empty((N, n, n))
        lam = np.empty((N, n, m))
        lyap = np.empty(N)
        for k in range(N):
            xk, uk = X[k].copy(), U[k].copy()
            self._check(int(idx[k]), float(t[k]), xk, uk)
            est = self._advance(int(idx[k]), float(t[k]), xk, uk)
            for name, arr in out.items():
                arr[k] = getattr(est, name)
            G[k], H[k], gam[k], lam[k], lyap[k] = est.G, est.H, est.gamma, est.lam, est.lyapunov
        return History(index=idx, t=t, x=X, u=U, G=G, H=H, lyapunov=lyap, gamma=gam, lam=lam,
                       **out)
