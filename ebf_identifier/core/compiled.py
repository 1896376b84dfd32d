"""Optional compiled kernels (numba) of the identifier's hot path and of the joint run;
numpy stays the reference.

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

The joint run (:func:`~.simulate.run_joint` with ``compiled=True``) compiles the plant
(:func:`plant_parameters`), the control program (:func:`program_parameters`) and the gain
schedules (:func:`schedule_tables`) with the identifier, and runs the whole RK4 or Hamming
loop in one call (:func:`joint_run`).

The kernels sum each matrix-vector product in the order of the textbook loop,
``sum_j A_ij x_j`` from j = 0, and use no fused multiply-add; numpy's ``@`` sums in the
order of its BLAS kernel, and sin and cos come from the C library here and from numpy's own
loops there. So the two paths differ in the last bits (relative 1e-16 per operation;
``tests/unit/test_compiled.py`` bounds the difference over whole runs at 1e-12 of each
quantity's range, 1e-9 where Table 2's gains amplify it). Every other formula (the outer
products of eq. 30, 31, the Hamming and RK4 combinations, the plants, the programs) is the
same expression, in the same order.

(Over 400 lines: the kernels call one another, and one module keeps them compiled together.)
"""

import functools
import math
import os
from types import SimpleNamespace

import numpy as np

__all__ = ['JOINT_METHODS', 'enabled_by_environment', 'joint_run', 'joint_system', 'kernels',
           'plant_parameters', 'program_parameters', 'schedule_tables']


def enabled_by_environment() -> bool:
    """Whether ``EBF_COMPILED=1`` asks for the compiled kernels by default."""
    return os.environ.get('EBF_COMPILED', '0') == '1'


# numba's dispatcher costs more with every argument (about 0.4 us a call with six, 0.9 with
# thirteen): the kernels take their inputs packed, ``xu = [x, u]``, ``gl = [Gamma |
# Lambda]`` (n, n + m) and ``mats = [C | P | A | B]`` (n, 3 n + m); but an array passed as
# it is costs less than a copy into a packed one (0.3 us a row), so the Hamming kernel
# takes the integrator's history arrays one by one.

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


def _pmc(y3, y2, y0, f2, f1, f0, pn, cn, h, xu, gl, mats, work):
    """One Hamming step (:func:`~.integrators.hamming_pmc`) whose corrector evaluates the
    right-hand side at the sample ``xu`` at the end of the step.

    :param y3, y2, y0: y_{n-3}, y_{n-2}, y_n; ``f2, f1, f0``: f_{n-2}, f_{n-1}, f_n;
        ``pn, cn``: p_n, c_n (zeros for the first Hamming step: then m = p - 0 = p exactly).
        The integrator's own arrays, passed as they are: thirteen arguments cost less than
        copying eight of them into one.
    :param work: rows p, m, f(m), c, y_{n+1}, f(y_{n+1}) (out): the last one is the
        evaluation :meth:`~.integrators.Hamming.step` makes at the end of the step.
    """
    N = y0.shape[0]
    k43 = 4.0 * h / 3.0
    k38 = 3.0 * h / 8.0
    for i in range(N):
        # p = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})
        work[0, i] = y3[i] + k43 * (2.0 * f0[i] - f1[i] + 2.0 * f2[i])
        # m = p - 112/121 (p_n - c_n)
        work[1, i] = work[0, i] - (112.0 / 121.0) * (pn[i] - cn[i])
    _rhs(work[1], xu, gl, mats, work[2])
    for i in range(N):
        # c = (9 y_n - y_{n-2}) / 8 + 3h/8 (f(m) + 2 f_n - f_{n-1});  y = c + 9/121 (p - c)
        work[3, i] = ((9.0 * y0[i] - y2[i]) / 8.0
                      + k38 * (work[2, i] + 2.0 * f0[i] - f1[i]))
        work[4, i] = work[3, i] + (9.0 / 121.0) * (work[0, i] - work[3, i])
    _rhs(work[4], xu, gl, mats, work[5])


def _outputs(s, x, peak, floor, P, out):
    """The estimate's arrays into the flat ``out`` (8 n + n^2 + n m): the vectors y, x_linear,
    e, e_linear, their percent errors (eq. 49, NaN where not finite) and normalised errors,
    then vec(G), vec(H); ``peak`` updated with ``|x|``. Returns ``e^T P e``."""
    n = x.shape[0]
    il = s.shape[0] - n
    for i in range(n):
        y = s[i]
        xl = s[il + i]
        e = y - x[i]
        el = xl - x[i]
        out[i] = y
        out[n + i] = xl
        out[2 * n + i] = e
        out[3 * n + i] = el
        # eq. 49: 100 e_i / x_i; undefined (NaN) where it is not finite
        pe = 100.0 * e / x[i]
        pel = 100.0 * el / x[i]
        out[4 * n + i] = pe if math.isfinite(pe) else math.nan
        out[5 * n + i] = pel if math.isfinite(pel) else math.nan
        a = abs(x[i])
        if a > peak[i]:
            peak[i] = a
        d = peak[i] if peak[i] > floor[i] else floor[i]
        out[6 * n + i] = 100.0 * e / d
        out[7 * n + i] = 100.0 * el / d
    # G, H: a copy, so that the estimate's arrays are never views of the state
    for j in range(il - n):
        out[8 * n + j] = s[n + j]
    v = 0.0
    for j in range(n):
        w = 0.0
        for i in range(n):
            w += out[2 * n + i] * P[i, j]
        v += w * out[2 * n + j]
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


# ---------------------------------------------------------------------------- joint run
# The plants, the control programs and the gain schedules as kernels, so that plant,
# identifier and linear model integrate as one compiled ODE (:func:`~.simulate.run_joint`).
# Each one packs its parameters in one float array (:func:`plant_parameters`,
# :func:`program_parameters`, :func:`schedule_tables`) and writes the same expressions, in
# the same order, as its numpy code; only sin and cos (libm here, numpy's own loops there)
# and the summation order of the identifier's products differ in the last bits.

PLANT_KINDS = ('spring', 'ebf_stol')
PROGRAM_KINDS = ('hold', 'step', 'ramp', 'sinusoid', 'transition')
#: the joint integrators the kernel runs (HPCG and the robust laws keep the numpy loop)
JOINT_METHODS = ('rk4', 'hamming')
# offsets in the EBF/STOL parameter array: flags, constants, scalar derivatives, tables
_EBF_THRUST_T, _EBF_PITCH_U, _EBF_RHO, _EBF_S, _EBF_CBAR, _EBF_M, _EBF_IY, _EBF_G = range(1, 9)
_EBF_CDDE, _EBF_CLDE, _EBF_CMDE, _EBF_CMQ, _EBF_ALPHA_REF, _EBF_Q = range(9, 15)


def plant_parameters(plant):
    """The plant as the kernels' parameter array (float64), or None for a plant the
    kernels do not know (the numpy path is then taken)."""
    from ebf_identifier.core.plants.ebf_stol import EbfStolPlant
    from ebf_identifier.core.plants.spring import SpringPlant
    if type(plant) is SpringPlant:
        return np.array([0.0, plant.eps1, plant.eps2])
    if type(plant) is EbfStolPlant:
        c = plant._c
        head = [1.0, float(plant.thrust_input == 'T'), float(plant.pitch_sign == 'U'),
                c['rho'], c['S'], c['cbar'], c['m'], c['Iy'], c['g'], c['C_D_delta_e'],
                c['C_L_delta_e'], c['C_M_delta_e'], c['C_M_q'], plant.alpha_ref_deg]
        return np.concatenate([np.array(head), np.asarray(plant._Q, dtype=float).ravel()])
    return None


def program_parameters(program):
    """The control program as the kernels' array ``[kind, m, u_ref, ...]`` (float64), or
    None for a program the kernels do not know."""
    from ebf_identifier.core import programs as pr
    m = program.m
    head = [float(PROGRAM_KINDS.index(program.kind)) if type(program) in (
        pr.HoldProgram, pr.StepProgram, pr.RampProgram, pr.SinusoidProgram,
        pr.TransitionProgram) else -1.0, float(m)]
    if head[0] < 0:
        return None
    if program.kind in ('step', 'ramp', 'sinusoid'):
        amp = np.broadcast_to(np.asarray(program.amplitude, dtype=float), (m,))
        first = {'step': lambda: [program.t0], 'ramp': lambda: [program.ramp_time],
                 'sinusoid': lambda: [program.period, float(program.cycles)]}[program.kind]()
        tail = first + amp.tolist()
    elif program.kind == 'transition':
        tail = [program.ramp_time] + np.asarray(program.u_target, dtype=float).tolist()
    else:
        tail = []
    return np.array(head + np.asarray(program.u_ref, dtype=float).tolist() + tail)


def schedule_tables(config):
    """The gain schedules of ``config`` (Table 2) as two arrays for the kernels: ``rows``
    (S, 7) ``[is_gamma, row, col, is_x, signal, mask, bands]`` and ``bands`` (S, 2, B):
    each schedule's lower bounds and values, padded."""
    table = config._table
    width = max([len(lower) for *_, lower, _, _ in table] or [1])
    rows = np.zeros((len(table), 7))
    bands = np.zeros((len(table), 2, width))
    for k, (is_g, r, c, is_x, j, lower, values, mask) in enumerate(table):
        rows[k] = (float(is_g), r, c, float(is_x), j, mask, len(lower))
        bands[k, 0, :len(lower)] = lower
        bands[k, 1, :len(values)] = values
    return rows, bands


def _poly(pp, o, alpha, c_t, d):
    """``sum_ijk Q[i, j, k] alpha^i C_T^j delta_f^k`` of the table at ``pp[o:o + 27]`` by
    the nested Horner steps of :func:`.plants.ebf_stol._poly`."""
    u0 = u1 = u2 = 0.0
    for i in range(3):
        b = o + 9 * i
        # T[i, j] = Q[i, j, 0] + delta_f (Q[i, j, 1] + delta_f Q[i, j, 2])
        t0 = pp[b] + d * (pp[b + 1] + d * pp[b + 2])
        t1 = pp[b + 3] + d * (pp[b + 4] + d * pp[b + 5])
        t2 = pp[b + 6] + d * (pp[b + 7] + d * pp[b + 8])
        # U[i] = T[i, 0] + C_T (T[i, 1] + C_T T[i, 2])
        ui = t0 + c_t * (t1 + c_t * t2)
        if i == 0:
            u0 = ui
        elif i == 1:
            u1 = ui
        else:
            u2 = ui
    # C = U[0] + alpha (U[1] + alpha U[2])
    return u0 + alpha * (u1 + alpha * u2)


def _plant_f(pp, x, u, out):
    """The plant's ``f(t, x, u)`` (absolute values) into ``out``: what
    :meth:`SpringPlant.f <.plants.spring.SpringPlant.f>` and
    :meth:`EbfStolPlant.f <.plants.ebf_stol.EbfStolPlant.f>` compute."""
    if pp[0] == 0.0:
        x1, x2, u1 = x[0], x[1], u[0]
        # x2dot = -5 (1 + eps1 x1^2) x2 - (1 + x1^2) x1 + (1 + eps2 x2^2) u       (eq. 36)
        out[1] = (-5.0 * (1.0 + pp[1] * x1 * x1) * x2 - (1.0 + x1 * x1) * x1
                  + (1.0 + pp[2] * x2 * x2) * u1)
        out[0] = x2
        return out
    V, gamma, q, theta = x[0], x[1], x[2], x[3]
    delta_e, delta_f = u[1], u[2]
    if pp[_EBF_THRUST_T] == 1.0:
        # C_T = u1 (V_ref / V)^2
        r = 180.0 / V
        c_t = u[0] * (r * r)
    else:
        c_t = u[0] * 1.0
    # alpha = theta - gamma, in deg
    alpha = (theta - gamma) * (180.0 / math.pi)
    alpha_m = 2.0 * pp[_EBF_ALPHA_REF] - alpha if pp[_EBF_PITCH_U] == 1.0 else alpha
    C_D = _poly(pp, _EBF_Q, alpha, c_t, delta_f)
    C_L = _poly(pp, _EBF_Q + 27, alpha, c_t, delta_f)
    C_M = _poly(pp, _EBF_Q + 54, alpha_m, c_t, delta_f)
    # C_D = poly_D + C_D_de delta_e;  C_L = poly_L + C_L_de delta_e
    C_D = C_D + pp[_EBF_CDDE] * delta_e
    C_L = C_L + pp[_EBF_CLDE] * delta_e
    # C_M = poly_M + C_M_de delta_e + C_M_q q
    C_M = C_M + pp[_EBF_CMDE] * delta_e + pp[_EBF_CMQ] * q
    rho, S, m, g = pp[_EBF_RHO], pp[_EBF_S], pp[_EBF_M], pp[_EBF_G]
    # qbar = rho V^2 / 2
    qbar = 0.5 * rho * V * V
    # Vdot = -qbar S C_D / m - g sin(gamma)
    out[0] = -qbar * S * C_D / m - g * math.sin(gamma)
    # gammadot = qbar S C_L / (m V) - (g / V) cos(gamma)
    out[1] = qbar * S * C_L / (m * V) - g / V * math.cos(gamma)
    # qdot = qbar S cbar C_M / I_y
    out[2] = qbar * S * pp[_EBF_CBAR] * C_M / pp[_EBF_IY]
    # thetadot = q
    out[3] = q
    return out


def _program_u(qq, t, out):
    """The control program's absolute input at ``t`` into ``out`` (:mod:`.programs`)."""
    kind = qq[0]
    m = int(qq[1])
    ur = 2
    a = 2 + m
    for i in range(m):
        if kind == 0.0:
            out[i] = qq[ur + i]
        elif kind == 1.0:
            # u = u_ref + amplitude 1(t >= t0)
            on = 1.0 if t >= qq[a] else 0.0
            out[i] = qq[ur + i] + on * qq[a + 1 + i]
        elif kind == 2.0:
            # u = u_ref + amplitude min(max(t / ramp_time, 0), 1)
            s = min(max(t / qq[a], 0.0), 1.0)
            out[i] = qq[ur + i] + s * qq[a + 1 + i]
        elif kind == 3.0:
            # u = u_ref + amplitude sin(2 pi t / period), held after `cycles` periods
            wave = math.sin(2.0 * math.pi * t / qq[a])
            if qq[a + 1] != 0.0 and not t < qq[a + 1] * qq[a]:
                wave = 0.0
            out[i] = qq[ur + i] + wave * qq[a + 2 + i]
        else:
            # u = u_ref + (u_target - u_ref) min(max(t / ramp_time, 0), 1)
            s = min(max(t / qq[a], 0.0), 1.0)
            out[i] = qq[ur + i] + s * (qq[a + 1 + i] - qq[ur + i])
    return out


def _bisect_right(a, count, v):
    """:func:`bisect.bisect_right` over ``a[:count]`` (NaN goes to the end, as there)."""
    lo, hi = 0, count
    while lo < hi:
        mid = (lo + hi) // 2
        if v < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def _gains(rows, bands, base, xu, n, out):
    """``[Gamma | Lambda]`` in force at perturbations ``xu = [x, u]`` into ``out`` (n, n + m):
    :meth:`~.config.IdentifierConfig.gains` (``base``: the masked gains without schedules)."""
    out[:, :] = base
    for k in range(rows.shape[0]):
        j = int(rows[k, 4])
        mag = abs(xu[j]) if rows[k, 3] == 1.0 else abs(xu[n + j])
        # the last band whose lower bound is <= |signal|
        i = _bisect_right(bands[k, 0], int(rows[k, 6]), mag) - 1
        col = int(rows[k, 2]) if rows[k, 0] == 1.0 else n + int(rows[k, 2])
        out[int(rows[k, 1]), col] = bands[k, 1, i if i > 0 else 0] * rows[k, 5]
    return out


def _band_points(xu, n, rows, bands, out):
    """Each schedule's band of ``xu = [x, u]`` as bisect's insertion point into ``out``
    (int64): the key of the gains in force (:meth:`~.config.IdentifierConfig.gains`)."""
    for k in range(rows.shape[0]):
        j = int(rows[k, 4])
        mag = abs(xu[j]) if rows[k, 3] == 1.0 else abs(xu[n + j])
        out[k] = _bisect_right(bands[k, 0], int(rows[k, 6]), mag)
    return out


def _sample(s, xu, peak, floor, P, rows, bands, bound, points, out):
    """Once per sample of the compiled update: the schedules' bands (:func:`_band_points`
    into ``points``), the outputs (:func:`_outputs` into ``out``) and the divergence guard's
    test (:func:`_inside`); returns ``(e^T P e, inside)``: three calls' dispatch in one."""
    n = peak.shape[0]
    _band_points(xu, n, rows, bands, points)
    return _outputs(s, xu[:n], peak, floor, P, out), _inside(s, s.shape[0] - n, bound)


def _joint_f(t, z, sysp, gl, mats, out):
    """The joint ODE ``[f(t, x_abs, u(t)), identifier and linear model]`` into ``out``.

    :param sysp: ``[n, m, offset of the program, plant parameters..., program parameters...,
        x_ref, u_ref]`` (:func:`joint_system`).
    """
    n = int(sysp[0])
    m = int(sysp[1])
    return _joint_into(t, z, sysp, gl, mats, out, np.empty(n + m), np.empty(m))


def _joint_into(t, z, sysp, gl, mats, out, xu, u_abs):
    """:func:`_joint_f` with its work arrays given: ``xu`` (n + m), ``u_abs`` (m)."""
    n = int(sysp[0])
    m = int(sysp[1])
    q0 = int(sysp[2])
    r0 = sysp.shape[0] - n - m
    _program_u(sysp[q0:r0], t, u_abs)
    _plant_f(sysp[3:q0], z[:n], u_abs, out[:n])
    # x = x_abs - x_ref,  u = u_abs - u_ref
    for i in range(n):
        xu[i] = z[i] - sysp[r0 + i]
    for j in range(m):
        xu[n + j] = u_abs[j] - sysp[r0 + n + j]
    _rhs(z[n:], xu, gl, mats, out[n:])
    return out


def _joint_run(method, ts, h, sysp, mats, base, rows, bands, Z, U, GL):
    """The whole joint run: ``Z[0]`` (the start) given, ``Z[k]`` (N, L) the joint state at
    sample k, ``U[k]`` the input perturbation and ``GL[k]`` (N, n, n + m) the gains in force
    there, evaluated at each sample and held over the step after it; one step per sample
    by RK4 (``method`` 0) or by Hamming's method started by three RK4 steps (1), as
    :class:`~.integrators.RK4` and :class:`~.integrators.Hamming` take them."""
    n = int(sysp[0])
    m = int(sysp[1])
    q0 = int(sysp[2])
    r0 = sysp.shape[0] - n - m
    N, L = Z.shape
    ys = np.empty((4, L))     # y_{n-3} .. y_n
    fs = np.empty((3, L))     # f_{n-2} .. f_n
    pc = np.empty((2, L))     # p_n, c_n
    have_pc = False
    count = 0
    k1 = np.empty(L)
    k2 = np.empty(L)
    k3 = np.empty(L)
    k4 = np.empty(L)
    w = np.empty(L)
    xu = np.empty(n + m)
    u_abs = np.empty(m)
    for k in range(N):
        if k > 0:
            t = ts[k - 1]
            gl = GL[k - 1]
            y = Z[k - 1]
            yn = Z[k]
            if method == 1 and count == 0:
                # a start: y_n; (f_n there is never used: three RK4 steps come first)
                ys[0] = y
                count = 1
            if method == 0 or count < 4:
                # k1 = f(t, y), k2 = f(t + h/2, y + h/2 k1), k3 = f(t + h/2, y + h/2 k2),
                # k4 = f(t + h, y + h k3);  y_{n+1} = y_n + h/6 (k1 + 2 k2 + 2 k3 + k4)
                _joint_into(t, y, sysp, gl, mats, k1, xu, u_abs)
                for i in range(L):
                    w[i] = y[i] + (0.5 * h) * k1[i]
                _joint_into(t + 0.5 * h, w, sysp, gl, mats, k2, xu, u_abs)
                for i in range(L):
                    w[i] = y[i] + (0.5 * h) * k2[i]
                _joint_into(t + 0.5 * h, w, sysp, gl, mats, k3, xu, u_abs)
                for i in range(L):
                    w[i] = y[i] + h * k3[i]
                _joint_into(t + h, w, sysp, gl, mats, k4, xu, u_abs)
                for i in range(L):
                    yn[i] = y[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            else:
                # Hamming: predictor, modifier, corrector, final value (integrators.Hamming)
                k43 = 4.0 * h / 3.0
                k38 = 3.0 * h / 8.0
                for i in range(L):
                    k1[i] = ys[0, i] + k43 * (2.0 * fs[2, i] - fs[1, i] + 2.0 * fs[0, i])
                    w[i] = (k1[i] - (112.0 / 121.0) * (pc[0, i] - pc[1, i]) if have_pc
                            else k1[i])
                _joint_into(t + h, w, sysp, gl, mats, k2, xu, u_abs)
                for i in range(L):
                    c = ((9.0 * ys[3, i] - ys[1, i]) / 8.0
                         + k38 * (k2[i] + 2.0 * fs[2, i] - fs[1, i]))
                    pc[0, i] = k1[i]
                    pc[1, i] = c
                    yn[i] = c + (9.0 / 121.0) * (k1[i] - c)
                have_pc = True
            if method == 1:
                # the history: y_{n+1} and f(t + h, y_{n+1}) at this step's gains
                if count == 4:
                    for r in range(3):
                        ys[r] = ys[r + 1]
                    count = 3
                ys[count] = yn
                count += 1
                fs[0] = fs[1]
                fs[1] = fs[2]
                _joint_into(t + h, yn, sysp, gl, mats, fs[2], xu, u_abs)
        # the gains at sample k: from its state and its input (held over the next step)
        _program_u(sysp[q0:r0], ts[k], u_abs)
        for i in range(n):
            xu[i] = Z[k, i] - sysp[r0 + i]
        for j in range(m):
            xu[n + j] = u_abs[j] - sysp[r0 + n + j]
            U[k, j] = xu[n + j]
        _gains(rows, bands, base, xu, n, GL[k])


def joint_system(plant, program) -> "np.ndarray | None":
    """Plant and program packed for :func:`_joint_f` (``sysp``), or None when the kernels do
    not know one of them."""
    pp, qq = plant_parameters(plant), program_parameters(program)
    if pp is None or qq is None:
        return None
    return np.concatenate([[plant.n, plant.m, 3 + pp.size], pp, qq, plant.x_ref,
                           plant.u_ref]).astype(float)


def joint_run(method: str, ts, h: float, z0, sysp, config, A, B):
    """The joint run by the compiled kernel (:func:`_joint_run`).

    :param method: ``'rk4'`` or ``'hamming'`` (:data:`JOINT_METHODS`).
    :param ts: sample times, s (N,), as :func:`~.clock.seconds` gives them.
    :param h: the step, s.
    :param z0: the joint state at sample 0 ``[x_abs, y, vec(G), vec(H), x_linear]``.
    :param sysp: from :func:`joint_system`.
    :param config: the identifier's configuration (C, P, gains and schedules); ``A``, ``B``
        the linear model.
    :returns: ``Z`` (N, L) the joint states, ``U`` (N, m) the input perturbations, ``GL``
        (N, n, n + m) the gains ``[Gamma | Lambda]`` in force at each sample.
    """
    k = kernels()
    n, m = config.n, config.m
    ts = np.ascontiguousarray(ts, dtype=float)
    N = ts.size
    Z = np.empty((N, np.size(z0)))
    Z[0] = z0
    U = np.empty((N, m))
    GL = np.empty((N, n, n + m))
    mats = np.hstack((config.C, config.P, A, B)).astype(float)
    base = np.hstack((config.gamma_base, config.lambda_base)).astype(float)
    rows, bands = schedule_tables(config)
    k.joint_run(JOINT_METHODS.index(method), ts, float(h), sysp, mats, base, rows, bands, Z,
                U, GL)
    return Z, U, GL


@functools.lru_cache(maxsize=1)
def kernels():
    """The compiled kernels ``rhs(s, xu, gl, mats, out)``, ``pmc(y_{n-3}, y_{n-2}, y_n,
    f_{n-2}, f_{n-1}, f_n, p_n, c_n, h, xu, gl, mats, work)``, ``outputs(s, x, peak, floor,
    P, out)``, ``inside(s, head, bound)``, ``sample`` (the last two and the bands), the joint
    run's ``plant_f``, ``program_u``, ``gains``, ``joint_f(t, z, sysp, gl, mats, out)`` and
    ``joint_run`` (numba imported and the kernels compiled or loaded from its cache on the
    first call).

    :raises ImportError: numba is not installed.
    """
    import numba
    # kernels that call kernels: each is rebuilt on one shared copy of this module's
    # globals, in which its callees' names are then bound to their compiled versions
    names = ('_rhs', '_pmc', '_outputs', '_inside', '_poly', '_plant_f', '_program_u',
             '_bisect_right', '_gains', '_band_points', '_sample', '_joint_into', '_joint_f',
             '_joint_run')
    shared = dict(globals())
    for name in names:
        py = globals()[name]
        # IEEE division (inf, NaN) rather than Python's ZeroDivisionError, as numpy divides
        shared[name] = numba.njit(cache=True, nogil=True, error_model='numpy')(
            type(py)(py.__code__, shared, name))
    return SimpleNamespace(**{name[1:]: shared[name] for name in names})
