"""Optional compiled kernels (numba) of the ensemble's hot path; numpy stays the reference.

An :class:`~.ensemble.Ensemble` of K members spends its time in numpy operations on stacks
of shape (K, D), D = 2n + n^2 + n m: some 50 of them per sample for Hamming's method, each a
pass over the whole stack through memory (K = 1000 and the EBF/STOL's D = 36 make each
buffer 288 kB, and a step touches about fifteen of them). The kernels here do a member's
whole right-hand side (eq. 26, 30, 31 and the linear model), and Hamming's predictor and
corrector, in one loop over the members, with the member's numbers in registers.
:class:`~.ensemble.Ensemble` uses them when asked (``Ensemble(..., compiled=True)``, or
``EBF_COMPILED=1`` in the environment, as the single identifier does) for members without a
robust adaptive law (:mod:`.laws`); those keep the numpy code.

Why opt-in, and why numpy stays the reference: as for :mod:`.compiled`, importing numba
takes about 1.5 s and imports scipy and yaml, which the core does not; and the kernels sum
each matrix-vector product in the order of the textbook loop, ``sum_j A_ij x_j`` from
j = 0, with no fused multiply-add, where numpy sums in the order of its kernels. So a
compiled member differs from the numpy member (and from the numpy single identifier) in
the last bits; the element-wise formulas (the outer products of eq. 30, 31, the Hamming
combinations) are the same expressions in the same order, and so are the sums of the
compiled single identifier's kernels (:mod:`.compiled`): a compiled member is the compiled
single identifier (``tests/unit/test_compiled_ensemble.py``).

This module imports numba only when :func:`kernels` is first called.
"""

import functools
from types import SimpleNamespace

import numpy as np

__all__ = ['kernels']


def _rhs(S, xu, gains, C, P, A, B, out):
    """The right-hand side of every member ``k`` of the stack ``S`` (K, D) into ``out``:
    what :meth:`~.ensemble.Ensemble._rhs` computes without a robust law.

    :param xu: ``[x, u]`` at this time (n + m,), shared by the members.
    :param gains: ``[vec(Gamma), vec(Lambda)]`` (K, n n + n m); ``C``, ``P`` (K, n, n).
    :param A: (1, n, n) shared or (K, n, n) per member; ``B`` (1, n, m) or (K, n, m).
    """
    K = S.shape[0]
    n = C.shape[1]
    m = (gains.shape[1] - n * n) // n
    ig = n
    ih = n + n * n
    il = n + n * n + n * m
    e = np.empty(n)
    neg = np.empty(n + m)
    for j in range(n + m):
        neg[j] = -xu[j]
    shared_a = A.shape[0] == 1
    shared_b = B.shape[0] == 1
    for k in range(K):
        a = 0 if shared_a else k
        b = 0 if shared_b else k
        s = S[k]
        o = out[k]
        for j in range(n):
            e[j] = s[j] - xu[j]
        for i in range(n):
            # ydot_i = (C e)_i + (G x)_i + (H u)_i,  e = y - x         (26)
            ce = 0.0
            pe = 0.0
            gx = 0.0
            for j in range(n):
                ce += C[k, i, j] * e[j]
                pe += P[k, i, j] * e[j]
                gx += s[ig + i * n + j] * xu[j]
            hu = 0.0
            for j in range(m):
                hu += s[ih + i * m + j] * xu[n + j]
            o[i] = ce + gx + hu
            # Gdot_ij = Gamma_ij ((P e)_i (-x_j)); Hdot_ij = Lambda_ij ((P e)_i (-u_j))
            for j in range(n):
                o[ig + i * n + j] = gains[k, i * n + j] * (pe * neg[j])
            for j in range(m):
                o[ih + i * m + j] = gains[k, n * n + i * m + j] * (pe * neg[n + j])
            # x_lin_dot = A x_lin + B u
            ax = 0.0
            for j in range(n):
                ax += A[a, i, j] * s[il + j]
            bu = 0.0
            for j in range(m):
                bu += B[b, i, j] * xu[n + j]
            o[il + i] = ax + bu
    return out


def _predict(y_n3, f_n2, f_n1, f_n, pc_p, pc_c, use_pc, h, p, mod):
    """Hamming's predictor and modifier for every member into ``p`` and ``mod``:
    ``p = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})``, ``mod = p - 112/121 (p_n - c_n)``
    where ``use_pc[k]`` (the member has a previous predictor and corrector), else p."""
    K, D = p.shape
    k43 = 4.0 * h / 3.0
    for k in range(K):
        for i in range(D):
            v = y_n3[k, i] + k43 * (2.0 * f_n[k, i] - f_n1[k, i] + 2.0 * f_n2[k, i])
            p[k, i] = v
            mod[k, i] = v - (112.0 / 121.0) * (pc_p[k, i] - pc_c[k, i]) if use_pc[k] else v


def _correct(y_n, y_n2, f_m, f_n, f_n1, p, h, c, y):
    """Hamming's corrector and final value for every member into ``c`` and ``y``:
    ``c = (9 y_n - y_{n-2}) / 8 + 3h/8 (f(m) + 2 f_n - f_{n-1})``, ``y = c + 9/121 (p - c)``."""
    K, D = p.shape
    k38 = 3.0 * h / 8.0
    for k in range(K):
        for i in range(D):
            v = (9.0 * y_n[k, i] - y_n2[k, i]) / 8.0 + k38 * (f_m[k, i] + 2.0 * f_n[k, i]
                                                           - f_n1[k, i])
            c[k, i] = v
            y[k, i] = v + (9.0 / 121.0) * (p[k, i] - v)


@functools.lru_cache(maxsize=1)
def kernels():
    """The compiled kernels ``rhs(S, xu, gains, C, P, A, B, out)``,
    ``predict(y_n3, f_n2, f_n1, f_n, pc_p, pc_c, use_pc, h, p, mod)`` and
    ``correct(y_n, y_n2, f_m, f_n, f_n1, p, h, c, y)`` (numba imported and the kernels
    compiled or loaded from its cache on the first call).

    :raises ImportError: numba is not installed.
    """
    import numba
    jit = numba.njit(cache=True, nogil=True)
    # IEEE division, as numpy divides (no ZeroDivisionError check in the loop)
    correct = numba.njit(cache=True, nogil=True, error_model='numpy')(_correct)
    return SimpleNamespace(rhs=jit(_rhs), predict=jit(_predict), correct=correct)
