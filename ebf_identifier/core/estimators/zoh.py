"""The zero-order-hold relation between a continuous model and its discrete one, both ways.

For ``xdot = G x + H u`` with u held over each step of ``dt`` s (Astrom & Wittenmark,
*Computer-Controlled Systems*, 3rd ed., 1997, ch. 2, sampling a state-space system)::

    Phi     = exp(G dt)
    Gamma_d = Psi H,    Psi = int_0^dt exp(G s) ds

and both come out of one matrix exponential (Van Loan, IEEE TAC 23, 1978)::

    exp([[G, H], [0, 0]] dt) = [[Phi, Gamma_d], [0, I]]

The way back is ``G = log(Phi) / dt`` (the principal logarithm,
:func:`~ebf_identifier.core.fit.logm_eig`) and ``H = Psi^-1 Gamma_d`` with Psi again from one
exponential, ``exp([[G, I], [0, 0]] dt) = [[Phi, Psi], [0, I]]``. Unlike
``(Phi - I)^-1 G Gamma_d`` this holds where G is singular (an integrator, or G0 = 0): Psi is
invertible whenever the eigenvalues mu of G satisfy ``|Im mu| dt < pi``, which the principal
logarithm guarantees (Psi's eigenvalues are ``(exp(mu dt) - 1) / mu``, ``dt`` at mu = 0).

The exponential of these small matrices is :func:`expm`, scaling and squaring of a Taylor
polynomial in numpy (Moler & Van Loan, SIAM Review 45, 2003, method 3): it runs every
sample, and on these matrices (order <= 7) it costs about a third of
``scipy.linalg.expm`` (which the tests use as the reference); the core stays numpy only.
"""

import math

import numpy as np

from ebf_identifier.core.fit import logm_eig

__all__ = ['continuous', 'discrete', 'expm']

#: Taylor terms after scaling to ||M / 2^s||_1 <= 1/2: remainder < 0.5^14 / 14! ~ 7e-16.
_TERMS = 13


def expm(M: np.ndarray) -> np.ndarray:
    """``exp(M)`` of a square matrix by scaling and squaring a Taylor polynomial."""
    norm = np.abs(M).sum(axis=0).max()
    # s such that ||M||_1 / 2^s <= 1/2
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    A = M / (2.0 ** s)
    # exp(A) = sum_k A^k / k!  (Horner: I + A (I + A/2 (I + A/3 (...))))
    eye = np.eye(M.shape[0])
    E = eye.copy()
    for k in range(_TERMS, 0, -1):
        E = eye + (A @ E) / k
    # exp(M) = exp(A)^(2^s)
    for _ in range(s):
        E = E @ E
    return E


def discrete(G: np.ndarray, H: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma_d)``, (n, n) and (n, m), of ``xdot = G x + H u`` under a ZOH of ``dt`` s."""
    n, m = H.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = G
    M[:n, n:] = H
    # exp([[G, H], [0, 0]] dt) = [[Phi, Gamma_d], [0, I]]
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def continuous(Phi: np.ndarray, Gamma_d: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(G, H)`` whose ZOH discretisation at ``dt`` s is ``(Phi, Gamma_d)``.

    :raises ~ebf_identifier.core.fit.FitError: Phi has no real principal logarithm.
    """
    n = Phi.shape[0]
    # G = log(Phi) / dt
    G = logm_eig(Phi) / dt
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = G
    M[:n, n:] = np.eye(n)
    # exp([[G, I], [0, 0]] dt) = [[Phi, Psi], [0, I]];  H = Psi^-1 Gamma_d
    Psi = expm(M * dt)[:n, n:]
    return G, np.linalg.solve(Psi, Gamma_d)
