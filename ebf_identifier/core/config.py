"""Validated configuration of the identifier: gains, schedules, initial values.

Everything the identifier of eq. 26, 30, 31 needs is one frozen, keyword-only dataclass,
:class:`IdentifierConfig`, that checks itself in ``__post_init__``. The YAML scenario, the
node's ROS parameters, a run-time parameter change and Python callers all end in this one
object, so one set of rules decides what is valid. A violation raises
:class:`ConfigError` (a ``ValueError``) whose message names the field and says what was
expected and what was given.

The rules (section II of the thesis):

- ``C`` (n x n) negative definite and ``P`` (n x n) symmetric positive definite, such that
  ``Q = -(C^T P + P C)`` is positive definite (eq. 14, 15): that makes ``V`` of eq. 9 a
  Lyapunov function of the error equation;
- ``Gamma`` (n x n) and ``Lambda`` (n x m) finite and >= 0 elementwise (eq. 30, 31); an
  element whose gain is zero keeps its initial value;
- gain schedules of Table 2's form: a gain element takes piecewise-constant values by bands
  of the magnitude of one state or input perturbation; band lower bounds start at 0 and
  increase strictly, values are finite and >= 0.
"""

import bisect
from dataclasses import dataclass
from dataclasses import field
import math
import re
from typing import Sequence

import numpy as np

__all__ = ['ConfigError', 'IdentifierConfig', 'Schedule', 'element_index', 'element_name']


class ConfigError(ValueError):
    """A configuration value is invalid; the message names it, expected vs. actual."""


_ELEMENT = re.compile(r'^([gh])(\d)(\d)$|^([gh])_(\d+)_(\d+)$')
_GAIN_ELEMENT = re.compile(r'^(gamma|lambda)_?(\d)(\d)$|^(gamma|lambda)_(\d+)_(\d+)$')
_KEY = re.compile(r'^([xu])(\d+)$')
#: Default per-element limit of |x_i| and |u_j| (an "absurd" perturbation) and largest
#: accepted value of any limit or bound (so that products of them stay finite).
_DEFAULT_MAX = 1e6
_LIMIT = 1e100


def element_index(name: str, n: int, m: int) -> tuple[str, int, int]:
    """Parse an element name of G or H as the thesis writes it: ``'g21'`` -> ``('G', 1, 0)``.

    One-based row and column, one digit each (``g21``), or with underscores for larger
    systems (``g_10_2``). Returns the matrix name and zero-based indices.

    :raises ConfigError: if the name is malformed or outside G (n x n) / H (n x m).
    """
    mt = _ELEMENT.match(name.strip().lower()) if isinstance(name, str) else None
    if not mt:
        raise ConfigError(
            f'element {name!r}: expected a G or H element such as g21 or h12 '
            f'(g_<row>_<col> for indices above 9)')
    letter, r, c = (mt.group(1), mt.group(2), mt.group(3)) if mt.group(1) else (
        mt.group(4), mt.group(5), mt.group(6))
    row, col = int(r) - 1, int(c) - 1
    cols = n if letter == 'g' else m
    if not (0 <= row < n and 0 <= col < cols):
        raise ConfigError(
            f'element {name!r}: outside {letter.upper()} ({n} x {cols}); rows 1..{n}, '
            f'columns 1..{cols}')
    return ('G' if letter == 'g' else 'H'), row, col


def element_name(matrix: str, row: int, col: int) -> str:
    """Inverse of :func:`element_index`: ``('G', 1, 0)`` -> ``'g21'``."""
    letter = matrix[0].lower()
    if row < 9 and col < 9:
        return f'{letter}{row + 1}{col + 1}'
    return f'{letter}_{row + 1}_{col + 1}'


@dataclass(frozen=True, kw_only=True)
class Schedule:
    """A gain element scheduled on the magnitude of one perturbation (Table 2).

    The gain of ``element`` is ``values[i]`` while ``lower[i] <= |signal| < lower[i+1]``,
    where ``signal`` is the state perturbation ``x_j`` (``key = 'xj'``, one-based) or the
    input perturbation ``u_j`` (``key = 'uj'``).

    :param element: the gain element, ``'gamma_11'`` or ``'lambda_33'`` (one-based).
    :param key: the perturbation whose magnitude selects the band, ``'x1'`` ... ``'u3'``.
    :param lower: lower bounds of the bands; the first is 0, strictly increasing.
    :param values: the gain in each band, finite and >= 0.
    """

    element: str
    key: str
    lower: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        where = f'schedules.{self.element}'
        if not isinstance(self.element, str) or not _GAIN_ELEMENT.match(self.element.lower()):
            raise ConfigError(
                f'{where}: expected a gain element such as gamma_11 or lambda_12, '
                f'got {self.element!r}')
        if not isinstance(self.key, str) or not _KEY.match(self.key.lower()):
            raise ConfigError(
                f'{where}.key: expected x<j> or u<j> (one-based), got {self.key!r}')
        lower = _float_tuple(self.lower, f'{where}.lower')
        values = _float_tuple(self.values, f'{where}.values')
        object.__setattr__(self, 'lower', lower)
        object.__setattr__(self, 'values', values)
        if len(lower) == 0 or len(lower) != len(values):
            raise ConfigError(
                f'{where}: expected lower and values of the same non-zero length, got '
                f'{len(lower)} and {len(values)}')
        if not all(math.isfinite(v) for v in lower):
            raise ConfigError(f'{where}.lower: expected finite bounds, got {list(lower)}')
        if lower[0] != 0.0:
            raise ConfigError(f'{where}.lower: expected the first band to start at 0.0, '
                              f'got {lower[0]!r}')
        if any(b <= a for a, b in zip(lower, lower[1:])):
            raise ConfigError(f'{where}.lower: expected strictly increasing bounds, got '
                              f'{list(lower)}')
        bad = [v for v in values if not np.isfinite(v) or v < 0.0]
        if bad:
            raise ConfigError(f'{where}.values: expected finite values >= 0, got {list(values)}')

    @property
    def target(self) -> tuple[str, int, int]:
        """``('Gamma' | 'Lambda', row, col)``, zero-based."""
        mt = _GAIN_ELEMENT.match(self.element.lower())
        if mt.group(1):
            name, r, c = mt.group(1), mt.group(2), mt.group(3)
        else:
            name, r, c = mt.group(4), mt.group(5), mt.group(6)
        return ('Gamma' if name == 'gamma' else 'Lambda'), int(r) - 1, int(c) - 1

    @property
    def signal(self) -> tuple[str, int]:
        """``('x' | 'u', index)``, zero-based."""
        mt = _KEY.match(self.key.lower())
        return mt.group(1), int(mt.group(2)) - 1

    def value(self, magnitude: float) -> float:
        """The gain for a perturbation of this magnitude."""
        # the last band whose lower bound is <= |signal|
        i = bisect.bisect_right(self.lower, magnitude) - 1
        return self.values[max(i, 0)]


def _float_tuple(values, name: str) -> tuple[float, ...]:
    try:
        if isinstance(values, (str, bytes)):
            raise TypeError
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f'{name}: expected a list of numbers, got {values!r}') from None
    return tuple(float(v) for v in arr)


def _names(value, name: str) -> tuple:
    """A name or a list of names as a tuple of str, or a ConfigError naming ``name``."""
    if isinstance(value, str):
        return (value,)
    try:
        names = tuple(value)
    except TypeError:
        raise ConfigError(f'{name}: expected a list of element names, got {value!r}') from None
    bad = [v for v in names if not isinstance(v, str)]
    if bad:
        raise ConfigError(f'{name}: expected element names such as g11, got {bad[0]!r}')
    return names


def _array(value, name: str) -> np.ndarray:
    """Any array-like of numbers as a float array, or a ConfigError naming ``name``."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f'{name}: expected a matrix of numbers, got {value!r}')
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f'{name}: expected a matrix of numbers, got {value!r}') from None


def _matrix(value, shape: tuple[int, int], name: str) -> np.ndarray:
    """Coerce to a float matrix of ``shape``: accepts (r, c) nested or flat row-major."""
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(
            f'{name}: expected a {shape[0]} x {shape[1]} matrix of numbers, got '
            f'{value!r}') from None
    if arr.shape != shape:
        if arr.ndim == 1 and arr.size == shape[0] * shape[1]:
            arr = arr.reshape(shape)
        else:
            raise ConfigError(
                f'{name}: expected shape {shape[0]} x {shape[1]} (or {shape[0] * shape[1]} '
                f'values row-major), got shape {" x ".join(map(str, arr.shape)) or "scalar"}')
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f'{name}: expected finite values, got {arr.tolist()}')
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
    :param integrator: ``'rk4'`` or ``'hamming'``.
    :param error_floor: per state, the smallest denominator of the normalised error (units
        of the state); defaults to 1e-6 for every state.
    :param dt: nominal sample period, s (``None``: unknown; gaps are then found from the
        sample indices alone).
    :param max_gap: the longest interval between two accepted samples that is integrated
        over, in multiples of ``dt`` (or of index steps when ``dt`` is ``None``); after a
        longer one the integration starts again at the new sample (see
        :class:`~ebf_identifier.core.identifier.Identifier`).
    :param x_max: per state, the largest plausible ``|x_i|`` (units of the state); a sample
        beyond it is rejected (``'envelope'``). A scalar applies to every state; ``None``:
        1e6 each.
    :param u_max: per input, the largest plausible ``|u_j|``, as ``x_max``.
    :param bound: divergence bound: when an element of ``y``, ``G`` or ``H`` exceeds it in
        magnitude (or any state becomes non-finite) the identifier goes back to a good state.
    :param on_divergence: ``'last'`` (G, H of the last good checkpoint) or ``'initial'``
        (G0, H0); ``y`` and ``x_linear`` restart at the sample.
    :param checkpoint_interval: accepted samples between two checkpoints of G, H for
        ``on_divergence='last'``.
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
    error_floor: np.ndarray | None = None
    dt: float | None = None
    max_gap: float = 10.0
    x_max: np.ndarray | float | None = None
    u_max: np.ndarray | float | None = None
    bound: float = 1e6
    on_divergence: str = 'last'
    checkpoint_interval: int = 100
    mask_G: np.ndarray = field(init=False, repr=False)
    mask_H: np.ndarray = field(init=False, repr=False)
    gamma_base: np.ndarray = field(init=False, repr=False)
    lambda_base: np.ndarray = field(init=False, repr=False)
    _table: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        C = _array(self.C, 'C')
        if C.ndim != 2 or C.shape[0] != C.shape[1] or C.shape[0] < 1:
            raise ConfigError(
                f'C: expected a square n x n matrix, got shape {getattr(C, "shape", C)}')
        n = C.shape[0]
        H0 = _array(self.H0, 'H0')
        if H0.ndim != 2 or H0.shape[0] != n or H0.shape[1] < 1:
            raise ConfigError(f'H0: expected shape {n} x m (n from C), got shape '
                              f'{" x ".join(map(str, H0.shape)) or "scalar"}')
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
            raise ConfigError(f'P: expected a symmetric matrix, got {P.tolist()}')
        if _min_eig(P) <= 0.0:
            raise ConfigError(f'P: expected positive definite (all eigenvalues > 0), got '
                              f'eigenvalues {np.linalg.eigvalsh(P).round(6).tolist()}')
        if _min_eig(self.C) >= 0.0:
            raise ConfigError(
                f'C: expected negative definite (symmetric part with eigenvalues < 0), got '
                f'eigenvalues {np.linalg.eigvalsh(0.5 * (self.C + self.C.T)).round(6).tolist()}')
        Q = -(self.C.T @ P + P @ self.C)
        if _min_eig(Q) <= 0.0:
            raise ConfigError(
                f'C, P: expected Q = -(C^T P + P C) positive definite (eq. 14), got '
                f'eigenvalues {np.linalg.eigvalsh(0.5 * (Q + Q.T)).round(6).tolist()}')
        for name in ('Gamma', 'Lambda'):
            g = getattr(self, name)
            if np.any(g < 0.0):
                r, c = np.argwhere(g < 0.0)[0]
                raise ConfigError(
                    f'{name}: expected every gain >= 0, got {name}[{r}][{c}] = {float(g[r, c])!r} '
                    f'({"gamma" if name == "Gamma" else "lambda"}_{r + 1}{c + 1})')
        if not isinstance(self.integrator, str) or self.integrator not in ('rk4', 'hamming'):
            raise ConfigError(f"integrator: expected 'rk4' or 'hamming', got "
                              f'{self.integrator!r}')
        # schedules
        try:
            scheds = tuple(self.schedules)
        except TypeError:
            raise ConfigError(f'schedules: expected a list of Schedule objects, got '
                              f'{self.schedules!r}') from None
        seen = set()
        for s in scheds:
            if not isinstance(s, Schedule):
                raise ConfigError(f'schedules: expected Schedule objects, got {s!r}')
            mat, r, c = s.target
            cols = n if mat == 'Gamma' else m
            if not (r < n and c < cols):
                raise ConfigError(f'schedules.{s.element}: outside {mat} ({n} x {cols})')
            kind, j = s.signal
            if j >= (n if kind == 'x' else m):
                raise ConfigError(
                    f'schedules.{s.element}.key: {s.key!r} names a {kind} element that does '
                    f'not exist (there are {n if kind == "x" else m})')
            if (mat, r, c) in seen:
                raise ConfigError(f'schedules.{s.element}: scheduled twice')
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
                mat, r, c = element_index(name, n, m)
                base = self.Gamma if mat == 'G' else self.Lambda
                sched = any(s.target == ('Gamma' if mat == 'G' else 'Lambda', r, c)
                            for s in scheds)
                if base[r, c] == 0.0 and not sched:
                    gain = 'Gamma' if mat == 'G' else 'Lambda'
                    raise ConfigError(
                        f'vary: {name} is listed as varying but its gain {gain}[{r}][{c}] is '
                        f'0 and not scheduled, so it could not vary')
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
        floor = np.full(n, 1e-6) if self.error_floor is None else _array(
            self.error_floor, 'error_floor').ravel()
        if floor.shape != (n,) or not np.all(np.isfinite(floor)) or np.any(floor <= 0):
            raise ConfigError(f'error_floor: expected {n} finite values > 0, got '
                              f'{np.asarray(self.error_floor).tolist()}')
        floor.setflags(write=False)
        set_(self, 'error_floor', floor)
        self._check_guard(n, m)

    def _check_guard(self, n: int, m: int) -> None:
        """Validate the sample limits and the divergence guard."""
        set_ = object.__setattr__
        if self.dt is not None:
            if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not (
                    math.isfinite(self.dt) and self.dt > 0.0):
                raise ConfigError(f'dt: expected a finite sample period > 0 s or None, got '
                                  f'{self.dt!r}')
            set_(self, 'dt', float(self.dt))
        for name, lo in (('max_gap', 1.0), ('bound', 0.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and (v >= lo if name == 'max_gap' else v > lo)
                    and v <= _LIMIT):
                raise ConfigError(f'{name}: expected a finite number in '
                                  f'{"[" if name == "max_gap" else "("}{lo:g}, {_LIMIT:g}], '
                                  f'got {v!r}')
            set_(self, name, float(v))
        if max(np.abs(self.G0).max(), np.abs(self.H0).max()) > self.bound:
            raise ConfigError(f'bound: expected at least max |G0|, |H0| = '
                              f'{max(np.abs(self.G0).max(), np.abs(self.H0).max()):.6g} (the '
                              f'initial values must be inside it), got {self.bound:.6g}')
        for name, size in (('x_max', n), ('u_max', m)):
            v = getattr(self, name)
            default = min(_DEFAULT_MAX, self.bound)
            try:
                arr = np.full(size, default) if v is None else np.broadcast_to(
                    np.asarray(v, dtype=float).ravel() if np.ndim(v) else float(v),
                    (size,)).copy()
            except (TypeError, ValueError):
                raise ConfigError(f'{name}: expected a number or {size} numbers, got '
                                  f'{v!r}') from None
            if not np.all((arr > 0.0) & (arr <= _LIMIT)):
                raise ConfigError(f'{name}: expected values in (0, {_LIMIT:g}], got '
                                  f'{arr.tolist()}')
            if name == 'x_max' and np.any(arr > self.bound):
                raise ConfigError(f'x_max: expected values <= bound ({self.bound:.6g}: y '
                                  f'restarts at x), got {arr.tolist()}')
            arr.setflags(write=False)
            set_(self, name, arr)
        if self.on_divergence not in ('last', 'initial'):
            raise ConfigError(f"on_divergence: expected 'last' or 'initial', got "
                              f'{self.on_divergence!r}')
        ci = self.checkpoint_interval
        if isinstance(ci, bool) or not isinstance(ci, (int, np.integer)) or not 1 <= ci <= 10**9:
            raise ConfigError(f'checkpoint_interval: expected an integer in 1..1e9, got {ci!r}')
        set_(self, 'checkpoint_interval', int(ci))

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
            'error_floor', 'dt', 'max_gap', 'x_max', 'u_max', 'bound', 'on_divergence',
            'checkpoint_interval')}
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
        gamma = self.gamma_base.copy()
        lam = self.lambda_base.copy()
        bisect_right = bisect.bisect_right
        for is_g, r, c, is_x, j, lower, values, mask in self._table:
            # the band of |x_j| (or |u_j|): the last lower bound <= the magnitude
            i = bisect_right(lower, abs(x[j]) if is_x else abs(u[j])) - 1
            (gamma if is_g else lam)[r, c] = values[i if i > 0 else 0] * mask
        return gamma, lam


def diagonal(values: Sequence[float] | float, n: int) -> np.ndarray:
    """An n x n diagonal matrix from a scalar or n values (for configs written by hand)."""
    return np.diag(np.broadcast_to(np.asarray(values, dtype=float), (n,)))
