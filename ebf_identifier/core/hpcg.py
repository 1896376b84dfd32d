"""HPCG: Hamming's modified predictor-corrector with step-size control, as IBM SSP wrote it.

The thesis integrated the EBF/STOL runs with "Hamming's fourth order predictor-corrector" on
an IBM 370 (sec. IV), most likely through the Scientific Subroutine Package's routine HPCG
(single precision) or DHPCG (double). This module follows the structure of DHPCG, read from
its Fortran text (SSP's METHOD section cites Ralston & Wilf, *Mathematical Methods for
Digital Computers*, 1960, pp. 95-109, and Ralston, "Runge-Kutta methods with minimum error
bounds", Math. Comp. 16, 1962); the code is this project's own. SSP's parts and names:

- **PRMT(3)**, the initial increment: here the output step ``h`` of :meth:`HPCG.step` (in
  sampled use the sample interval). The increment in force is ``k = h / 2^IHLF``; it is
  never above ``h``.
- **DERY**, the error weights (their sum is 1): ``weights``, default ``1/N`` each.
- **The start** (DHCG 1380-2200). One Ralston step of the increment ``H`` is compared with
  two steps of ``H/2``; the test value is ``DELT = 1/15 sum_i w_i |y_{H/2,H/2} - y_H|``.
  Above PRMT(4) the increment is bisected again (the half step's value becoming the one-step
  value of the new increment); at or below it the start goes on with ``k = H/2``: a third
  Ralston step gives ``y_3``, and the starting values are then *refined* with the
  derivatives ``f_0 .. f_3``::

      y_1 = y_0 + k/24 (9 f_0 + 19 f_1 - 5 f_2 + f_3)
      y_2 = y_0 + k/3 (f_0 + 4 f_1 + f_2)            (f_1 of the refined y_1)
      y_3 = y_0 + 3k/8 (f_0 + 3 f_1 + 3 f_2 + f_3)    (f_1, f_2 refined, f_3 Ralston's)

  The start always bisects once: its three steps reach ``1.5 H``. So that they end inside
  the output step (a sampled caller has its samples at the ends of ``h`` only), the start
  tests ``H = h/2``, which counts as one bisection: after a start ``IHLF >= 2``.
- **A step** (DHCG 2710-2920): with ``P - C`` of the previous step (zero after a start)::

      p_{n+1} = y_{n-3} + 4k/3 (2 f_n - f_{n-1} + 2 f_{n-2})           predictor
      m_{n+1} = p_{n+1} - 112/121 (P - C)_n                             modifier
      c_{n+1} = (9 y_n - y_{n-2} + 3k (f(m_{n+1}) + 2 f_n - f_{n-1})) / 8   corrector
      y_{n+1} = c_{n+1} + 9/121 (p_{n+1} - c_{n+1})                      final value

- **The error test** (DHCG 2950-2980): ``DELT = sum_i w_i |p_i - c_i|`` against the
  tolerance PRMT(4): the predictor-corrector difference itself, with no 9/121 (that factor
  is only in the final value). ``DELT >= tolerance`` halves the increment.
- **Halving** (DHCG 3360-3630): the history on the half grid ending at ``t_n`` comes from
  SSP's 4-point formulas (``k'`` the new increment)::

      y_{n-1/2} = (80 y_n + 135 y_{n-1} + 40 y_{n-2} + y_{n-3}) / 256
                  - 30 k'/256 (f_n - 6 f_{n-1} - f_{n-2})
      y_{n-3/2} = (12 y_n + 135 y_{n-1} + 108 y_{n-2} + y_{n-3}) / 256
                  - 6 k'/256 (f_n + 18 f_{n-1} - 9 f_{n-2})

  (exact for polynomials up to degree 6), their derivatives evaluated, and ``P - C`` recomputed on the new grid
  from Simpson's 3/8 rule, whose residual is 27/242 of Hamming's ``P - C``::

      (P - C) = 242/27 (y_n - y_{n-3}) - 121/36 k (f_n + 3 f_{n-1} + 3 f_{n-2} + f_{n-3})

  then the step is taken again. **IHLF** counts the bisections in force.
- **Doubling** (DHCG 3080-3320): when ``DELT <= PRMT(4)/50``, ``IHLF > 0``, seven points of
  history on the grid and ``ISTEP >= 4`` steps since the last change, the increment is
  doubled: every other point of the history is kept and ``P - C`` recomputed by the same
  3/8-rule formula. SSP doubles only at an even ISTEP (a point of the doubled grid counted
  from the last change); here the condition is that the output time ``t + h`` is on the
  doubled grid, the same rule counted from the point the caller needs.
- **IHLF = 11** (DHCG 1740-1790, 3360-3370): a test that still fails at ``IHLF = 10``
  (``k = h / 1024``). SSP then accepts that step, outputs it with ``IHLF = 11`` and returns:
  the integration stops. Here :class:`HalvingLimitError` is raised (one line: where, the
  error, the tolerance), unless ``past_limit`` is set (``identifier.integrator_past_limit``),
  when the step is accepted as SSP accepts it and the run goes on at ``k = h / 1024``
  (counted in :attr:`HPCG.limit_hits`). IHLF = 12, 13 (zero or wrong-signed increment) are a
  ``ValueError`` of :meth:`HPCG.step`.

A test value that is not finite (the state has blown up) is not a reason to halve: the step
is accepted as it is (:attr:`HPCG.unchecked`) and the caller's divergence guard decides.
``fun`` is evaluated at sub-step times between ``t`` and ``t + h``, and a halving evaluates
it at ``t_n - k'`` and ``t_n - 3k'``, up to 1.5 sub-steps before the newest point (in a
sampled caller possibly before ``t``, where it holds its first sample).
"""

import math

import numpy as np

from ebf_identifier.core.errors import UserError
from ebf_identifier.core.integrators import Fun
from ebf_identifier.core.integrators import rk4_step

__all__ = ['HPCG', 'HalvingLimitError', 'ralston_step']

# Ralston's fourth-order Runge-Kutta (minimum truncation-error bound; Ralston 1962), the
# starter of HPCG: nodes a, coefficients b and weights w, exact in sqrt(5).
_R5 = 5.0 ** 0.5
_RALSTON_A = (0.4, 0.875 - 3.0 * _R5 / 16.0, 1.0)
_RALSTON_B = ((0.4,),
              ((-2889.0 + 1428.0 * _R5) / 1024.0, (3785.0 - 1620.0 * _R5) / 1024.0),
              ((-3365.0 + 2094.0 * _R5) / 6040.0, (-975.0 - 3046.0 * _R5) / 2552.0,
               (467040.0 + 203968.0 * _R5) / 240845.0))
_RALSTON_W = ((263.0 + 24.0 * _R5) / 1812.0, (125.0 - 1000.0 * _R5) / 3828.0,
              (3426304.0 + 1661952.0 * _R5) / 5924787.0, (30.0 - 4.0 * _R5) / 123.0)


def ralston_step(fun: Fun, t: float, y: np.ndarray, h: float, f0=None) -> np.ndarray:
    """Advance ``y`` by one step of Ralston's fourth-order Runge-Kutta method.

    ``k1 = f(t, y)``, ``k_i = f(t + a_i h, y + h sum_j b_ij k_j)``,
    ``y_{n+1} = y_n + h sum_i w_i k_i`` with the coefficients above (a = 0.4, 0.4557, 1).

    :param f0: ``fun(t, y)`` when the caller has it (not evaluated again).
    """
    k = [fun(t, y) if f0 is None else f0]
    for a, b in zip(_RALSTON_A, _RALSTON_B):
        k.append(fun(t + a * h, y + h * sum(bj * kj for bj, kj in zip(b, k))))
    return y + h * sum(w * ki for w, ki in zip(_RALSTON_W, k))


def _rk4(fun: Fun, t: float, y: np.ndarray, h: float, f0=None) -> np.ndarray:
    return rk4_step(fun, t, y, h)


class HalvingLimitError(UserError, ArithmeticError):
    """HPCG's IHLF = 11: the error test still fails with the increment bisected 10 times."""


def _pc_from_38(y_new, y_old, f_new, f_1, f_2, f_old, k: float) -> np.ndarray:
    """Hamming's ``P - C`` from Simpson's 3/8 rule over the last three steps (SSP)."""
    # (P - C) = 242/27 (y_n - y_{n-3}) - 121/36 k (f_n + 3 f_{n-1} + 3 f_{n-2} + f_{n-3})
    return (242.0 / 27.0) * (y_new - y_old) - (121.0 / 36.0) * k * (
        f_new + 3.0 * (f_1 + f_2) + f_old)


class HPCG:
    """Hamming's modified predictor-corrector with SSP's step control (module docstring).

    One call of :meth:`step` advances from ``t`` to ``t + h`` (the output step) in sub-steps
    ``k = h / 2^IHLF``; the history (seven points of ``y`` and of ``f`` on the current grid,
    and ``P - C``) carries over to the next call when it continues where this one ended (same
    ``t``, ``y`` and ``h``); anything else starts again (:attr:`restarts`).

    :param tolerance: PRMT(4), the bound on ``sum_i w_i |p_i - c_i|`` (units of the weighted
        state), > 0.
    :param weights: DERY, the error weights, shape (N,), >= 0, summing to 1; None: ``1/N``.
    :param starter: ``'ralston'`` (SSP) or ``'rk4'`` (classical Runge-Kutta in the start).
    :param past_limit: at IHLF = 11 accept the step and go on instead of raising
        :class:`HalvingLimitError`.
    """

    name = 'hpcg'
    order = 4
    evaluations = 2
    #: IHLF beyond which SSP gives up (IHLF = 11)
    MAX_HALVINGS = 10
    #: DELT below this fraction of PRMT(4) allows a doubling (PRMT(4)/50)
    DOUBLE_BELOW = 0.02

    def __init__(self, tolerance: float = 1e-6, weights=None, starter: str = 'ralston',
                 past_limit: bool = False):
        if isinstance(tolerance, bool) or not (
                isinstance(tolerance, (int, float)) and tolerance > 0):
            raise ValueError(f'integrator tolerance: expected a number > 0, got {tolerance!r}')
        if starter not in ('ralston', 'rk4'):
            raise ValueError(f"integrator starter: expected 'ralston' or 'rk4', got {starter!r}")
        if weights is not None:
            weights = np.asarray(weights, dtype=float)
            if (weights.ndim != 1 or not np.isfinite(weights).all() or (weights < 0).any()
                    or abs(weights.sum() - 1.0) > 1e-9):
                raise ValueError('integrator weights: expected finite weights >= 0 summing to '
                                 f'1 (SSP DERY), got {weights.tolist()!r}')
        if not isinstance(past_limit, bool):
            raise ValueError(f'integrator past_limit: expected true or false, got '
                             f'{past_limit!r}')
        self.tolerance = float(tolerance)
        self.weights = weights
        self.starter = starter
        self.past_limit = past_limit
        self._rk = ralston_step if starter == 'ralston' else _rk4
        self._restarts = 0
        #: since construction: increments halved because a test failed, doublings, steps of
        #: the predictor-corrector accepted, Runge-Kutta steps of the starts, IHLF = 11 events
        #: passed (``past_limit``), steps accepted untested (non-finite test value)
        self.halvings = 0
        self.doublings = 0
        self.hamming_steps = 0
        self.start_steps = 0
        self.limit_hits = 0
        self.unchecked = 0
        #: calls whose right-hand side no longer gave the history's last derivative (a
        #: restart each)
        self.rhs_changes = 0
        #: failed tests answered by a start from the newest point instead of a halving
        #: (the half grid would have reached back before the call's ``t``)
        self.halving_starts = 0
        self._clear()

    def _clear(self) -> None:
        self._ys: list[np.ndarray] = []   # y on the grid of k, newest last (<= 7)
        self._fs: list[np.ndarray] = []   # f at the same points (<= 7)
        self._dpc: np.ndarray | None = None   # P - C of the last step (SSP's AUX(16))
        self._h: float | None = None      # output step (PRMT(3))
        self._k: float | None = None      # increment in force
        self._t_end: float | None = None
        self._t_f: float | None = None    # time of the newest point (its f's time)
        self._ihlf = 0                    # bisections of h in force
        self._istep = 0                   # steps since the last change of k

    # ------------------------------------------------------------------ state
    @property
    def sub_step(self) -> float | None:
        """The increment in force ``k`` (None before the first step)."""
        return self._k

    @property
    def ihlf(self) -> int:
        """SSP's IHLF: bisections of the output step in force (``k = h / 2^IHLF``)."""
        return self._ihlf

    @property
    def pc(self) -> np.ndarray | None:
        """``P - C`` of the last step as the next modifier uses it (SSP's AUX(16)), a copy."""
        return None if self._dpc is None else self._dpc.copy()

    @property
    def restarts(self) -> int:
        """How many times the history was started again after the first start."""
        return self._restarts

    def history(self) -> list[np.ndarray]:
        """Copies of the states held on the current grid, oldest first."""
        return [y.copy() for y in self._ys]

    def reset(self) -> None:
        """Forget the history: the next step starts again (SSP's start)."""
        if self._ys:
            self._restarts += 1
        self._clear()

    def _continues(self, t: float, y: np.ndarray, h: float) -> bool:
        if self._h is None or self._t_end is None:
            return False
        same_h = abs(h - self._h) <= 1e-9 * abs(self._h)
        same_t = abs(t - self._t_end) <= 1e-9 * max(abs(h), 1e-300) + 1e-12 * abs(t)
        same_y = y is self._ys[-1] or np.array_equal(y, self._ys[-1])
        return same_h and same_t and same_y

    def _test(self, d: np.ndarray) -> float:
        """``sum_i w_i |d_i|`` (SSP's DELT before any factor)."""
        a = np.abs(d)
        return float(np.sum(a) / a.size if self.weights is None else np.dot(self.weights, a))

    def _limit(self, t: float, delta: float) -> None:
        """IHLF = 11: raise, or count it and go on (``past_limit``)."""
        if not self.past_limit:
            h, k = self._h, self._k
            self._clear()
            what = (f'the local error test value {delta:.3g} exceeds'
                    if math.isfinite(delta) else 'the local error test cannot meet')
            raise HalvingLimitError(
                f'hpcg: at t = {t:.6g} s {what} the tolerance {self.tolerance:.3g} with the '
                f'output step {h:g} s bisected {self.MAX_HALVINGS} times (sub-step {k:.3g} s; '
                'SSP HPCG: IHLF = 11); raise identifier.integrator_tolerance, or set '
                'identifier.integrator_past_limit to go on')
        self.limit_hits += 1

    # ------------------------------------------------------------------ the start
    def _start(self, fun: Fun, t0: float, y0: np.ndarray, h: float, ihlf: int = 1,
               f0=None) -> None:
        """SSP's start from ``t0``: the increment ``h / 2^ihlf`` tested and bisected until
        the Runge-Kutta test passes, three steps, refinement."""
        rk = self._rk
        f0 = fun(t0, y0) if f0 is None else f0
        k = h / 2.0 ** ihlf
        if ihlf >= self.MAX_HALVINGS:
            self._h, self._k = h, k
            self._limit(t0, math.nan)
            ihlf = self.MAX_HALVINGS - 1
            k = h / 2.0 ** ihlf
        z = rk(fun, t0, y0, k, f0)                 # one step of the increment under test
        self.start_steps += 1
        while True:
            ihlf += 1
            k *= 0.5
            y1 = rk(fun, t0, y0, k, f0)
            f1 = fun(t0 + k, y1)
            y2 = rk(fun, t0 + k, y1, k, f1)
            self.start_steps += 2
            # DELT = 1/15 sum_i w_i |y_{k,k} - y_{2k}|
            delta = self._test(y2 - z) / 15.0
            if delta <= self.tolerance:
                break
            if not math.isfinite(delta):
                self.unchecked += 1
                break
            if ihlf >= self.MAX_HALVINGS:
                self._h, self._k = h, k
                self._limit(t0 + 2.0 * k, delta)
                break
            self.halvings += 1
            z = y1                                 # the one-step value of the new k
        f2 = fun(t0 + 2.0 * k, y2)
        y3 = rk(fun, t0 + 2.0 * k, y2, k, f2)
        f3 = fun(t0 + 3.0 * k, y3)
        self.start_steps += 1
        # refinement of the starting values (SSP DHCG 1970-2190)
        # y_1 = y_0 + k/24 (9 f_0 + 19 f_1 - 5 f_2 + f_3)
        y1 = y0 + (k / 24.0) * (9.0 * f0 + 19.0 * f1 - 5.0 * f2 + f3)
        f1 = fun(t0 + k, y1)
        # y_2 = y_0 + k/3 (f_0 + 4 f_1 + f_2)
        y2 = y0 + (k / 3.0) * (f0 + 4.0 * f1 + f2)
        f2 = fun(t0 + 2.0 * k, y2)
        # y_3 = y_0 + 3k/8 (f_0 + 3 f_1 + 3 f_2 + f_3)
        y3 = y0 + (3.0 * k / 8.0) * (f0 + 3.0 * (f1 + f2) + f3)
        f3 = fun(t0 + 3.0 * k, y3)
        self._ys, self._fs = [y0, y1, y2, y3], [f0, f1, f2, f3]
        self._t_f = t0 + 3.0 * k
        self._dpc = np.zeros_like(y0)
        self._h, self._k, self._ihlf, self._istep = h, k, ihlf, 3

    # ------------------------------------------------------------------ halving, doubling
    def _halve(self, fun: Fun, t_n: float) -> None:
        """The history on the half grid ending at ``t_n`` (SSP's 4-point formulas)."""
        ys, fs = self._ys, self._fs
        y_n, y_1, y_2, y_3 = ys[-1], ys[-2], ys[-3], ys[-4]
        f_n, f_1, f_2 = fs[-1], fs[-2], fs[-3]
        k = 0.5 * self._k
        # y_{n-1/2} = (80 y_n + 135 y_{n-1} + 40 y_{n-2} + y_{n-3})/256
        #             - 30 k'/256 (f_n - 6 f_{n-1} - f_{n-2})
        y_a = ((80.0 * y_n + 135.0 * y_1 + 40.0 * y_2 + y_3) / 256.0
               - (30.0 * k / 256.0) * (f_n - 6.0 * f_1 - f_2))
        # y_{n-3/2} = (12 y_n + 135 y_{n-1} + 108 y_{n-2} + y_{n-3})/256
        #             - 6 k'/256 (f_n + 18 f_{n-1} - 9 f_{n-2})
        y_b = ((12.0 * y_n + 135.0 * y_1 + 108.0 * y_2 + y_3) / 256.0
               - (6.0 * k / 256.0) * (f_n + 18.0 * f_1 - 9.0 * f_2))
        f_a = fun(t_n - k, y_a)
        f_b = fun(t_n - 3.0 * k, y_b)
        self._ys, self._fs = [y_b, y_1, y_a, y_n], [f_b, f_1, f_a, f_n]
        self._dpc = _pc_from_38(y_n, y_b, f_n, f_a, f_1, f_b, k)
        self._k = k
        self._ihlf += 1
        self._istep = 0
        self.halvings += 1

    def _double(self) -> None:
        """Every other point of the history, P - C on the doubled grid."""
        ys, fs = self._ys[-7::2], self._fs[-7::2]
        k = 2.0 * self._k
        self._dpc = _pc_from_38(ys[3], ys[0], fs[3], fs[2], fs[1], fs[0], k)
        self._ys, self._fs = ys, fs
        self._k = k
        self._ihlf -= 1
        self._istep = 0
        self.doublings += 1

    def _start_again(self, fun: Fun, t_n: float, left: int) -> int:
        """A failed test whose halving would need the history before the call's start:
        SSP's start from the newest point, testing the current increment (half of it when a
        single sub-step is left); returns the sub-steps left at the new increment."""
        h, ihlf = self._h, self._ihlf + (0 if left >= 2 else 1)
        remaining = left * self._k
        y_n, f_n = self._ys[-1], self._fs[-1]
        self.halvings += 1
        self.halving_starts += 1
        self._start(fun, t_n, y_n, h, ihlf, f0=f_n)
        return int(round(remaining / self._k)) - 3

    # ------------------------------------------------------------------ a step
    def step(self, fun: Fun, t: float, y: np.ndarray, h: float) -> np.ndarray:
        """Advance ``y`` from ``t`` to ``t + h`` in controlled sub-steps.

        :param fun: right-hand side ``fun(t, y) -> ydot``, shapes (N,) -> (N,).
        :param t: time at the start (normally the end of the previous call), s.
        :param y: state at ``t``, shape (N,); a value other than the last one returned
            starts again.
        :param h: output step, the largest sub-step, > 0 (a different one starts again).
        :return: state at ``t + h``, shape (N,).
        A call that continues the history first evaluates ``fun(t, y)``: when that is not the
        history's last derivative, the right-hand side has changed at ``t`` (a caller that
        holds gains over each output step changes them there) and the history, which belongs
        to the old one, is started again (:attr:`rhs_changes`): a multistep method is not
        carried across a discontinuity of ``f``.

        :raises HalvingLimitError: IHLF = 11 without ``past_limit``.
        :raises ValueError: ``h`` not a finite number > 0 (SSP's IHLF = 12, 13).
        """
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f'hpcg: output step: expected a finite number > 0, got {h!r}')
        # (at the time the history's last derivative was evaluated: t up to rounding, so that
        # a caller's time-dependent input gives the same value when nothing changed)
        if (self._continues(t, y, h)
                and not np.array_equal(fun(self._t_f, self._ys[-1]), self._fs[-1])):
            # the caller's right-hand side changed at t (a gain schedule's band, a new
            # setting): the history belongs to the old one, so start again
            self.rhs_changes += 1
            self._t_end = None
        if not self._continues(t, y, h):
            if self._ys:
                self._restarts += 1
            self._clear()
            self._start(fun, t, np.asarray(y, dtype=float), h)
            left = int(round(h / self._k)) - 3
        else:
            left = int(round(h / self._k))
        # fun is evaluated in [t, t + h] only: no halving interpolates before t
        t_low = t - 1e-9 * h
        tol = self.tolerance
        while left > 0:
            k = self._k
            t_n = t + (h - left * k)
            # the new point's time, t + h exactly at the last sub-step
            t_new = t + (h - (left - 1) * k)
            ys, fs = self._ys, self._fs
            # p_{n+1} = y_{n-3} + 4k/3 (2 f_n - f_{n-1} + 2 f_{n-2})
            p = ys[-4] + (4.0 * k / 3.0) * (2.0 * fs[-1] - fs[-2] + 2.0 * fs[-3])
            # m_{n+1} = p_{n+1} - 112/121 (P - C)_n
            m = p - (112.0 / 121.0) * self._dpc
            # c_{n+1} = (9 y_n - y_{n-2} + 3k (f(m_{n+1}) + 2 f_n - f_{n-1})) / 8
            c = (9.0 * ys[-1] - ys[-3]
                 + 3.0 * k * (fun(t_new, m) + 2.0 * fs[-1] - fs[-2])) / 8.0
            dpc = p - c
            # y_{n+1} = c_{n+1} + 9/121 (p_{n+1} - c_{n+1})
            y_next = c + (9.0 / 121.0) * dpc
            # DELT = sum_i w_i |p_i - c_i|   (SSP: no 9/121 here)
            delta = self._test(dpc)
            if not delta < tol:
                if not math.isfinite(delta):
                    self.unchecked += 1
                elif self._ihlf < self.MAX_HALVINGS and t_n - 1.5 * k >= t_low:
                    self._halve(fun, t_n)
                    left *= 2
                    continue
                elif self._ihlf < self.MAX_HALVINGS:
                    # the half grid would reach back before t: start again from t_n instead
                    # (the start's increment k, or k/2 when one sub-step is left)
                    left = self._start_again(fun, t_n, left)
                    continue
                else:
                    self._limit(t_new, delta)
            f_next = fun(t_new, y_next)
            self._t_f = t_new
            self._dpc = dpc
            self._ys = (ys + [y_next])[-7:]
            self._fs = (fs + [f_next])[-7:]
            self._istep += 1
            self.hamming_steps += 1
            left -= 1
            if (delta <= self.DOUBLE_BELOW * tol and self._ihlf > 0 and len(self._ys) == 7
                    and self._istep >= 4 and left % 2 == 0):
                self._double()
                left //= 2
        self._t_end = t + h
        return self._ys[-1]
