"""A linear model fitted from data, for systems whose A and B nobody knows.

The identifier's errors are compared against a linear model (``x_linear``). For the thesis's
plants it is the linearisation at the reference; for a mapped system (topics, a foreign bag)
it is fitted here by least squares on a training window of samples:

    x[k+1] = Phi x[k] + Gamma_d u[k]                    (discrete, zero-order hold)
    [Phi Gamma_d] = argmin sum_k |x[k+1] - Phi x[k] - Gamma_d u[k]|^2

and converted to continuous time by the zero-order-hold relation

    Phi = exp(A dt),   Gamma_d = A^-1 (Phi - I) B   =>   A = log(Phi) / dt,
    B = (Phi - I)^-1 A Gamma_d

The matrix logarithm is the principal one, from the eigendecomposition
``Phi = V diag(lambda) V^-1`` (``log Phi = V diag(log lambda) V^-1``), so the core needs numpy
only. It does not exist as a real matrix when Phi has a real eigenvalue <= 0 (no continuous
system sampled at dt gives that), nor reliably when Phi is defective; either is a
:class:`FitError` saying so, and the caller leaves the comparison out.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ['FitError', 'LinearFit', 'fit_linear', 'free_run_error', 'logm_eig', 'whole_window']


class FitError(ValueError):
    """No linear model can be fitted (too few samples, rank, Phi without a real logarithm)."""


@dataclass(frozen=True)
class LinearFit:
    """A fitted linear model: continuous ``A`` (n, n) 1/s and ``B`` (n, m), and its source.

    :ivar Phi: (n, n) the discrete state matrix.
    :ivar Gamma_d: (n, m) the discrete input matrix.
    :ivar samples: number of (x[k], u[k], x[k+1]) triples fitted.
    :ivar residual_rms: (n,) rms one-step residual per state, units of the states.
    :ivar description: one line for the report, e.g. ``'least squares on samples 0..999'``.
    """

    A: np.ndarray
    B: np.ndarray
    Phi: np.ndarray
    Gamma_d: np.ndarray
    samples: int
    residual_rms: np.ndarray
    description: str


def logm_eig(M: np.ndarray) -> np.ndarray:
    """The principal real logarithm of a diagonalisable matrix with no real eigenvalue <= 0.

    :raises FitError: a real eigenvalue <= 0, or eigenvectors too close to dependent.
    """
    lam, V = np.linalg.eig(M)
    bad = lam[(np.abs(lam.imag) <= 1e-12 * max(1.0, np.abs(lam).max())) & (lam.real <= 0)]
    if bad.size:
        raise FitError(f'Phi has the real eigenvalue {bad.real[0]:.4g} <= 0: no continuous '
                       'linear model sampled at dt gives that (no real matrix logarithm)')
    if np.linalg.cond(V) > 1e10:
        raise FitError('Phi is defective (its eigenvectors are nearly dependent): no '
                       'matrix logarithm from its eigendecomposition')
    # log Phi = V diag(log lambda) V^-1
    L = (V * np.log(lam.astype(complex))) @ np.linalg.inv(V)
    return L.real


def _consecutive(index, N: int) -> np.ndarray:
    """(N - 1,) bool: rows k, k+1 are neighbours on the grid (all, without ``index``)."""
    if index is None:
        return np.ones(max(N - 1, 0), dtype=bool)
    return np.diff(np.asarray(index, dtype=np.int64)) == 1


def fit_linear(X: np.ndarray, U: np.ndarray, dt: float, train=None,
               index=None) -> LinearFit:
    """Fit ``x[k+1] = Phi x[k] + Gamma_d u[k]`` by least squares; convert to A, B.

    :param X: (N, n) state perturbations on the grid of ``dt``.
    :param U: (N, m) input perturbations.
    :param dt: the step, s.
    :param train: ``slice`` of samples to fit on (default: all); pairs (k, k+1) inside it.
    :param index: (N,) grid indices of the rows (default: consecutive); a pair across a
        gap (samples missed between them) is no ``x[k+1]`` of ``x[k]`` and is left out.
    :raises FitError: fewer samples than unknowns, a rank-deficient window (an input or
        state that does not move), or a Phi without a real logarithm.
    """
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float)
    train = train or slice(0, len(X))
    Xw, Uw = X[train], U[train]
    pairs = _consecutive(None if index is None else np.asarray(index)[train], len(Xw))
    n, m = X.shape[1], U.shape[1]
    N = int(pairs.sum())
    start = train.start or 0
    last = start + len(pairs)
    if N < n + m:
        raise FitError(f'{N} sample pairs in the training window, fewer than the n + m = '
                       f'{n + m} unknowns per state')
    Z = np.hstack([Xw[:-1], Uw[:-1]])[pairs]           # (N, n + m): x[k], u[k]
    Y = Xw[1:][pairs]                                  # (N, n): x[k+1]
    rank = np.linalg.matrix_rank(Z)
    if rank < n + m:
        raise FitError(f'the training window (samples {start}..{last}) has rank {rank} '
                       f'< n + m = {n + m}: a state or input that does not move')
    # [Phi Gamma_d]^T = argmin |Z theta - X[k+1]|^2
    theta, *_ = np.linalg.lstsq(Z, Y, rcond=None)
    Phi, Gd = theta[:n].T, theta[n:].T
    residual = Y - Z @ theta
    A = logm_eig(Phi) / dt
    I = np.eye(n)
    if np.linalg.cond(Phi - I) > 1e12:
        raise FitError('Phi has an eigenvalue at 1 (an integrator): B is not determined by '
                       'the zero-order-hold relation')
    # ZOH: Gamma_d = A^-1 (Phi - I) B  =>  B = (Phi - I)^-1 A Gamma_d
    B = np.linalg.solve(Phi - I, A @ Gd)
    skipped = len(pairs) - N
    gaps = f'; pairs across a gap left out: {skipped}' if skipped else ''
    return LinearFit(A=A, B=B, Phi=Phi, Gamma_d=Gd, samples=N,
                     residual_rms=np.sqrt(np.mean(residual ** 2, axis=0)),
                     description=f'least squares on samples {start}..{last} '
                                 f'(x[k+1] = Phi x[k] + Gamma_d u[k], ZOH to continuous{gaps})')


def whole_window(index, k0: int, horizon: int) -> bool:
    """Whether rows ``k0 .. k0 + horizon`` are consecutive grid samples (no gap inside)."""
    return index is None or int(index[k0 + horizon]) - int(index[k0]) == horizon


def free_run_error(A, B, X, U, dt: float, horizon: int, start: int = 0,
                   index=None) -> np.ndarray:
    """Rms error per state of ``xdot = A x + B u`` run free over windows of ``horizon`` steps.

    From each window's first sample ``X[k0]`` (k0 = start, start + horizon, ...) the model
    runs with the recorded inputs held over each step (RK4, 4 substeps) and no correction
    from the data; the error is against ``X`` over the window. With the rows' grid
    ``index`` (N,), a window with a gap inside is left out.

    :returns: (n,) rms error, units of the states (NaN if no whole window fits).
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    X, U = np.asarray(X, dtype=float), np.asarray(U, dtype=float)
    h = dt / 4

    def rhs(x, u):
        return A @ x + B @ u

    sq, count = np.zeros(X.shape[1]), 0
    for k0 in range(start, len(X) - horizon, horizon):
        if not whole_window(index, k0, horizon):
            continue
        x = X[k0].copy()
        for k in range(k0, k0 + horizon):
            for _ in range(4):
                k1 = rhs(x, U[k])
                k2 = rhs(x + 0.5 * h * k1, U[k])
                k3 = rhs(x + 0.5 * h * k2, U[k])
                k4 = rhs(x + h * k3, U[k])
                x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            if not np.isfinite(x).all():
                return np.full(X.shape[1], np.inf)
            sq += (x - X[k + 1]) ** 2
            count += 1
    return np.sqrt(sq / count) if count else np.full(X.shape[1], np.nan)
