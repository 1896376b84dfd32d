"""Optional compiled kernels (numba) of the identifier's hot path; numpy stays the reference.

The sampled identifier spends its time in many numpy calls on arrays of a few elements
(n = 4, m = 3 for the EBF/STOL): each call costs about half a microsecond whatever its size,
so one right-hand side of eq. 26, 30, 31 costs about 13 us in numpy for some 300 floating-
point operations. Compiled, the same right-hand side takes well under a microsecond. This
module compiles it with numba when numba is installed, and the
:class:`~.identifier.Identifier` uses it for the thesis law (no robust modification, no
frozen elements; those keep the numpy code of :mod:`.laws`).

The compiled kernel sums each matrix-vector product in the order of the textbook loop,
``sum_j A_ij x_j`` from j = 0; numpy's ``@`` sums in the order of its BLAS kernel, so the two
differ in the last bits (relative 1e-16 per operation; over a whole EBF/STOL run at most
about 1e-12 of each coefficient's range, ``tests/unit/test_compiled.py``). Everything else
(admission, gaps, the guard, the integrators' formulas) is the same Python code on both
paths.

Off unless numba can be imported; ``EBF_COMPILED=0`` in the environment turns it off (the
numpy reference path then runs everywhere), and so does ``Identifier(..., compiled=False)``.
"""

import os

__all__ = ['available', 'rhs_kernel']

try:  # pragma: no cover - depends on the installation
    if os.environ.get('EBF_COMPILED', '1') == '0':
        raise ImportError('EBF_COMPILED=0')
    import numba
except ImportError:  # pragma: no cover - depends on the installation
    numba = None


def available() -> bool:
    """Whether the compiled kernels can be used (numba importable, not turned off)."""
    return numba is not None


def _rhs(s, x, u, gamma, lam, C, P, A, B, out):
    """The identifier ODE (eq. 26, 30, 31) and the linear model into ``out``: the same
    quantities as :meth:`~.identifier.Identifier.rhs` without a robust law."""
    n = x.shape[0]
    m = u.shape[0]
    ig = n
    ih = n + n * n
    il = n + n * n + n * m
    e = s[:n] - x
    for i in range(n):
        # ydot_i = (C e)_i + (G x)_i + (H u)_i                 (26)
        ce = 0.0
        pe = 0.0
        gx = 0.0
        for j in range(n):
            ce += C[i, j] * e[j]
            pe += P[i, j] * e[j]
            gx += s[ig + i * n + j] * x[j]
        hu = 0.0
        for j in range(m):
            hu += s[ih + i * m + j] * u[j]
        out[i] = ce + gx + hu
        # Gdot_ij = -Gamma_ij (P e)_i x_j; Hdot_ij = -Lambda_ij (P e)_i u_j   (30, 31)
        for j in range(n):
            out[ig + i * n + j] = gamma[i, j] * (pe * -x[j])
        for j in range(m):
            out[ih + i * m + j] = lam[i, j] * (pe * -u[j])
        # x_lin_dot = A x_lin + B u
        ax = 0.0
        for j in range(n):
            ax += A[i, j] * s[il + j]
        bu = 0.0
        for j in range(m):
            bu += B[i, j] * u[j]
        out[il + i] = ax + bu
    return out


if numba is not None:  # pragma: no cover - depends on the installation
    rhs_kernel = numba.njit(cache=True, nogil=True)(_rhs)
else:
    rhs_kernel = None
