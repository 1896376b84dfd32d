"""The fixed-step integrators: classical Runge-Kutta and Hamming's method (and HPCG's parts).

Each advances ``ydot = fun(t, y)`` (1-D arrays) by one step ``h``:

- ``rk4``: the classical fourth-order Runge-Kutta method. One-step, four evaluations of
  ``fun`` per step, at ``t``, ``t + h/2`` (twice) and ``t + h``. The thesis integrated the
  spring with it (section III.B).
- ``hamming``: Hamming's fourth-order predictor-corrector with modifier (Ralston & Rabinowitz,
  *A First Course in Numerical Analysis*, 1965, sec. 5.7; the HPCG routine of IBM's Scientific
  Subroutine Package, which the thesis's IBM 370 runs most likely used). A multistep method:
  it needs ``y`` at the four preceding points and ``fun`` at the three preceding ones, so it is
  started by three RK4 steps and keeps that history explicitly. Two evaluations per step, both
  at grid points ``t + h`` -- which is why a sampled identifier driven by Hamming needs no
  interpolation between samples. The thesis integrated the EBF/STOL runs with it (section IV).
- ``hpcg``: Hamming's method with step-size control, as the SSP routine HPCG does it
  (:class:`~.hpcg.HPCG`, in its own module): sub-steps ``h / 2^L`` halved when the predictor-corrector difference
  exceeds a tolerance, doubled back when it is far below, never above ``h``; started by
  Ralston's fourth-order Runge-Kutta. Its sub-steps fall between the grid points, so a
  sampled caller interpolates there (first-order hold), as for RK4's midpoint stages.

An integrator is a small object with ``step(fun, t, y, h) -> y_next``, ``reset()`` and
``history()`` (a copy of what it remembers, for checks); the history of a multistep method
belongs to the object, and a change of step size restarts it
(the history would be on another grid). :mod:`.integration` maps names to classes, as scipy's
``METHODS`` does.
"""

from typing import Callable

import numpy as np

Fun = Callable[[float, np.ndarray], np.ndarray]

__all__ = ['Fun', 'Hamming', 'RK4', 'hamming_pmc', 'rk4_step']


def rk4_step(fun: Fun, t: float, y: np.ndarray, h: float) -> np.ndarray:
    """Advance ``y`` from ``t`` to ``t + h`` by one classical Runge-Kutta step.

    :param fun: right-hand side ``fun(t, y) -> ydot``, shapes (N,) -> (N,).
    :param t: time at the start of the step.
    :param y: state at ``t``, shape (N,).
    :param h: step size.
    :return: state at ``t + h``, shape (N,).
    """
    k1 = fun(t, y)
    k2 = fun(t + 0.5 * h, y + (0.5 * h) * k1)
    k3 = fun(t + 0.5 * h, y + (0.5 * h) * k2)
    k4 = fun(t + h, y + h * k3)
    # y_{n+1} = y_n + h/6 (k1 + 2 k2 + 2 k3 + k4)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


class RK4:
    """Classical fourth-order Runge-Kutta (stateless)."""

    name = 'rk4'
    order = 4
    #: evaluations of ``fun`` per step
    evaluations = 4

    def reset(self) -> None:
        """Nothing to forget: RK4 keeps no history."""

    def history(self) -> None:
        """RK4 keeps no history: None."""
        return None

    @property
    def restarts(self) -> int:
        """Number of history restarts (always 0 for a one-step method)."""
        return 0

    def step(self, fun: Fun, t: float, y: np.ndarray, h: float) -> np.ndarray:
        """Advance one step; see :func:`rk4_step`."""
        return rk4_step(fun, t, y, h)


class Hamming:
    """Hamming's fourth-order predictor-corrector with modifier, started by RK4.

    With ``y_k``, ``f_k = fun(t_k, y_k)`` on an equidistant grid, one step is::

        p_{n+1} = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})          predictor (Milne)
        m_{n+1} = p_{n+1} - 112/121 (p_n - c_n)                        modifier
        c_{n+1} = (9 y_n - y_{n-2}) / 8
                  + 3h/8 (fun(t_{n+1}, m_{n+1}) + 2 f_n - f_{n-1})     corrector
        y_{n+1} = c_{n+1} + 9/121 (p_{n+1} - c_{n+1})                  final value

    The modifier term is zero on the first Hamming step (no previous p, c). The first three
    steps after a (re)start are RK4 steps. Local truncation error O(h^5), global O(h^4).

    The object remembers the grid: a call whose ``t`` is not the end of the previous step,
    or whose ``h`` differs from the previous one (relative 1e-9), or :meth:`reset`, starts the
    history again (counted in :attr:`restarts`).
    """

    name = 'hamming'
    order = 4
    evaluations = 2

    def __init__(self) -> None:
        self._restarts = 0
        self._clear()

    def _clear(self) -> None:
        self._ys: list[np.ndarray] = []   # y_{n-3} .. y_n (at most 4)
        self._fs: list[np.ndarray] = []   # f_{n-2} .. f_n (at most 3)
        self._h: float | None = None
        self._t_end: float | None = None
        self._pc: tuple[np.ndarray, np.ndarray] | None = None   # (p_n, c_n)

    @property
    def restarts(self) -> int:
        """How many times the history was started again after the first start."""
        return self._restarts

    @property
    def history_length(self) -> int:
        """Points of history held (4 means Hamming steps are being taken)."""
        return len(self._ys)

    def history(self) -> list[np.ndarray]:
        """Copies of the states held, ``y_{n-3} .. y_n`` (fewer while starting)."""
        return [y.copy() for y in self._ys]

    def reset(self) -> None:
        """Forget the history: the next steps are RK4 start-up steps again."""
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

    def step(self, fun: Fun, t: float, y: np.ndarray, h: float, pmc=None) -> np.ndarray:
        """Advance ``y`` from ``t`` to ``t + h``.

        :param fun: right-hand side ``fun(t, y) -> ydot``.
        :param t: time at the start of the step (the end of the previous one, normally).
        :param y: state at ``t``; when it is not the value this method returned last, the
            history is restarted (someone changed the state in between).
        :param h: step size; a different step size restarts the history.
        :param pmc: a replacement of :func:`hamming_pmc` with its signature and results
            (a compiled one, :mod:`.compiled`), which may return ``fun(t + h, y_{n+1})`` as
            a fourth result; None: :func:`hamming_pmc`.
        :return: state at ``t + h``.
        """
        if not self._continues(t, y, h):
            if self._ys:
                self._restarts += 1
            self._clear()
            self._ys = [y]
            self._fs = [fun(t, y)]
        f_next = None
        if len(self._ys) < 4:
            y_next = rk4_step(fun, t, y, h)
        else:
            y_next, f_next = self._hamming(fun, t, h, pmc)
        self._h = h
        self._t_end = t + h
        self._ys.append(y_next)
        self._fs.append(fun(t + h, y_next) if f_next is None else f_next)
        if len(self._ys) > 4:
            del self._ys[0]
        if len(self._fs) > 3:
            del self._fs[0]
        return y_next

    def _hamming(self, fun: Fun, t: float, h: float, pmc=None):
        """``(y_{n+1}, fun(t + h, y_{n+1}) or None)`` by one predictor-modifier-corrector."""
        p, c, y_next, *f_next = (pmc or hamming_pmc)(fun, t, h, self._ys, self._fs, self._pc)
        self._pc = (p, c)
        return y_next, (f_next[0] if f_next else None)


def hamming_pmc(fun: Fun, t: float, h: float, ys, fs, pc):
    """One Hamming step from the history: ``(p_{n+1}, c_{n+1}, y_{n+1})``.

    :param ys: ``y_{n-3} .. y_n`` on the grid of step ``h``.
    :param fs: ``f_{n-2} .. f_n``.
    :param pc: ``(p_n, c_n)`` of the previous step, or None (no modifier).
    """
    y_n3, y_n2, _, y_n = ys
    f_n2, f_n1, f_n = fs
    # p_{n+1} = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})
    p = y_n3 + (4.0 * h / 3.0) * (2.0 * f_n - f_n1 + 2.0 * f_n2)
    # m_{n+1} = p_{n+1} - 112/121 (p_n - c_n)
    m = p if pc is None else p - (112.0 / 121.0) * (pc[0] - pc[1])
    # c_{n+1} = (9 y_n - y_{n-2})/8 + 3h/8 (f(t_{n+1}, m_{n+1}) + 2 f_n - f_{n-1})
    c = (9.0 * y_n - y_n2) / 8.0 + (3.0 * h / 8.0) * (fun(t + h, m) + 2.0 * f_n - f_n1)
    # y_{n+1} = c_{n+1} + 9/121 (p_{n+1} - c_{n+1})
    return p, c, c + (9.0 / 121.0) * (p - c)
