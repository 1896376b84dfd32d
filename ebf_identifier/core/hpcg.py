"""HPCG: Hamming's predictor-corrector with step-size control, after IBM SSP's routine.

Built on the fixed-step formulas of :mod:`.integrators` (:func:`~.integrators.hamming_pmc`,
:func:`~.integrators.rk4_step`, the history handling of :class:`~.integrators.Hamming`).
"""

import math

import numpy as np

from ebf_identifier.core.integrators import Fun
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.integrators import hamming_pmc
from ebf_identifier.core.integrators import rk4_step

__all__ = ['HPCG', 'ralston_step']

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


def ralston_step(fun: Fun, t: float, y: np.ndarray, h: float) -> np.ndarray:
    """Advance ``y`` by one step of Ralston's fourth-order Runge-Kutta method.

    ``k1 = f(t, y)``, ``k_i = f(t + a_i h, y + h sum_j b_ij k_j)``,
    ``y_{n+1} = y_n + h sum_i w_i k_i`` with the coefficients above (a = 0.4, 0.4557, 1).
    """
    k = [fun(t, y)]
    for a, b in zip(_RALSTON_A, _RALSTON_B):
        k.append(fun(t + a * h, y + h * sum(bj * kj for bj, kj in zip(b, k))))
    return y + h * sum(w * ki for w, ki in zip(_RALSTON_W, k))


class HPCG:
    """Hamming's predictor-modifier-corrector with step-size control, as IBM SSP's HPCG.

    One call of :meth:`step` advances from ``t`` to ``t + h`` (the output step: in sampled
    use, the sample interval) in sub-steps ``k = h / 2^L``. Each Hamming sub-step (the
    formulae of :class:`Hamming`) estimates its local error from the predictor-corrector
    difference, with weights ``w_i`` (default ``1/N`` each, as HPCG's error weights)::

        delta = 9/121 sum_i w_i |c_i - p_i|

    - ``delta > tolerance``: the sub-step is rejected and ``k`` halved; the history on the
      half grid is interpolated (cubic Hermite from ``y`` and ``f`` at the old points:
      ``y_{n-1/2} = (y_{n-1} + y_n)/2 + k/8 (f_{n-1} - f_n)``, one new evaluation), and the
      step is taken again (:attr:`halvings`; at most :attr:`MAX_HALVINGS` below ``h``,
      after which the sub-step is accepted as it is, as HPCG stops halving);
    - ``delta < DOUBLE_BELOW * tolerance`` (HPCG: 2 %), seven points of history on the
      grid and ``2 k <= h`` with the output time still on the doubled grid: ``k`` is
      doubled, the history taken from every other point (:attr:`doublings`).

    During a start the starter's error is estimated from two half steps (Richardson:
    ``|y_k - y_{k/2, k/2}| / 15``, weighted as ``delta``); above the tolerance the start begins
    again at the current point with half the sub-step (a halving too). The modifier's
    ``p_n - c_n`` is scaled by ``2^-5`` (halving) or ``2^5`` (doubling), the
    factor of a local error of order 5. After a (re)start the first three sub-steps are
    steps of Ralston's fourth-order Runge-Kutta (:func:`ralston_step`), as HPCG starts; with
    ``starter='rk4'`` they are classical RK4 steps, and with an infinite tolerance the method
    is then :class:`Hamming`, bit for bit. ``fun`` is evaluated at sub-step times between
    ``t`` and ``t + h``: a caller with samples only at the ends interpolates (the sampled
    identifier holds them first-order, as for RK4's midpoint stages).

    :param tolerance: bound on ``delta`` (units of the weighted state), > 0.
    :param weights: error weights, shape (N,) or None (``1/N`` each).
    :param starter: ``'ralston'`` (HPCG) or ``'rk4'``.
    """

    name = 'hpcg'
    order = 4
    evaluations = 2
    MAX_HALVINGS = 10
    DOUBLE_BELOW = 0.02

    def __init__(self, tolerance: float = 1e-6, weights=None, starter: str = 'ralston'):
        if not (isinstance(tolerance, (int, float)) and tolerance > 0):
            raise ValueError(f'integrator tolerance: expected a number > 0, got {tolerance!r}')
        if starter not in ('ralston', 'rk4'):
            raise ValueError(f"integrator starter: expected 'ralston' or 'rk4', got {starter!r}")
        self.tolerance = float(tolerance)
        self.weights = None if weights is None else np.asarray(weights, dtype=float)
        self._start = ralston_step if starter == 'ralston' else rk4_step
        self._restarts = 0
        #: sub-steps rejected and halved, and sub-step doublings, since construction
        self.halvings = 0
        self.doublings = 0
        self._clear()

    def _clear(self) -> None:
        self._ys: list[np.ndarray] = []   # y on the sub-step grid, newest last (<= 7)
        self._fs: list[np.ndarray] = []   # f on it (<= 5)
        self._pc: tuple[np.ndarray, np.ndarray] | None = None
        self._h: float | None = None      # output step
        self._k: float | None = None      # sub-step
        self._t_end: float | None = None

    @property
    def sub_step(self) -> float | None:
        """The current sub-step ``k`` (None before the first step)."""
        return self._k

    # the same history handling as Hamming's (on the sub-step grid; reset forgets k too)
    restarts = Hamming.restarts
    history = Hamming.history
    reset = Hamming.reset
    _continues = Hamming._continues

    def _error(self, p: np.ndarray, c: np.ndarray) -> float:
        d = np.abs(c - p)
        w = self.weights
        # delta = 9/121 sum_i w_i |c_i - p_i|   (w_i = 1/N by default)
        return (9.0 / 121.0) * float(np.sum(d) / d.size if w is None else np.dot(w, d))

    def _halve(self, fun: Fun, t: float) -> None:
        """History on the half grid, ``t`` being the time of the newest point."""
        ys, fs, k = self._ys, self._fs, self._k
        h2 = 0.5 * k
        # cubic Hermite midpoints: y_{n-1/2} = (y_{n-1} + y_n)/2 + k/8 (f_{n-1} - f_n)
        y_a = 0.5 * (ys[-3] + ys[-2]) + (k / 8.0) * (fs[-3] - fs[-2])
        y_b = 0.5 * (ys[-2] + ys[-1]) + (k / 8.0) * (fs[-2] - fs[-1])
        self._ys = [y_a, ys[-2], y_b, ys[-1]]
        self._fs = [fs[-2], fun(t - h2, y_b), fs[-1]]
        if self._pc is not None:
            p, c = self._pc
            self._pc = (c + (p - c) / 32.0, c)
        self._k = h2
        self.halvings += 1

    def _double(self) -> None:
        self._ys = self._ys[-7::2]
        self._fs = self._fs[-5::2]
        if self._pc is not None:
            p, c = self._pc
            self._pc = (c + 32.0 * (p - c), c)
        self._k *= 2.0
        self.doublings += 1

    def step(self, fun: Fun, t: float, y: np.ndarray, h: float) -> np.ndarray:
        """Advance ``y`` from ``t`` to ``t + h`` in controlled sub-steps.

        :param fun: right-hand side ``fun(t, y) -> ydot``.
        :param t: time at the start (normally the end of the previous call).
        :param y: state at ``t``; a value other than the last one returned restarts.
        :param h: output step (the largest sub-step); a different one restarts.
        :return: state at ``t + h``.
        """
        if not self._continues(t, y, h):
            if self._ys:
                self._restarts += 1
            self._clear()
            self._k = h
            self._ys = [y]
            self._fs = [fun(t, y)]
        # sub-steps left to t + h at the current k (k = h / 2^L: exact in binary)
        left = int(round(h / self._k))
        while left:
            k = self._k
            tau = t + (h - left * k)
            delta = None
            if len(self._ys) < 4:
                y0 = self._ys[-1]
                y_next = self._start(fun, tau, y0, k)
                if k > h / 2 ** self.MAX_HALVINGS and math.isfinite(self.tolerance):
                    # the starter's error, from two half steps (Richardson, order 4: / 15)
                    half = self._start(fun, tau + 0.5 * k, self._start(fun, tau, y0, 0.5 * k),
                                       0.5 * k)
                    if not self._error(half, y_next) * (121.0 / 9.0) / 15.0 <= self.tolerance:
                        # start again from here with half the sub-step
                        self._ys, self._fs, self._pc = [y0], [self._fs[-1]], None
                        self._k = 0.5 * k
                        self.halvings += 1
                        left *= 2
                        continue
            else:
                p, c, y_next = hamming_pmc(fun, tau, k, self._ys[-4:], self._fs[-3:], self._pc)
                delta = self._error(p, c)
                if not delta <= self.tolerance and k > h / 2 ** self.MAX_HALVINGS:
                    self._halve(fun, tau)
                    left *= 2
                    continue
                self._pc = (p, c)
            left -= 1
            self._ys = (self._ys + [y_next])[-7:]
            self._fs = (self._fs + [fun(tau + k, y_next)])[-5:]
            if (delta is not None and delta < self.DOUBLE_BELOW * self.tolerance
                    and len(self._ys) == 7 and 2.0 * k <= h * (1 + 1e-12) and left % 2 == 0):
                self._double()
                left //= 2
        self._h = h
        self._t_end = t + h
        return self._ys[-1]
