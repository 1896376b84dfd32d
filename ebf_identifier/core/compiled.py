"""Optional compiled kernels (numba) of the identifier's hot path; numpy stays the reference.

The sampled identifier spends its time in many numpy calls on arrays of a few elements
(n = 4, m = 3 for the EBF/STOL): each call costs about half a microsecond whatever its size,
so one right-hand side of eq. 26, 30, 31 costs about 13 us in numpy for some 300
floating-point operations, and one Hamming step two of them plus a dozen array combinations.
Compiled, the right-hand side and the whole predictor-modifier-corrector take about a
microsecond each. :class:`~.identifier.Identifier` uses them when asked
(``Identifier(..., compiled=True)``, or ``EBF_COMPILED=1`` in the environment) for the
thesis law; a robust law (:mod:`.laws`) or frozen elements keep the numpy code.

Why opt-in: importing numba takes about 1.5 s and imports scipy and yaml, which the core
does not (``tests/unit/test_plants.py``); loading the cached kernels takes as long again.
That pays for a tuner, a sweep or a long offline run, not for every node process of a test
graph. This module imports numba only when a kernel is first asked for.

The kernels sum each matrix-vector product in the order of the textbook loop,
``sum_j A_ij x_j`` from j = 0, and use no fused multiply-add; numpy's ``@`` sums in the
order of its BLAS kernel. So the two paths differ in the last bits (relative 1e-16 per
operation; ``tests/unit/test_compiled.py`` bounds the difference over whole runs at 1e-12 of
each quantity's range). The element-wise formulas (the outer products of eq. 30, 31, the
Hamming combinations) are the same expressions, in the same order.
"""

import functools
import math
import os
from types import SimpleNamespace

__all__ = ['enabled_by_environment', 'kernels']


def enabled_by_environment() -> bool:
    """Whether ``EBF_COMPILED=1`` asks for the compiled kernels by default."""
    return os.environ.get('EBF_COMPILED', '0') == '1'


def _rhs(s, x, u, gamma, lam, C, P, A, B, out):
    """The identifier ODE (eq. 26, 30, 31) and the linear model into ``out``: what
    :meth:`~.identifier.Identifier.rhs` computes without a robust law."""
    n = x.shape[0]
    m = u.shape[0]
    ig = n
    ih = n + n * n
    il = n + n * n + n * m
    for i in range(n):
        # ydot_i = (C e)_i + (G x)_i + (H u)_i,  e = y - x         (26)
        ce = 0.0
        pe = 0.0
        gx = 0.0
        for j in range(n):
            ej = s[j] - x[j]
            ce += C[i, j] * ej
            pe += P[i, j] * ej
            gx += s[ig + i * n + j] * x[j]
        hu = 0.0
        for j in range(m):
            hu += s[ih + i * m + j] * u[j]
        out[i] = ce + gx + hu
        # Gdot_ij = Gamma_ij ((P e)_i (-x_j)); Hdot_ij = Lambda_ij ((P e)_i (-u_j))   (30, 31)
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


def _pmc(y_n3, y_n2, y_n, f_n2, f_n1, f_n, pc_p, pc_c, has_pc, h, x, u, gamma, lam, C, P, A,
         B, p, mod, f_m, c, y):
    """One Hamming step (:func:`~.integrators.hamming_pmc`) whose corrector evaluates the
    right-hand side at the sample ``x``, ``u`` at the end of the step; into ``p``, ``c``,
    ``y`` (``mod``, ``f_m``: work arrays)."""
    N = y_n.shape[0]
    k43 = 4.0 * h / 3.0
    k38 = 3.0 * h / 8.0
    for i in range(N):
        # p = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})
        p[i] = y_n3[i] + k43 * (2.0 * f_n[i] - f_n1[i] + 2.0 * f_n2[i])
        # m = p - 112/121 (p_n - c_n)
        mod[i] = p[i] - (112.0 / 121.0) * (pc_p[i] - pc_c[i]) if has_pc else p[i]
    _rhs(mod, x, u, gamma, lam, C, P, A, B, f_m)
    for i in range(N):
        # c = (9 y_n - y_{n-2}) / 8 + 3h/8 (f(m) + 2 f_n - f_{n-1});  y = c + 9/121 (p - c)
        c[i] = (9.0 * y_n[i] - y_n2[i]) / 8.0 + k38 * (f_m[i] + 2.0 * f_n[i] - f_n1[i])
        y[i] = c[i] + (9.0 / 121.0) * (p[i] - c[i])


def _outputs(s, x, peak, floor, P, n, il, out):
    """The estimate's vectors into ``out`` (8, n): y, x_linear, e, e_linear, their percent
    errors (eq. 49, NaN where not finite) and normalised errors; ``peak`` updated with
    ``|x|``. Returns ``e^T P e``."""
    for i in range(n):
        y = s[i]
        xl = s[il + i]
        e = y - x[i]
        el = xl - x[i]
        out[0, i] = y
        out[1, i] = xl
        out[2, i] = e
        out[3, i] = el
        # eq. 49: 100 e_i / x_i; undefined (NaN) where it is not finite
        pe = 100.0 * e / x[i]
        pel = 100.0 * el / x[i]
        out[4, i] = pe if math.isfinite(pe) else math.nan
        out[5, i] = pel if math.isfinite(pel) else math.nan
        a = abs(x[i])
        if a > peak[i]:
            peak[i] = a
        d = peak[i] if peak[i] > floor[i] else floor[i]
        out[6, i] = 100.0 * e / d
        out[7, i] = 100.0 * el / d
    v = 0.0
    for j in range(n):
        w = 0.0
        for i in range(n):
            w += out[2, i] * P[i, j]
        v += w * out[2, j]
    return v


def _inside(s, head, bound):
    """The divergence guard's test: ``|s_i| <= bound`` for the first ``head`` elements (False
    for NaN) and every other element finite."""
    for i in range(head):
        if not abs(s[i]) <= bound:
            return False
    for i in range(head, s.shape[0]):
        if not math.isfinite(s[i]):
            return False
    return True


@functools.lru_cache(maxsize=1)
def kernels():
    """The compiled kernels ``rhs(s, x, u, gamma, lam, C, P, A, B, out)``, ``pmc(...)``,
    ``outputs(...)`` and ``inside(...)`` (numba imported and the kernels compiled or loaded
    from its cache on the first call).

    :raises ImportError: numba is not installed.
    """
    import numba
    jit = numba.njit(cache=True, nogil=True)
    rhs = jit(_rhs)
    # the kernel calls the compiled rhs: rebind the name in a copy of _pmc's globals
    pmc_py = type(_pmc)(_pmc.__code__, {**_pmc.__globals__, '_rhs': rhs}, '_pmc')
    # IEEE division (inf, NaN) rather than Python's ZeroDivisionError, as numpy divides
    outputs = numba.njit(cache=True, nogil=True, error_model='numpy')(_outputs)
    return SimpleNamespace(rhs=rhs, pmc=jit(pmc_py), outputs=outputs, inside=jit(_inside))
