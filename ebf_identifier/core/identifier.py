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
"""

from dataclasses import dataclass
import math

import numpy as np

from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.integrators import make_integrator

__all__ = ['Estimate', 'History', 'Identifier', 'SampleRejected', 'percent_error']


class SampleRejected(ValueError):
    """A sample was not used; the identifier state is exactly as it was before it.

    :ivar reason: a short machine-readable code (``'non_finite'``, ``'shape'``,
        ``'stamp_not_increasing'``, ``'envelope'``...).
    """

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def percent_error(err: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Eq. 49: ``100 e_i / x_i`` in percent; NaN where ``x_i == 0`` (undefined there)."""
    out = np.full(np.shape(err), np.nan)
    np.divide(100.0 * err, x, out=out, where=x != 0.0)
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
        self.samples_missed = 0
        self._pending_config: IdentifierConfig | None = None
        self._s: np.ndarray | None = None
        self._last: tuple[int, float, np.ndarray, np.ndarray] | None = None
        self._peak = np.zeros(n)
        self._gains = None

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
        }

    def resume(self, *, index: int, t: float, x, u, G, H, y, x_linear, peak=None) -> None:
        """Continue from a published estimate (a restart after a crash).

        The multistep history is not in the estimate, so a Hamming integrator starts again
        with RK4 steps from here.
        """
        n, m = self._n, self._m
        s = np.empty(self._sl.stop)
        s[self._sy] = np.asarray(y, dtype=float).reshape(n)
        s[self._sg] = np.asarray(G, dtype=float).reshape(n * n)
        s[self._sh] = np.asarray(H, dtype=float).reshape(n * m)
        s[self._sl] = np.asarray(x_linear, dtype=float).reshape(n)
        self._s = s
        self._last = (int(index), float(t), np.asarray(x, dtype=float).reshape(n).copy(),
                      np.asarray(u, dtype=float).reshape(m).copy())
        self._peak = np.abs(self._last[2]) if peak is None else np.asarray(peak, float).copy()
        self._gains = self.config.gains(self._last[2], self._last[3])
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
        e = s[:n] - x
        Pe = cfg.P @ e
        out = np.empty_like(s)
        # ydot = C (y - x) + G x + H u                       (26)
        out[:n] = cfg.C @ e + s[self._sg].reshape(n, n) @ x + s[self._sh].reshape(n, m) @ u
        # Gdot = -Gamma (*) (P e x^T)                        (30)
        out[self._sg] = (gamma * (Pe[:, None] * -x)).ravel()
        # Hdot = -Lambda (*) (P e u^T)                       (31)
        out[self._sh] = (lam * (Pe[:, None] * -u)).ravel()
        # linear model: x_lin_dot = A x_lin + B u
        out[self._sl] = self.A @ s[self._sl] + self.B @ u
        return out

    # ------------------------------------------------------------------ samples
    def _check(self, index, t, x, u):
        n, m = self._n, self._m
        if x.shape != (n,) or u.shape != (m,):
            raise SampleRejected(
                'shape', f'sample {index}: expected x of length {n} and u of length {m}, '
                f'got {x.size} and {u.size}')
        if not (math.isfinite(t) and np.isfinite(x).all() and np.isfinite(u).all()):
            raise SampleRejected('non_finite', f'sample {index}: non-finite t, x or u')
        if self._last is not None and not t > self._last[1]:
            raise SampleRejected(
                'stamp_not_increasing', f'sample {index}: stamp {t!r} s is not after the '
                f'previous sample\'s {self._last[1]!r} s')

    def _advance(self, index, t, x, u) -> Estimate:
        """Take one checked sample: integrate from the previous one, then evaluate outputs."""
        if self._s is None:
            s = np.empty(self._sl.stop)
            s[self._sy] = x
            s[self._sg] = self.config.G0.ravel()
            s[self._sh] = self.config.H0.ravel()
            s[self._sl] = x
            self._s = s
            gamma, lam = self.config.gains(x, u)
        else:
            _, t0, x0, u0 = self._last
            h = t - t0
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
            self._s = self._integrator.step(fun, t0, self._s, h)
            if self._pending_config is not None:
                if self._pending_config.integrator != self.config.integrator:
                    self._integrator = make_integrator(self._pending_config.integrator)
                self.config = self._pending_config
                self._pending_config = None
                self.gains_revision += 1
                gamma, lam = self.config.gains(x, u)
            else:
                gamma, lam = self.config.gains(x, u)
        self._last = (index, t, x, u)
        self._gains = (gamma, lam)
        return self._outputs(index, t, x, gamma, lam)

    def _outputs(self, index, t, x, gamma, lam) -> Estimate:
        n, m = self._n, self._m
        s = self._s
        y = s[self._sy].copy()
        xl = s[self._sl].copy()
        e = y - x
        el = xl - x
        np.maximum(self._peak, np.abs(x), out=self._peak)
        denom = np.maximum(self._peak, self.config.error_floor)
        return Estimate(
            index=index, t=t,
            G=s[self._sg].reshape(n, n).copy(), H=s[self._sh].reshape(n, m).copy(),
            y=y, e=e, x_linear=xl, e_linear=el,
            percent_error=percent_error(e, x), percent_error_linear=percent_error(el, x),
            normalized_error=100.0 * e / denom, normalized_error_linear=100.0 * el / denom,
            lyapunov=float(e @ self.config.P @ e),
            gamma=np.array(gamma), lam=np.array(lam),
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
