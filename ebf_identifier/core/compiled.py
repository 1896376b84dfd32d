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


# numba's dispatcher is fast for up to six arguments and several times slower beyond (some
# microseconds a call): the kernels take their inputs packed, ``xu = [x, u]``,
# ``gl = [Gamma | Lambda]`` (n, n + m) and ``mats = [C | P | A | B]`` (n, 3 n + m).

def _rhs(s, xu, gl, mats, out):
    """The identifier ODE (eq. 26, 30, 31) and the linear model into ``out``: what
    :meth:`~.identifier.Identifier.rhs` computes without a robust law."""
    n = gl.shape[0]
    m = gl.shape[1] - n
    ig = n
    ih = n + n * n
    il = n + n * n + n * m
    for i in range(n):
        # ydot_i = (C e)_i + (G x)_i + (H u)_i,  e = y - x         (26)
        ce = 0.0
        pe = 0.0
        gx = 0.0
        for j in range(n):
            ej = s[j] - xu[j]
            ce += mats[i, j] * ej
            pe += mats[i, n + j] * ej
            gx += s[ig + i * n + j] * xu[j]
        hu = 0.0
        for j in range(m):
            hu += s[ih + i * m + j] * xu[n + j]
        out[i] = ce + gx + hu
        # Gdot_ij = Gamma_ij ((P e)_i (-x_j)); Hdot_ij = Lambda_ij ((P e)_i (-u_j))   (30, 31)
        for j in range(n):
            out[ig + i * n + j] = gl[i, j] * (pe * -xu[j])
        for j in range(m):
            out[ih + i * m + j] = gl[i, n + j] * (pe * -xu[n + j])
        # x_lin_dot = A x_lin + B u
        ax = 0.0
        for j in range(n):
            ax += mats[i, 2 * n + j] * s[il + j]
        bu = 0.0
        for j in range(m):
            bu += mats[i, 3 * n + j] * xu[n + j]
        out[il + i] = ax + bu
    return out


def _pmc(hist, h, xu, gl, mats, work):
    """One Hamming step (:func:`~.integrators.hamming_pmc`) whose corrector evaluates the
    right-hand side at the sample ``xu`` at the end of the step.

    :param hist: rows y_{n-3}, y_{n-2}, y_n, f_{n-2}, f_{n-1}, f_n, p_n, c_n (zeros for the
        first Hamming step: then m = p - 0 = p exactly).
    :param work: rows p, m, f(m), c, y_{n+1}, f(y_{n+1}) (out): the last one is the
        evaluation :meth:`~.integrators.Hamming.step` makes at the end of the step.
    """
    N = hist.shape[1]
    k43 = 4.0 * h / 3.0
    k38 = 3.0 * h / 8.0
    for i in range(N):
        # p = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})
        work[0, i] = hist[0, i] + k43 * (2.0 * hist[5, i] - hist[4, i] + 2.0 * hist[3, i])
        # m = p - 112/121 (p_n - c_n)
        work[1, i] = work[0, i] - (112.0 / 121.0) * (hist[6, i] - hist[7, i])
    _rhs(work[1], xu, gl, mats, work[2])
    for i in range(N):
        # c = (9 y_n - y_{n-2}) / 8 + 3h/8 (f(m) + 2 f_n - f_{n-1});  y = c + 9/121 (p - c)
        work[3, i] = ((9.0 * hist[2, i] - hist[1, i]) / 8.0
                      + k38 * (work[2, i] + 2.0 * hist[5, i] - hist[4, i]))
        work[4, i] = work[3, i] + (9.0 / 121.0) * (work[0, i] - work[3, i])
    _rhs(work[4], xu, gl, mats, work[5])


def _outputs(s, x, peak, floor, P, out):
    """The estimate's vectors into ``out`` (8, n): y, x_linear, e, e_linear, their percent
    errors (eq. 49, NaN where not finite) and normalised errors; ``peak`` updated with
    ``|x|``. Returns ``e^T P e``."""
    n = x.shape[0]
    il = s.shape[0] - n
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
    """The compiled kernels ``rhs(s, xu, gl, mats, out)``, ``pmc(hist, h, xu, gl, mats,
    work)``, ``outputs(s, x, peak, floor, P, out)`` and ``inside(s, head, bound)`` (numba
    imported and the kernels compiled or loaded from its cache on the first call).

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
