"""Element names of G and H as the thesis writes them, and gain schedules (Table 2).

``g21`` is G's element in row 2, column 1 (one-based, one digit each; ``g_10_2`` above 9),
``h12`` H's; ``gamma_11`` / ``lambda_12`` are the matching gain elements of Gamma / Lambda.
A :class:`Schedule` makes one gain element piecewise constant over bands of the magnitude
of one state or input perturbation: band lower bounds start at 0 and increase strictly,
values are finite and >= 0.

A violation raises :class:`~ebf_identifier.core.errors.ConfigError` whose ``field`` is
``schedules.<element>[.key|.lower|.values]`` (``schedules`` for a name that is no gain
element), the name a Python caller sees; the scenario builder maps it to the parameter
``identifier.schedule.<element>...``.
"""

import bisect
from dataclasses import dataclass
import math
import re

import numpy as np

from ebf_identifier.core.errors import ConfigError

__all__ = ['Schedule', 'element_index', 'element_name']

_ELEMENT = re.compile(r'^([gh])(\d)(\d)$|^([gh])_(\d+)_(\d+)$')
_GAIN_ELEMENT = re.compile(r'^(gamma|lambda)_?(\d)(\d)$|^(gamma|lambda)_(\d+)_(\d+)$')
_KEY = re.compile(r'^([xu])(\d+)$')


def element_index(name: str, n: int, m: int) -> tuple[str, int, int]:
    """Parse an element name of G or H as the thesis writes it: ``'g21'`` -> ``('G', 1, 0)``.

    One-based row and column, one digit each (``g21``), or with underscores for larger
    systems (``g_10_2``). Returns the matrix name and zero-based indices.

    :raises ConfigError: if the name is malformed or outside G (n x n) / H (n x m); the
        caller names the field or parameter the name came from (``.named()``).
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


def _float_tuple(values, field: str) -> tuple[float, ...]:
    """Any array-like of numbers as a flat tuple of floats, or a ConfigError for ``field``."""
    try:
        if isinstance(values, (str, bytes)):
            raise TypeError
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f'expected a list of numbers, got {values!r}', field=field) from None
    return tuple(float(v) for v in arr)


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
            raise ConfigError(f'expected a gain element such as gamma_11 or lambda_12, '
                              f'got {self.element!r}', field='schedules')
        if not isinstance(self.key, str) or not _KEY.match(self.key.lower()):
            raise ConfigError(f'expected x<j> or u<j> (one-based), got {self.key!r}',
                              field=f'{where}.key')
        lower = _float_tuple(self.lower, f'{where}.lower')
        values = _float_tuple(self.values, f'{where}.values')
        object.__setattr__(self, 'lower', lower)
        object.__setattr__(self, 'values', values)
        if len(lower) == 0 or len(lower) != len(values):
            raise ConfigError(f'expected lower and values of the same non-zero length, got '
                              f'{len(lower)} and {len(values)}', field=where)
        if not all(math.isfinite(v) for v in lower):
            raise ConfigError(f'expected finite bounds, got {list(lower)}', field=f'{where}.lower')
        if lower[0] != 0.0:
            raise ConfigError(f'expected the first band to start at 0.0, got {lower[0]!r}',
                              field=f'{where}.lower')
        if any(b <= a for a, b in zip(lower, lower[1:])):
            raise ConfigError(f'expected strictly increasing bounds, got {list(lower)}',
                              field=f'{where}.lower')
        bad = [v for v in values if not np.isfinite(v) or v < 0.0]
        if bad:
            raise ConfigError(f'expected finite values >= 0, got {list(values)}',
                              field=f'{where}.values')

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
