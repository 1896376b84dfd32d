"""Validated configuration of the identifier: gains, schedules, initial values.

Everything the identifier of eq. 26, 30, 31 needs is one frozen, keyword-only dataclass,
:class:`IdentifierConfig`, that checks itself in ``__post_init__``. The YAML scenario, the
node's ROS parameters, a run-time parameter change and Python callers all end in this one
object, so one set of rules decides what is valid. A violation raises
:class:`~ebf_identifier.core.errors.ConfigError` (a ``ValueError`` and a ``UserError``) whose
``field`` is the argument refused (``'Gamma'``); its message names it and says what was
expected and what was given. Element names and gain schedules are in
:mod:`ebf_identifier.core.schedule`.

The rules (section II of the thesis):

- ``C`` (n x n) negative definite and ``P`` (n x n) symmetric positive definite, such that
  ``Q = -(C^T P + P C)`` is positive definite (eq. 14, 15): that makes ``V`` of eq. 9 a
  Lyapunov function of the error equation;
- ``Gamma`` (n x n) and ``Lambda`` (n x m) finite and >= 0 elementwise (eq. 30, 31); an
  element whose gain is zero keeps its initial value;
- gain schedules of Table 2's form: a gain element takes piecewise-constant values by bands
  of the magnitude of one state or input perturbation; band lower bounds start at 0 and
  increase strictly, values are finite and >= 0.

(Just over 400 lines: one self-validating dataclass, whose rules read best in one place.)
"""

import bisect
from dataclasses import dataclass
from dataclasses import field
import math
from typing import Sequence

import numpy as np

from ebf_identifier.core.clock import seconds
from ebf_identifier.core.identifiability import MonitorConfig
from ebf_identifier.core.integration import METHODS
from ebf_identifier.core.laws import LawConfig
from ebf_identifier.core.laws import make_law
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.schedule import element_name
from ebf_identifier.core.schedule import Schedule
from ebf_identifier.core.errors import ConfigError

# ConfigError, Schedule and the element names are re-exported: callers import them from here
__all__ = ['ConfigError', 'IdentifierConfig', 'Schedule', 'diagonal', 'element_index',
           'element_name']


#: Default per-element limit of |x_i| and |u_j| (an "absurd" perturbation) and largest
#: accepted value of any limit or bound (so that products of them stay finite).
_DEFAULT_MAX = 1e6
_LIMIT = 1e100
#: Longest sample period, ns (what an int64, as PlantDescription.dt_ns, holds)
_MAX_DT_NS = 2 ** 63 - 1


def _names(value, name: str) -> tuple:
    """A name or a list of names as a tuple of str, or a ConfigError naming ``name``."""
    if isinstance(value, str):
        return (value,)
    try:
        names = tuple(value)
    except TypeError:
        raise ConfigError(f'expected a list of element names, got {value!r}',
                          field=name) from None
    bad = [v for v in names if not isinstance(v, str)]
    if bad:
        raise ConfigError(f'expected element names such as g11, got {bad[0]!r}', field=name)
    return names


def _array(value, name: str) -> np.ndarray:
    """Any array-like of numbers as a float array, or a ConfigError naming ``name``."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f'expected a matrix of numbers, got {value!r}', field=name)
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f'expected a matrix of numbers, got {value!r}', field=name) from None


def _matrix(value, shape: tuple[int, int], name: str) -> np.ndarray:
    """Coerce to a float matrix of ``shape``: accepts (r, c) nested or flat row-major."""
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f'expected a {shape[0]} x {shape[1]} matrix of numbers, got '
                          f'{value!r}', field=name) from None
    if arr.shape != shape:
        if arr.ndim == 1 and arr.size == shape[0] * shape[1]:
            arr = arr.reshape(shape)
        else:
            raise ConfigError(
                f'expected shape {shape[0]} x {shape[1]} (or {shape[0] * shape[1]} values '
                f'row-major), got shape {" x ".join(map(str, arr.shape)) or "scalar"}',
                field=name)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f'expected finite values, got {arr.tolist()}', field=name)
    arr.setflags(write=False)
    return arr


def _min_eig(sym: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (sym + sym.T)).min())


@dataclass(frozen=True, kw_only=True)
class IdentifierConfig:
    """Gains and initial values of the identifier (eq. 26, 30, 31).

    :param C: error-feedback matrix, (n, n), negative definite; 1/s.
    :param P: Lyapunov weight, (n, n), symmetric positive definite, with
        ``Q = -(C^T P + P C)`` positive definite.
    :param Gamma: adaptation gains of G, (n, n), >= 0 (before ``vary`` masks them).
    :param Lambda: adaptation gains of H, (n, m), >= 0.
    :param G0: initial G, (n, n).
    :param H0: initial H, (n, m).
    :param vary: the elements allowed to vary (``'g11'``, ``'h12'``, ...); the gain of every
        other element is taken as zero, so it keeps its initial value. ``None`` means every
        element with a non-zero gain varies.
    :param schedules: gain schedules (Table 2); a scheduled gain replaces the element of
        Gamma/Lambda, band by band.
    :param integrator: ``'rk4'``, ``'hamming'`` or ``'hpcg'`` (:mod:`.integrators`).
    :param integrator_tolerance: local error tolerance of ``'hpcg'``, > 0.
    :param integrator_past_limit: ``'hpcg'`` goes on past IHLF = 11 instead of raising
        :class:`~.hpcg.HalvingLimitError`.
    :param error_floor: per state, the smallest denominator of the normalised error (units
        of the state); defaults to 1e-6 for every state.
    :param dt_ns: nominal sample period in whole ns, >= 1 (``None``: unknown; gaps are then
        found from the sample indices alone); :attr:`dt` is it in s. The one time base
        (:mod:`~ebf_identifier.core.clock`): the scenario's ``simulation.dt`` converted once.
    :param max_gap: the longest interval between two accepted samples that is integrated
        over, in multiples of ``dt`` (or of index steps when ``dt`` is ``None``); after a
        longer one the integration starts again at the new sample (see
        :class:`~ebf_identifier.core.identifier.Identifier`).
    :param x_max: per state, the largest plausible ``|x_i|`` (units of the state); a sample
        beyond it is rejected (``'envelope'``). A scalar applies to every state; ``None``:
        1e6 each.
    :param u_max: per input, the largest plausible ``|u_j|``, as ``x_max``.
    :param max_jump: the largest plausible step ahead from one accepted sample to the next,
        in samples (by index, or by stamp with ``dt`` known); a longer one is rejected
        (``'implausible_jump'``) unless a new timeline is confirmed
        (:mod:`~ebf_identifier.core.admission`).
    :param bound: divergence bound: when an element of ``y``, ``G`` or ``H`` exceeds it in
        magnitude (or any state becomes non-finite) the identifier goes back to a good state.
    :param on_divergence: ``'last'`` (G, H of the last good checkpoint) or ``'initial'``
        (G0, H0); ``y`` and ``x_linear`` restart at the sample.
    :param checkpoint_interval: accepted samples between two checkpoints of G, H for
        ``on_divergence='last'``.
    :param law: robust modifications of the adaptive law (:mod:`.laws`); None: the thesis's.
    :param monitor: the identifiability monitor (:mod:`.identifiability`); None: none.
    """

    C: np.ndarray
    P: np.ndarray
    Gamma: np.ndarray
    Lambda: np.ndarray
    G0: np.ndarray
    H0: np.ndarray
    vary: tuple[str, ...] | None = None
    schedules: tuple[Schedule, ...] = ()
    integrator: str = 'rk4'
    integrator_tolerance: float = 1e-6
    integrator_past_limit: bool = False     # issue 27 hook (HPCG's IHLF = 11)
    error_floor: np.ndarray | None = None
    dt_ns: int | None = None
    max_gap: float = 10.0
    x_max: np.ndarray | float | None = None
    u_max: np.ndarray | float | None = None
    max_jump: int = 1000
    bound: float = 1e6
    on_divergence: str = 'last'
    checkpoint_interval: int = 100
    law: LawConfig | None = None
    monitor: MonitorConfig | None = None
    robust_law: object = field(init=False, repr=False, compare=False)
    mask_G: np.ndarray = field(init=False, repr=False)
    mask_H: np.ndarray = field(init=False, repr=False)
    gamma_base: np.ndarray = field(init=False, repr=False)
    lambda_base: np.ndarray = field(init=False, repr=False)
    _table: tuple = field(init=False, repr=False, compare=False)
    _gain_cache: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        C = _array(self.C, 'C')
        if C.ndim != 2 or C.shape[0] != C.shape[1] or C.shape[0] < 1:
            raise ConfigError(f'expected a square n x n matrix, got shape {C.shape}',
                              field='C')
        n = C.shape[0]
        H0 = _array(self.H0, 'H0')
        if H0.ndim != 2 or H0.shape[0] != n or H0.shape[1] < 1:
            raise ConfigError(f'expected shape {n} x m (n from C), got shape '
                              f'{" x ".join(map(str, H0.shape)) or "scalar"}', field='H0')
        m = H0.shape[1]
        set_ = object.__setattr__
        set_(self, 'C', _matrix(self.C, (n, n), 'C'))
        set_(self, 'P', _matrix(self.P, (n, n), 'P'))
        set_(self, 'Gamma', _matrix(self.Gamma, (n, n), 'Gamma'))
        set_(self, 'Lambda', _matrix(self.Lambda, (n, m), 'Lambda'))
        set_(self, 'G0', _matrix(self.G0, (n, n), 'G0'))
        set_(self, 'H0', _matrix(self.H0, (n, m), 'H0'))
        P = self.P
        if not np.allclose(P, P.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(P).max())):
            raise ConfigError(f'expected a symmetric matrix, got {P.tolist()}', field='P')
        if _min_eig(P) <= 0.0:
            raise ConfigError(f'expected positive definite (all eigenvalues > 0), got '
                              f'eigenvalues {np.linalg.eigvalsh(P).round(6).tolist()}',
                              field='P')
        if _min_eig(self.C) >= 0.0:
            raise ConfigError(
                f'expected negative definite (symmetric part with eigenvalues < 0), got '
                f'eigenvalues {np.linalg.eigvalsh(0.5 * (self.C + self.C.T)).round(6).tolist()}',
                field='C')
        Q = -(self.C.T @ P + P @ self.C)
        # Q = -(C^T P + P C) positive definite                   (14)
        if _min_eig(Q) <= 0.0:
            raise ConfigError(
                f'expected Q = -(C^T P + P C) positive definite (eq. 14), got '
                f'eigenvalues {np.linalg.eigvalsh(0.5 * (Q + Q.T)).round(6).tolist()}',
                field='C, P')
        for name in ('Gamma', 'Lambda'):
            g = getattr(self, name)
            if np.any(g < 0.0):
                r, c = np.argwhere(g < 0.0)[0]
                raise ConfigError(
                    f'expected every gain >= 0, got {name}[{r}][{c}] = {float(g[r, c])!r} '
                    f'({"gamma" if name == "Gamma" else "lambda"}_{r + 1}{c + 1})', field=name)
        if not isinstance(self.integrator, str) or self.integrator not in METHODS:
            raise ConfigError(f'expected one of {sorted(METHODS)}, got {self.integrator!r}',
                              field='integrator')
        tol = self.integrator_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (
                math.isfinite(tol) and tol > 0):
            raise ConfigError(f'expected a finite number > 0, got {tol!r}',
                              field='integrator_tolerance')
        if not isinstance(self.integrator_past_limit, bool):
            raise ConfigError(f'expected true or false, got {self.integrator_past_limit!r}',
                              field='integrator_past_limit')
        # schedules
        try:
            scheds = tuple(self.schedules)
        except TypeError:
            raise ConfigError(f'expected a list of Schedule objects, got {self.schedules!r}',
                              field='schedules') from None
        seen = set()
        for s in scheds:
            if not isinstance(s, Schedule):
                raise ConfigError(f'expected Schedule objects, got {s!r}', field='schedules')
            mat, r, c = s.target
            cols = n if mat == 'Gamma' else m
            if not (r < n and c < cols):
                raise ConfigError(f'outside {mat} ({n} x {cols})',
                                  field=f'schedules.{s.element}')
            kind, j = s.signal
            if j >= (n if kind == 'x' else m):
                raise ConfigError(f'{s.key!r} names a {kind} element that does not exist '
                                  f'(there are {n if kind == "x" else m})',
                                  field=f'schedules.{s.element}.key')
            if (mat, r, c) in seen:
                raise ConfigError('scheduled twice', field=f'schedules.{s.element}')
            seen.add((mat, r, c))
        set_(self, 'schedules', scheds)
        # vary -> masks
        mask_G = np.ones((n, n))
        mask_H = np.ones((n, m))
        if self.vary is not None:
            vary = _names(self.vary, 'vary')
            mask_G[:] = 0.0
            mask_H[:] = 0.0
            for name in vary:
                try:
                    mat, r, c = element_index(name, n, m)
                except ConfigError as exc:
                    raise ConfigError(exc.detail, field='vary') from None
                base = self.Gamma if mat == 'G' else self.Lambda
                sched = any(s.target == ('Gamma' if mat == 'G' else 'Lambda', r, c)
                            for s in scheds)
                if base[r, c] == 0.0 and not sched:
                    gain = 'Gamma' if mat == 'G' else 'Lambda'
                    raise ConfigError(
                        f'{name} is listed as varying but its gain {gain}[{r}][{c}] is 0 and '
                        f'not scheduled, so it could not vary', field='vary')
                (mask_G if mat == 'G' else mask_H)[r, c] = 1.0
            set_(self, 'vary', tuple(v.strip().lower() for v in vary))
        mask_G.setflags(write=False)
        mask_H.setflags(write=False)
        set_(self, 'mask_G', mask_G)
        set_(self, 'mask_H', mask_H)
        for name, base, mask in (('gamma_base', self.Gamma, mask_G),
                                 ('lambda_base', self.Lambda, mask_H)):
            masked = base * mask
            masked.setflags(write=False)
            set_(self, name, masked)
        # schedules pre-digested for gains(), which runs every sample
        table = []
        for sch in scheds:
            mat, r, c = sch.target
            kind, j = sch.signal
            is_g = mat == 'Gamma'
            table.append((is_g, r, c, kind == 'x', j, sch.lower, sch.values,
                          float((mask_G if is_g else mask_H)[r, c])))
        set_(self, '_table', tuple(table))
        # for gains(): each schedule's bounds, and where its signal is in [x, u]
        set_(self, '_lowers', tuple(row[5] for row in table))
        set_(self, '_signals', tuple(row[4] if row[3] else n + row[4] for row in table))
        set_(self, '_gain_cache', {})
        floor = np.full(n, 1e-6) if self.error_floor is None else _array(
            self.error_floor, 'error_floor').ravel()
        if floor.shape != (n,) or not np.all(np.isfinite(floor)) or np.any(floor <= 0):
            raise ConfigError(f'expected {n} finite values > 0, got '
                              f'{np.asarray(self.error_floor).tolist()}', field='error_floor')
        floor.setflags(write=False)
        set_(self, 'error_floor', floor)
        self._check_guard(n, m)
        set_(self, 'robust_law', make_law(self.law, self))

    def _check_guard(self, n: int, m: int) -> None:
        """Validate the sample limits and the divergence guard."""
        set_ = object.__setattr__
        step = self.dt_ns
        if step is not None:
            if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or not (
                    1 <= step <= _MAX_DT_NS):
                raise ConfigError(f'expected a whole number of ns in 1..{_MAX_DT_NS} (the '
                                  f'sample period) or None, got {step!r}', field='dt_ns')
            set_(self, 'dt_ns', int(step))
        for name, lo in (('max_gap', 1.0), ('bound', 0.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and (v >= lo if name == 'max_gap' else v > lo)
                    and v <= _LIMIT):
                raise ConfigError(f'expected a finite number in '
                                  f'{"[" if name == "max_gap" else "("}{lo:g}, {_LIMIT:g}], '
                                  f'got {v!r}', field=name)
            set_(self, name, float(v))
        if max(np.abs(self.G0).max(), np.abs(self.H0).max()) > self.bound:
            raise ConfigError(f'expected at least max |G0|, |H0| = '
                              f'{max(np.abs(self.G0).max(), np.abs(self.H0).max()):.6g} (the '
                              f'initial values must be inside it), got {self.bound:.6g}',
                              field='bound')
        for name, size in (('x_max', n), ('u_max', m)):
            v = getattr(self, name)
            default = min(_DEFAULT_MAX, self.bound)
            try:
                arr = np.full(size, default) if v is None else np.broadcast_to(
                    np.asarray(v, dtype=float).ravel() if np.ndim(v) else float(v),
                    (size,)).copy()
            except (TypeError, ValueError):
                raise ConfigError(f'expected a number or {size} numbers, got {v!r}',
                                  field=name) from None
            if not np.all((arr > 0.0) & (arr <= _LIMIT)):
                raise ConfigError(f'expected values in (0, {_LIMIT:g}], got {arr.tolist()}',
                                  field=name)
            if name == 'x_max' and np.any(arr > self.bound):
                raise ConfigError(f'expected values <= bound ({self.bound:.6g}: y restarts at '
                                  f'x), got {arr.tolist()}', field='x_max')
            arr.setflags(write=False)
            set_(self, name, arr)
        if not isinstance(self.on_divergence, str) or self.on_divergence not in ('last',
                                                                                 'initial'):
            raise ConfigError(f"expected 'last' or 'initial', got {self.on_divergence!r}",
                              field='on_divergence')
        ci = self.checkpoint_interval
        if isinstance(ci, bool) or not isinstance(ci, (int, np.integer)) or not 1 <= ci <= 10**9:
            raise ConfigError(f'expected an integer in 1..1e9, got {ci!r}',
                              field='checkpoint_interval')
        set_(self, 'checkpoint_interval', int(ci))
        mj = self.max_jump
        if isinstance(mj, bool) or not isinstance(mj, (int, np.integer)) or not (
                1 <= mj <= 10**9):
            raise ConfigError(f'expected an integer number of samples in 1..1e9, got {mj!r}',
                              field='max_jump')
        set_(self, 'max_jump', int(mj))

    @property
    def dt(self) -> float | None:
        """The nominal sample period, s (from ``dt_ns``; None: unknown)."""
        return None if self.dt_ns is None else seconds(self.dt_ns)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.C.shape[0]

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.H0.shape[1]

    def varying(self) -> list[str]:
        """Names of the elements that can vary (non-zero gain after masking)."""
        names = []
        for mat, base, mask in (('G', self.Gamma, self.mask_G), ('H', self.Lambda, self.mask_H)):
            scheduled = {s.target[1:] for s in self.schedules
                         if s.target[0] == ('Gamma' if mat == 'G' else 'Lambda')}
            for r, c in np.argwhere(mask > 0):
                if base[r, c] > 0 or (r, c) in scheduled:
                    names.append(element_name(mat, int(r), int(c)))
        return names

    def replace(self, **changes) -> 'IdentifierConfig':
        """Return a copy with ``changes`` applied and validated by the same rules."""
        kwargs = {k: getattr(self, k) for k in (
            'C', 'P', 'Gamma', 'Lambda', 'G0', 'H0', 'vary', 'schedules', 'integrator',
            'integrator_tolerance', 'integrator_past_limit', 'error_floor', 'dt_ns', 'max_gap',
            'x_max', 'u_max', 'max_jump', 'bound', 'on_divergence', 'checkpoint_interval', 'law',
            'monitor')}
        unknown = set(changes) - set(kwargs)
        if unknown:
            raise ConfigError(f'unknown identifier setting(s): {sorted(unknown)}; expected '
                              f'some of {sorted(kwargs)}')
        kwargs.update(changes)
        return IdentifierConfig(**kwargs)

    def gains(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gamma and Lambda in force for perturbations ``x``, ``u`` (schedules, vary mask)."""
        if not self._table:
            return self.gamma_base, self.lambda_base
        # the band of |x_j| (or |u_j|) of each schedule: the last lower bound <= the magnitude,
        # as bisect_right's insertion point (minus one); in C calls, for the ~9 schedules of
        # Table 2 several times cheaper than a Python loop over them
        mags = list(map(abs, x.tolist() + u.tolist()))
        return self.gains_in_bands(tuple(map(bisect.bisect_right, self._lowers,
                                             map(mags.__getitem__, self._signals))))

    def gains_in_bands(self, bands: tuple) -> tuple[np.ndarray, np.ndarray]:
        """Gamma and Lambda in force where each schedule's magnitude has ``bands``, its
        ``bisect_right`` insertion point into the schedule's lower bounds (what :meth:`gains`
        computes; the compiled update finds them in a kernel)."""
        if not self._table:
            return self.gamma_base, self.lambda_base
        cached = self._gain_cache.get(bands)
        if cached is not None:
            return cached
        gamma = self.gamma_base.copy()
        lam = self.lambda_base.copy()
        for (is_g, r, c, _, _, _, values, mask), i in zip(self._table, bands):
            (gamma if is_g else lam)[r, c] = values[i - 1 if i > 1 else 0] * mask
        # read-only: the same arrays are returned for the same bands (at most 256 kept)
        gamma.setflags(write=False)
        lam.setflags(write=False)
        if len(self._gain_cache) >= 256:
            self._gain_cache.clear()
        self._gain_cache[bands] = (gamma, lam)
        return gamma, lam


def diagonal(values: Sequence[float] | float, n: int) -> np.ndarray:
    """An n x n diagonal matrix from a scalar or n values (for configs written by hand)."""
    return np.diag(np.broadcast_to(np.asarray(values, dtype=float), (n,)))
